"""Analytic inverse kinematics (its geometry read off the plant) against the plant's forward kinematics, and the
reach errors."""

from __future__ import annotations

import re

import numpy as np
import pytest

from drake_cell.case import Case
from drake_cell.cell.case_model import CaseModel
from drake_cell.cell.kinematics import ScaraKinematics
from drake_cell.errors import DrakeCellError
from drake_cell.timing import Timing

L1, L2 = 0.45, 0.35  # paper Table 1


def random_reachable(rng, n):
    r = rng.uniform(abs(L1 - L2) + 1e-3, L1 + L2 - 1e-3, n)
    phi = rng.uniform(-np.pi, np.pi, n)
    return np.stack([r * np.cos(phi), r * np.sin(phi), rng.uniform(-0.05, 0.4, n)], -1)


def plant_fk(cell, q: np.ndarray, q4: float) -> np.ndarray:
    context = cell.context.Clone()
    frame = cell.plant.GetFrameByName(cell.config.robot.tool_frame)
    out = []
    for qk in q:
        full = np.zeros(cell.plant.num_positions())
        full[cell.robot_q_index] = qk
        full[cell.table_q_index] = q4  # the table does not carry the robot
        cell.plant.SetPositions(context, full)
        out.append(frame.CalcPoseInWorld(context).translation())
    return np.array(out)


def kinematics(cell) -> ScaraKinematics:
    return ScaraKinematics.from_plant(cell.plant, cell.robot_joints, cell.roles.tool_frame)


def test_geometry_read_off_the_plant_is_the_papers(cell):
    k = cell.kinematics
    np.testing.assert_allclose(k.link_lengths, [L1, L2], rtol=1e-14)
    np.testing.assert_array_equal(k.signs, [1.0, 1.0, 1.0])


@pytest.mark.parametrize("elbow", [1.0, -1.0])
def test_ik_then_plant_fk_returns_the_point(cell, rng, elbow):
    p = random_reachable(rng, 200)
    k = kinematics(cell)
    q = k.inverse(p, elbow)
    assert np.all(np.sign(q[:, 1]) == elbow)
    np.testing.assert_allclose(plant_fk(cell, q, rng.uniform(0, 0.8)), p, rtol=0, atol=1e-12)
    np.testing.assert_allclose(k.forward(q), p, rtol=0, atol=1e-12)
    np.testing.assert_allclose(cell.tool_positions(q), p, rtol=0, atol=1e-12)


def test_ik_jacobian_inverse_matches_finite_differences(cell, rng):
    p = random_reachable(rng, 20)
    k = kinematics(cell)
    Jinv = k.inverse_jacobian(k.inverse(p, 1.0))
    h = 1e-7
    for j in range(3):
        dp = np.zeros(3)
        dp[j] = h
        fd = k.inverse(p + dp, 1.0) - k.inverse(p - dp, 1.0)
        np.testing.assert_allclose(Jinv[:, :, j], fd / (2 * h), rtol=1e-5, atol=1e-6)


def _mm(message: str) -> float:
    m = re.search(r"by ([0-9.]+) mm", message)
    assert m, message
    return float(m.group(1))


@pytest.mark.parametrize(
    "point, excess_mm",
    [
        ([0.85, 0.0, 0.1], 50.0),  # beyond L1 + L2 = 0.8
        ([0.6, 0.6, 0.0], 1e3 * (np.hypot(0.6, 0.6) - 0.8)),  # 48.5 mm
        ([0.03, 0.04, 0.2], 50.0),  # inside the hole r < L1 - L2 = 0.1 (r = 0.05)
    ],
)
def test_unreachable_point_names_the_label_and_millimetres(cell, point, excess_mm):
    pts = np.array([[0.5, 0.1, 0.0], point])
    with pytest.raises(DrakeCellError) as info:
        kinematics(cell).inverse(pts, 1.0, label="target")
    msg = str(info.value)
    print(msg)
    assert "\n" not in msg
    assert "target 2" in msg and "target 1" not in msg
    assert _mm(msg) == pytest.approx(excess_mm, abs=0.051)


def test_synchronized_via_point_out_of_reach(cell):
    """The table runs ahead: via-point 3 at x = 0.6 + q4(0.8 s) leaves the workspace."""
    model = CaseModel.build(cell, Case(via_timing="synchronized"))
    T = [0.4, 0.4, 0.6, 0.4, 0.4]
    x = model.vector(Timing(tuple(T)))  # t_a = T/3
    Ttot, ta = sum(T), sum(T) / 3
    v0 = 0.8 / (Ttot - ta)
    q4 = v0 * (0.8 - ta / 2)  # t_3 = 0.8 s is in the cruise phase (t_a = 0.733 s)
    excess = 1e3 * (np.hypot(0.6 + q4, 0.2) - 0.8)
    with pytest.raises(DrakeCellError) as info:
        model.plan.joint_targets(x)
    msg = str(info.value)
    print(msg, f"(expected {excess:.2f} mm)")
    assert "via-point 3" in msg
    assert _mm(msg) == pytest.approx(excess, abs=0.051)

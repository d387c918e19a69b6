"""The numerical IK of a 6-axis arm on the rail (models/irb120_rail): every via-point reached with the tool's
orientation in the plant's own forward kinematics, and dq/dp exact against finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.math import RollPitchYaw, RotationMatrix

from drake_cell import Case, Cell, DrakeCellError, Timing
from drake_cell.cell.case_model import CaseModel
from drake_cell.cell.kinematics import SerialKinematics


@pytest.fixture(scope="module")
def arm() -> Cell:
    return Cell.from_yaml("irb120_rail")


def tool_poses(cell: Cell, q: np.ndarray) -> list:
    plant, context = cell.plant, cell.plant.CreateDefaultContext()
    out = []
    for q_k in q:
        full = np.zeros(plant.num_positions())
        full[cell.robot_q_index] = q_k
        plant.SetPositions(context, full)
        out.append(plant.CalcRelativeTransform(context, plant.world_frame(), cell.roles.tool_frame))
    return out


@pytest.mark.parametrize(
    "case", [Case(robot_only=True, via_timing="paper"), Case(via_timing="paper"), Case(via_timing="synchronized")]
)
def test_every_via_point_is_reached_with_the_tool_pointing_down(arm, case):
    assert isinstance(arm.kinematics, SerialKinematics)
    model = CaseModel.build(arm, case)
    x = model.vector(Timing((0.5, 0.4, 1.2, 0.4, 0.5), 1.0))
    q, _ = model.plan.joint_targets(x)
    q4, _ = model.plan.table_positions(x)
    R_down = RotationMatrix(RollPitchYaw(arm.config.task.tool_rpy))
    poses = tool_poses(arm, q)
    p_T = arm.in_workpiece_frame(np.array([X.translation() for X in poses]), q4)
    np.testing.assert_allclose(p_T, arm.config.task.via_points_m, atol=1e-9)
    for X in poses:
        assert (R_down.inverse() @ X.rotation()).ToAngleAxis().angle() < 1e-9
    lower, upper = arm.position_limits
    assert np.all(q >= lower - 1e-9) and np.all(q <= upper + 1e-9)
    assert np.max(np.abs(np.diff(q, axis=0))) < 1.5  # consecutive solutions on one branch: no flips


def test_synchronized_targets_have_exact_gradients(arm):
    model = CaseModel.build(arm, Case(via_timing="synchronized"))
    x = model.vector(Timing((0.5, 0.4, 1.2, 0.4, 0.5), 1.0))
    q, dq = model.plan.joint_targets(x, gradient=True)
    h = 1e-6
    for i in range(x.size):
        e = np.zeros(x.size)
        e[i] = h
        fd = (model.plan.joint_targets(x + e)[0] - model.plan.joint_targets(x - e)[0]) / (2 * h)
        np.testing.assert_allclose(dq[i], fd, atol=1e-6)


def test_an_unreachable_via_point_is_one_line(arm):
    far = arm.with_changes({"task.via_points_m[2]": [1.5, 0.0, 0.2]})
    with pytest.raises(DrakeCellError, match=r"via-point 3 at .* is out of the robot's reach"):
        CaseModel.build(far, Case(robot_only=True, via_timing="paper"))

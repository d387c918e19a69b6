"""Non-regenerative drives on a shared DC bus (beyond the paper): E = the integral of max(sum_j P_j + P_table, 0).

Checked against a dense trapezoid integral of the profiles' powers (an independent computation), motor by motor;
between the regenerative and the per-drive energy; its gradient against finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from drake_cell import Case, DrakeCellError, Timing
from drake_cell.case import Drives
from drake_cell.cell.case_model import CaseModel
from drake_cell.cli import main
from drake_cell.pipeline.energy import cell_energy
from drake_cell.pipeline.evaluation import evaluate_vector, profiles
from drake_cell.pipeline.motion import fit_motion
from drake_cell.trajectories.double_s import DoubleS, LinearUnitModel, table_power, table_power_partials

TIMINGS = [Timing((0.5, 0.4, 1.2, 0.4, 0.5), 1.0), Timing((0.3, 0.3, 0.9, 0.3, 0.4), 0.6)]


def dense(model: CaseModel, x: np.ndarray, samples: int = 200_001) -> tuple[np.ndarray, float]:
    """Each drive's and the table's energy drawn from the bus by the trapezoid rule on a dense grid."""
    evaluation = evaluate_vector(model, x)
    t = np.linspace(0.0, evaluation.cycle_time_s, samples)
    p = profiles(model, evaluation, t)
    draws = (p["motor_power"].sum(axis=1) + p["table_power"]) > 0
    parts = np.trapezoid(p["motor_power"] * draws[:, None], t, axis=0)
    return parts, float(np.trapezoid(p["table_power"] * draws, t))


@pytest.mark.parametrize("robot_only", [False, True])
@pytest.mark.parametrize("timing", TIMINGS)
def test_bus_energy_is_the_integral_of_what_the_bus_draws_motor_by_motor(cell, robot_only, timing):
    model = CaseModel.build(cell, Case(drives="shared-bus", robot_only=robot_only, via_timing="paper"))
    x = model.vector(timing)
    e = cell_energy(model, fit_motion(model, x))
    parts, table = dense(model, x)
    np.testing.assert_allclose(e.per_motor, parts, rtol=2e-5, atol=1e-6)  # the trapezoid's error at the cuts
    assert e.table == pytest.approx(table, rel=2e-5, abs=1e-6)
    assert e.total == pytest.approx(parts.sum() + table, rel=1e-6)


@pytest.mark.parametrize("robot_only", [False, True])
@pytest.mark.parametrize("timing", TIMINGS)
def test_bus_energy_lies_between_regenerative_and_per_drive(cell, robot_only, timing):
    """regenerative <= bus (max(sum, 0) >= sum) and bus <= per-drive + R at one timing, with R the table's braking
    energy, the integral of max(-P_table, 0): per-drive counts the table by the signed Eq. 21 (the paper's), so
    its braking is credited there, while on the bus it goes to the resistor whenever no drive draws it."""
    totals = {}
    for drives in ("regenerative", "shared-bus", "per-drive"):
        model = CaseModel.build(cell, Case(drives=drives, robot_only=robot_only, via_timing="paper"))
        x = model.vector(timing)
        totals[drives] = cell_energy(model, fit_motion(model, x)).total
    evaluation = evaluate_vector(model, x)
    t = np.linspace(0.0, evaluation.cycle_time_s, 200_001)
    braking = float(np.trapezoid(np.maximum(-profiles(model, evaluation, t)["table_power"], 0.0), t))
    print(totals, f"table braking {braking:.4f} J")
    assert (braking == 0.0) == robot_only
    assert totals["regenerative"] < totals["shared-bus"] <= totals["per-drive"] + braking * (1 + 1e-4)
    if robot_only:  # no table braking: the bus strictly below per-drive (one axis's braking feeds another)
        assert totals["shared-bus"] < totals["per-drive"]


@pytest.mark.parametrize("timing", TIMINGS)
def test_bus_energy_gradient_matches_finite_differences(cell, timing):
    model = CaseModel.build(cell, Case(drives="shared-bus", via_timing="synchronized"))
    x = model.vector(timing)
    g = cell_energy(model, fit_motion(model, x, gradient=True)).d_total
    h = 1e-6
    fd = [
        (
            cell_energy(model, fit_motion(model, x + h * e)).total
            - cell_energy(model, fit_motion(model, x - h * e)).total
        )
        / (2 * h)
        for e in np.eye(x.size)
    ]
    np.testing.assert_allclose(g, fd, rtol=1e-6, atol=1e-7)


def test_table_power_partials_are_eq7_and_its_derivatives():
    lu = LinearUnitModel(5.18, 0.001, 0.02, 3.0, 3.12, 3.1)
    m = DoubleS(0.8, 3.0, 1.0)
    t = np.array([0.2, 0.7, 1.5, 2.3, 2.8])
    P, dP = table_power_partials(lu, m, t)
    np.testing.assert_allclose(P, table_power(lu, m.evaluate(t, 1), m.evaluate(t, 2)), rtol=1e-14)
    h = 1e-6
    fd = [
        (table_power_partials(lu, m, t + h)[0] - table_power_partials(lu, m, t - h)[0]) / (2 * h),
        (
            table_power_partials(lu, DoubleS(0.8, 3 + h, 1.0), t)[0]
            - table_power_partials(lu, DoubleS(0.8, 3 - h, 1.0), t)[0]
        )
        / (2 * h),
        (
            table_power_partials(lu, DoubleS(0.8, 3, 1 + h), t)[0]
            - table_power_partials(lu, DoubleS(0.8, 3, 1 - h), t)[0]
        )
        / (2 * h),
    ]
    np.testing.assert_allclose(dP, fd, rtol=1e-6, atol=1e-8)


def test_drives_choices_are_checked():
    with pytest.raises(DrakeCellError, match="a shared DC bus is a kind of non-regenerative drive"):
        Case.from_json({"regenerative": True, "shared_bus": True})  # version 0.1.0's two booleans
    with pytest.raises(DrakeCellError, match="drives 'solar'"):
        Case(drives="solar", via_timing="paper")
    assert Case(drives="per-drive", via_timing="paper") == Case(drives=Drives.PER_DRIVE, via_timing="paper")
    assert Case.from_json({"regenerative": False, "shared_bus": True}).drives is Drives.SHARED_BUS
    assert Case.from_json(Case(drives="shared-bus", via_timing="paper").to_json()) == Case(
        drives="shared-bus", via_timing="paper"
    )


def test_cli_takes_drives_and_refuses_a_contradiction(capsys):
    args = ["evaluate", "paper_literal", "--segment-times", "0.5,0.4,1.2,0.4,0.5"]
    assert main([*args, "--drives", "shared-bus"]) == 0
    assert "shared-bus drives" in capsys.readouterr().out
    assert main([*args, "--drives", "shared-bus", "--no-regen"]) == 2
    assert "--no-regen: means --drives per-drive" in capsys.readouterr().err

"""The free-form trajectory (beyond the paper): the B-spline against Drake's, exact gradients against finite
differences (every drive mode), and its optima at T = 3 s on the paper preset: below the 434's energy, every
via-point passed to 1e-9 m in the plant's forward kinematics, every limit met on a grid ten times the solver's,
the JSON exact, the exported samples' energy the reported one."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from conftest import PRESET, evaluate_at
from pydrake.math import RigidTransform

import drake_cell.cli as cli
from drake_cell import Case, DrakeCellError, Solution, evaluate, optimize
from drake_cell.case import DRIVES
from drake_cell.cell.case_model import CaseModel
from drake_cell.cell.drives import motor_samples
from drake_cell.numerics.piecewise import PiecewiseSpline
from drake_cell.optimization.solve import optimize_model
from drake_cell.optimization.tangencies import (
    TANGENCY_WATCH_CHECKS,
    TANGENT_BELOW,
    TangencyTouchedError,
    TangencyWatch,
)
from drake_cell.optimization.timing_program import TimingProblem
from drake_cell.paper.beyond434 import compare_free_form
from drake_cell.pipeline.evaluation import evaluate_vector, profiles
from drake_cell.pipeline.freeform import (
    control_point_metric,
    decision_vector,
    fit,
    held_entries,
    project,
    via_errors,
    whitening,
)
from drake_cell.pipeline.motion import every_segment, fit_motion, joint_samples, samples_at
from drake_cell.pipeline.peaks import quantities
from drake_cell.render.export import trajectory_table
from drake_cell.trajectories.bspline import (
    DEFAULT_CONTROL_POINTS,
    basis_matrix,
    interval_matrices,
    to_drake,
    to_piecewise,
)
from drake_cell.trajectories.double_s import table_power

# The targets of issue 12 (an independent SLSQP study, K = 60) at T = 3 s; the README gives the exact figures.
TARGETS = {
    "robot_regen": (Case(robot_only=True, via_timing="paper"), 15.80),
    "redundant_regen": (Case(via_timing="paper"), 16.65),
    "robot_non_regen": (Case(robot_only=True, drives="per-drive", via_timing="paper"), 20.50),
}


# ---- the B-spline ---------------------------------------------------------------------------------------


def test_piecewise_form_is_drakes_bspline(rng):
    """The knot intervals' quintics (exact Cox-de Boor) against Drake's BsplineTrajectory, orders 0-4, to 1e-12;
    the basis sums to one; equal first and last three control points give rest at both ends."""
    K, T = 17, 2.7
    P = rng.normal(size=(K, 3))
    P[1:3], P[-3:-1] = P[0], P[-1]
    spline, drake = to_piecewise(P, T), to_drake(P, T)
    t = np.concatenate([[0.0], np.sort(rng.uniform(0, T, 60)), [T]])
    for d in range(5):
        ref = np.array([drake.EvalDerivative(tk, d)[:, 0] for tk in t])
        scale = np.abs(ref).max()
        np.testing.assert_allclose(evaluate_at(spline, t, d), ref, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(basis_matrix(K, t / T, d) @ P / T**d, ref, rtol=0, atol=1e-12 * scale)
        if d in (1, 2):
            np.testing.assert_allclose(ref[[0, -1]], 0.0, atol=1e-12 * scale)
    np.testing.assert_allclose(interval_matrices(K).sum(axis=-1), np.eye(6)[0][None].repeat(K - 5, axis=0), atol=1e-15)


def test_structured_point_gradients_are_the_dense_ones(rng):
    """The B-spline's values and gradients at points, from its interval matrices, against the generic product with
    its dense coefficient gradients (PiecewiseSpline's), every order, slot and joint; bitwise zero where they are."""
    K, nv, nj = 14, 4, 3
    P = rng.normal(size=(K, nj))
    spline = to_piecewise(P, 2.5, np.array([1.0, 1.0, 1.0, 0.0]))
    M = interval_matrices(K)
    d_coeffs = np.zeros((nv + 6 * nj, K - 5, 6, nj))  # coeffs[i, k, j] = sum_r M[i, k, r] P[i + r, j], slot r nj + j
    for r in range(6):
        for j in range(nj):
            d_coeffs[nv + r * nj + j, :, :, j] = M[:, :, r]
    generic = PiecewiseSpline(spline.durations, spline.coeffs, d_coeffs, spline.d_durations, spline.slots)
    seg = rng.integers(0, K - 5, 40)
    basis = rng.normal(size=(40, 4, 6))
    (values, structured), (dense_values, dense_product) = spline.at_points(basis, seg), generic.at_points(basis, seg)
    assert structured.shape == dense_product.shape == (4, nv + 18, 3, 40)
    np.testing.assert_array_equal(values, dense_values)
    np.testing.assert_allclose(structured, dense_product, rtol=1e-14, atol=1e-14)
    assert np.all(structured[:, nv - 1] == 0.0) and np.all((structured == 0) == (dense_product == 0))


# ---- exact gradients ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "case",
    [
        Case(robot_only=True, via_timing="paper"),
        Case(via_timing="synchronized", drives="per-drive"),
        Case(drives="shared-bus", via_timing="synchronized"),
        Case(robot_only=True, position_limits=True, via_timing="paper"),
    ],
    ids=["robot_regen", "synchronized_per_drive", "synchronized_shared_bus", "robot_position_limits"],
)
def test_free_form_gradients_match_finite_differences(cell, rng, case):
    """The program's cost and every constraint row (peaks, reach, position limits, via-points) against central
    differences, in the pass times, t_a and a sample of the control points, at a generic motion."""
    model_434 = CaseModel.build(cell, case)
    model = CaseModel.build(cell, case, control_points=20)
    rec = optimize_model(model_434, cycle_time=3.0)
    x = fit(model, model_434.vector(rec.timing), rec.robot_trajectory)
    x[model.num_vars :] += 1e-3 * rng.normal(size=x.size - model.num_vars)  # off the 434's fit
    problem = TimingProblem(model, cycle_time=3.0)
    cost, d_cost, _, d_g = problem.functions.compute(x, gradient=True)
    held = np.arange(model.num_vars, model.num_vars + 9)
    free = np.setdiff1d(np.arange(model.num_vars, x.size), held)
    for k in [*range(model.num_vars), *rng.choice(free, 8, replace=False)]:
        h = 1e-8  # small enough that no peak's point leaves its cell of the lattice
        e = np.zeros_like(x)
        e[k] = h
        (cp, gp), (cm, gm) = problem.functions.values(x + e), problem.functions.values(x - e)
        assert d_cost[k] == pytest.approx((cp - cm) / (2 * h), rel=1e-5, abs=1e-5), k
        np.testing.assert_allclose(d_g[:, k], (gp - gm) / (2 * h), rtol=1e-4, atol=1e-5, err_msg=str(k))
    _, d_err = via_errors(model, x, gradient=True)
    for k in [*range(model.num_vars), *rng.choice(free, 4, replace=False)]:
        e = np.zeros_like(x)
        e[k] = 1e-7
        fd = (via_errors(model, x + e)[0] - via_errors(model, x - e)[0]) / 2e-7
        np.testing.assert_allclose(d_err[k], fd, rtol=1e-5, atol=1e-8, err_msg=str(k))


def test_screened_program_rows_carry_the_full_programs_gradients(cell, rng):
    """With the limit rows screened (only those near their bound in the program), the cost, its gradient and the
    program's rows (values and Jacobian) are the full program's; the rows left out are not computed (NaN, and no
    Jacobian row)."""
    case = Case(robot_only=True, via_timing="paper")
    model_434 = CaseModel.build(cell, case)
    model = CaseModel.build(cell, case, control_points=20)
    rec = optimize_model(model_434, cycle_time=3.0)
    x = fit(model, model_434.vector(rec.timing), rec.robot_trajectory)
    full, screened = TimingProblem(model, cycle_time=3.0), TimingProblem(model, cycle_time=3.0)
    screened.screen(x, fresh=True)
    assert 0 < len(screened.limits.rows) < full.limits.n_g
    cost, d_cost, g, d_g = full.functions.compute(x, gradient=True)
    s_cost, s_d_cost, s_g, s_d_g = screened.functions.compute(x, gradient=True)
    assert s_cost == cost
    np.testing.assert_array_equal(s_d_cost, d_cost)
    program = np.concatenate([screened.limits.rows, np.arange(full.limits.n_g, len(g))])
    np.testing.assert_array_equal(s_g[program], g[program])
    np.testing.assert_array_equal(s_d_g, d_g[program])
    assert np.isnan(np.delete(s_g, program)).all()


def test_whitening_is_the_metrics_cholesky_factor(cell):
    """U^T U is the control points' metric, and U times its inverse the identity."""
    model_434 = CaseModel.build(cell, Case(via_timing="paper"))
    model = CaseModel.build(cell, Case(via_timing="paper"), control_points=20)
    rec = optimize_model(model_434, cycle_time=3.0)
    x = fit(model, model_434.vector(rec.timing), rec.robot_trajectory)
    free = TimingProblem(model, cycle_time=3.0).variables.free
    U, inverse = whitening(model, x, free)
    metric = control_point_metric(model, x)[np.ix_(free, free)]
    np.testing.assert_allclose(U.T @ U, metric, rtol=0, atol=1e-12 * np.abs(metric).max())
    np.testing.assert_allclose(U @ inverse, np.eye(len(free)), rtol=0, atol=1e-10)
    assert np.array_equal(U, np.triu(U))


# ---- the optima at T = 3 s --------------------------------------------------------------------------------


CASES = {**{name: case for name, (case, _) in TARGETS.items()}, "synchronized_regen": Case(via_timing="synchronized")}


@pytest.fixture(scope="module")
def optima(cell):
    """(434 optimum, free-form optimum) of each case at T = 3 s."""
    return {
        name: (
            optimize(cell, case, cycle_time=3.0, branch="elbow+"),
            optimize(cell, case, cycle_time=3.0, trajectory="bspline", branch="elbow+"),
        )
        for name, case in CASES.items()
    }


@pytest.mark.parametrize("name", CASES)
def test_free_form_needs_less_energy_than_the_434(optima, name):
    s434, free = optima[name]
    assert free.success, free.detail
    assert free.trajectory == "bspline" and free.evaluation.bspline.num_control_points() == DEFAULT_CONTROL_POINTS
    print(f"{name}: 434 {s434.energy_total_J:.4f} J, free form {free.energy_total_J:.4f} J; {free.detail}")
    assert free.energy_total_J < s434.energy_total_J - 0.1


@pytest.mark.parametrize("name", TARGETS)
def test_free_form_reaches_the_independent_studys_energy(optima, name):
    """The issue's targets at T = 3 s, from an independent SLSQP study of the same model (a quintic B-spline of 60
    control points)."""
    assert optima[name][1].energy_total_J <= TARGETS[name][1]


@pytest.mark.parametrize("name", ["robot_regen", "redundant_regen"])
def test_no_small_step_from_the_free_forms_optimum_lowers_its_energy(cell, optima, name, rng):
    """Eighty steps of 1e-4 of the control points' largest magnitude along random directions of the free control
    points (projected onto the via-points again) from the regenerative optimum: none lowers the exact energy by
    more than 1e-7 relative. (The solve stalled on the quill's Coulomb kink, 15.8037 J before its kept stretch,
    has steps that lower it by 2.8e-6.)"""
    free = optima[name][1]
    model = CaseModel.build(cell, free.case, control_points=DEFAULT_CONTROL_POINTS)
    x = decision_vector(model, free.timing, free.robot_trajectory)
    problem = TimingProblem(model, cycle_time=3.0)
    energy = problem.check.energy(x)
    index, _ = held_entries(model)
    moved = np.setdiff1d(np.arange(model.num_vars, len(x)), index)
    h = 1e-4 * np.max(np.abs(x[moved]))
    changes = []
    for _ in range(40):
        d = np.zeros_like(x)
        d[moved] = rng.normal(size=moved.size)
        for y in (x + h * d / np.linalg.norm(d), x - h * d / np.linalg.norm(d)):
            y = project(model, y)
            assert problem.check.violation(y)[0] <= 0
            changes.append((problem.check.energy(y) - energy) / energy)
    print(f"{name}: {energy:.5f} J, the lowest step changes E by {min(changes):.2e} (relative)")
    assert min(changes) > -1e-7


def test_a_kept_tangency_holds_its_whole_stretch(cell, optima):
    """At the robot alone's regenerative optimum a velocity touches zero again: it is kept with every knot interval
    around it on which that joint's velocity stays on its side (a fine grid of each: nowhere past -near), each
    interval once, and no further (the intervals beyond each end cross to the other side, or end the cycle)."""
    free = optima["robot_regen"][1]
    model = CaseModel.build(cell, free.case, control_points=DEFAULT_CONTROL_POINTS)
    x = decision_vector(model, free.timing, free.robot_trajectory)
    problem = TimingProblem(model, cycle_time=3.0)
    assert problem.keep_tangencies_at(x)
    seg, joint, _, _, side = problem.tangencies.kept
    assert len(set(zip(seg.tolist(), joint.tolist(), strict=True))) == seg.size
    motion = fit_motion(model, x, clamp=True)
    nseg = motion.num_segments
    near = TANGENT_BELOW * problem.check.peaks(x).speed
    s = np.linspace(0.0, 1.0, 201)

    def lowest(k: int, j: int, sign: float) -> float:
        return float(np.min(sign * joint_samples(motion, np.full(s.size, k), s).q[1][j]))

    stretches = []
    for j, sign in set(zip(joint.tolist(), side.tolist(), strict=True)):
        kept = np.sort(seg[(joint == j) & (side == sign)])
        for run in np.split(kept, np.nonzero(np.diff(kept) > 1)[0] + 1):  # the contiguous stretches
            assert all(lowest(k, j, sign) > -near[j] for k in run)
            for beyond in (run[0] - 1, run[-1] + 1):
                assert beyond in (0, nseg - 1) or lowest(beyond, j, sign) <= -near[j]
            stretches.append(f"j{j + 1} {'+' if sign > 0 else '-'} intervals {run[0]}-{run[-1]}")
    print(f"kept of {nseg} knot intervals: {', '.join(sorted(stretches))}")


def test_the_tangency_watch_ends_a_run_on_what_keeping_keeps(cell, optima):
    """The watch's check (its peak speeds from the velocity's extremes) finds at the redundant cell's regenerative
    optimum the tangencies that keeping them (with the exact peaks) keeps; it ends the run at the check where one
    of them has been touched TANGENCY_WATCH_CHECKS times, with that point, and never at the 434's fit, where no
    velocity touches zero."""
    free = optima["redundant_regen"][1]
    model = CaseModel.build(cell, free.case, control_points=DEFAULT_CONTROL_POINTS)
    x = decision_vector(model, free.timing, free.robot_trajectory)
    problem = TimingProblem(model, cycle_time=3.0)
    cheap, exact = problem.tangencies.find(x), problem.tangencies.find(x, problem.check.peaks(x).speed)
    assert cheap is not None and exact is not None
    for a, b in zip(cheap, exact, strict=True):
        np.testing.assert_array_equal(a, b)
    watch = TangencyWatch()
    for _ in range(TANGENCY_WATCH_CHECKS - 1):
        watch.check(x, problem.tangencies.find(x))
    assert watch.x is None
    with pytest.raises(TangencyTouchedError):
        watch.check(x, problem.tangencies.find(x))
    np.testing.assert_array_equal(watch.x, x)
    s434 = optima["redundant_regen"][0]
    start = fit(model, CaseModel.build(cell, free.case).vector(s434.timing), s434.robot_trajectory)
    watch = TangencyWatch()
    for _ in range(2 * TANGENCY_WATCH_CHECKS):
        watch.check(start, problem.tangencies.find(start))
    assert watch.touched == {}


@pytest.mark.parametrize("name", CASES)
def test_free_form_passes_every_via_point_in_the_plants_kinematics(cell, optima, name):
    """The tool frame's origin at each pass time t_k, by the plant with the table where the via plan puts it
    (synchronized: where it is at t_k; paper: at its start for the pick half, at its end for the place half),
    against the via-point in the workpiece frame that the plant carries there."""
    evaluation = optima[name][1].evaluation
    t = evaluation.timing.via_times_s
    q = evaluation.robot_trajectory.vector_values(t.tolist()).T
    model = CaseModel.build(cell, evaluation.case)
    q4, _ = model.plan.table_positions(model.vector(evaluation.timing))
    if evaluation.case.via_timing == "synchronized" and not evaluation.case.robot_only:
        np.testing.assert_allclose(q4, evaluation.table_trajectory.motion.evaluate(t), rtol=0, atol=1e-15)
    plant, context = cell.plant, cell.plant.CreateDefaultContext()
    tool, workpiece = cell.roles.tool_frame, cell.roles.workpiece_frame
    offset = RigidTransform(np.asarray(cell.config.linear_unit.workpiece_offset_m, dtype=float))
    p_TV = np.asarray(cell.config.task.via_points_m)
    for k in range(len(t)):
        full = np.zeros(plant.num_positions())
        full[cell.robot_q_index], full[cell.table_q_index] = q[k], q4[k]
        plant.SetPositions(context, full)
        X_WT = workpiece.CalcPoseInWorld(context) @ offset
        miss = tool.CalcPoseInWorld(context).translation() - X_WT.multiply(p_TV[k])
        assert np.linalg.norm(miss) <= 1e-9, (k, miss)


@pytest.mark.parametrize("name", CASES)
def test_free_form_meets_every_limit_on_a_grid_ten_times_the_solvers(cell, optima, name):
    free = optima[name][1]
    model = CaseModel.build(cell, free.case, control_points=DEFAULT_CONTROL_POINTS)
    x = decision_vector(model, free.timing, free.robot_trajectory)
    s = np.linspace(0.0, 1.0, 10 * (len(model.solver_nodes) + 2))
    f, _ = quantities(samples_at(model, fit_motion(model, x), *every_segment(model.num_spline_segments, s)))
    bounds = model.limits.stacked()
    assert float(np.max(np.abs(f).max(axis=-1) / bounds - 1.0)) <= 1e-6
    assert free.max_violation <= 1e-6


def test_free_form_json_round_trip_and_reevaluation_are_exact(cell, optima):
    free = optima["redundant_regen"][1]
    back = Solution.from_json(json.loads(free.dumps()))
    assert back.to_json() == free.to_json()
    np.testing.assert_array_equal(back.evaluation.bspline.control_points(), free.evaluation.bspline.control_points())
    again = evaluate(cell, back.case, back.timing, back.evaluation.bspline)
    assert again.energy_total_J == free.energy_total_J
    np.testing.assert_array_equal(again.joint_range, free.evaluation.joint_range)


@pytest.mark.parametrize("drives", ["regenerative", "per-drive", "shared-bus"])
def test_a_free_form_is_evaluated_under_every_drive_mode(cell, optima, drives):
    """The redundant optimum's B-spline evaluated with each drive mode: its evaluation survives a JSON round trip
    whole, and evaluating the round trip's B-spline gives the same energy."""
    free = optima["redundant_regen"][1]
    e = evaluate(cell, Case(drives=drives, via_timing="paper"), free.timing, free.evaluation.bspline)
    back = type(e).from_json(json.loads(json.dumps(e.to_json())))
    assert back.to_json() == e.to_json()
    assert evaluate(cell, back.case, back.timing, back.bspline).energy_total_J == e.energy_total_J


def test_a_free_form_orders_the_drive_modes(cell, optima):
    """At one free-form motion the drives order as they must: regenerative <= shared bus <= per-drive + the table's
    braking energy (per-drive credits it by the signed Eq. 21; tests/test_shared_bus.py)."""
    free = optima["redundant_regen"][1]
    evaluations = {
        d: evaluate(cell, Case(drives=d, via_timing="paper"), free.timing, free.evaluation.bspline) for d in DRIVES
    }
    energies = {d: ev.energy_total_J for d, ev in evaluations.items()}
    t = np.linspace(0.0, free.timing.cycle_time_s, 100_001)
    per_drive = evaluations["per-drive"]
    model = CaseModel.build(cell, per_drive.case, control_points=DEFAULT_CONTROL_POINTS)
    braking = float(np.trapezoid(np.maximum(-profiles(model, per_drive, t)["table_power"], 0.0), t))
    assert energies["regenerative"] <= energies["shared-bus"] <= energies["per-drive"] + braking * (1 + 1e-4)


@pytest.mark.parametrize("name", ["robot_regen", "robot_non_regen"])
@pytest.mark.parametrize("family", [0, 1], ids=["434", "bspline"])
def test_exported_samples_integrate_to_the_reported_energy(cell, optima, name, family):
    """The motor and table power from the exported 1 kHz positions, velocities and accelerations (Eqs. 1-4, 7),
    integrated by the trapezoid rule: the reported energy to 1e-3."""
    rec = optima[name][family]
    header, rows = trajectory_table(cell, rec.evaluation, 1000.0)
    assert header[0] == "t [s]" and header[1] == "q j1 [rad]" and header[3] == "q j3 [m]" and len(header) == 13
    t, q, qd, qdd = rows[:, 0], rows[:, 1:5], rows[:, 5:9], rows[:, 9:13]
    assert np.allclose(np.diff(t[:-1]), 1e-3) and t[-1] == pytest.approx(rec.evaluation.cycle_time_s, abs=1e-12)
    model = CaseModel.build(cell, rec.case)
    P = motor_samples(model.drive, model.dynamics.tau(q[:, :3].T, qd[:, :3].T, qdd[:, :3].T), qd[:, :3].T).power
    if not rec.case.regenerative:
        P = np.maximum(P, 0.0)
    P_total = P.sum(axis=0) + table_power(model.linear_unit, qd[:, 3], qdd[:, 3])
    assert np.trapezoid(P_total, t) == pytest.approx(rec.energy_total_J, rel=1e-3)


# ---- the command line ---------------------------------------------------------------------------------------


def test_optimize_and_trajectory_commands(tmp_path, capsys, optima):
    """`optimize --trajectory bspline --json` prints the free form's Solution; `trajectory` writes its samples;
    a bad rate or output path is one line and exit code 2."""
    argv = ["optimize", str(PRESET), "--robot-only", "--cycle-time", "3", "--trajectory", "bspline", "--json"]
    assert cli.main(argv) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["trajectory"] == "bspline" and "control_points" in data["evaluation"]["robot_trajectory"]
    assert data["evaluation"]["energy_J"]["total"] == pytest.approx(optima["robot_regen"][1].energy_total_J, rel=1e-9)
    optimum = tmp_path / "optimum.json"
    optimum.write_text(json.dumps(data))
    out = tmp_path / "deep" / "trajectory.csv"
    assert cli.main(["trajectory", str(optimum), "--rate", "250", "-o", str(out)]) == 2  # no folder "deep"
    assert "no folder" in capsys.readouterr().err and not out.parent.exists()
    out.parent.mkdir()
    assert cli.main(["trajectory", str(optimum), "--rate", "250", "-o", str(out)]) == 0
    lines = out.read_text().splitlines()
    assert lines[0].startswith("t [s],q j1 [rad],q j2 [rad],q j3 [m],q j4 [m],qd j1 [rad/s]")
    assert len(lines) == 1 + 751
    capsys.readouterr()
    for argv in (
        ["--rate", "0", "-o", str(out)],
        ["--rate", "nan", "-o", str(out)],
        ["--rate", "100", "-o", str(tmp_path)],
    ):
        assert cli.main(["trajectory", str(optimum), *argv]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "error" in err, err


def test_evaluate_rejects_a_bspline_that_is_not_the_timings(cell, optima):
    free = optima["robot_regen"][1]
    other = optima["redundant_regen"][1]
    with pytest.raises(DrakeCellError, match="end via-points|control points over"):
        evaluate(cell, other.case, other.timing, free.evaluation.bspline)


def test_reported_energy_is_the_exact_energy_of_the_returned_motion(cell, optima):
    for _, free in optima.values():
        model = CaseModel.build(cell, free.case, control_points=DEFAULT_CONTROL_POINTS)
        x = decision_vector(model, free.timing, free.robot_trajectory)
        assert evaluate_vector(model, x).energy_total_J == pytest.approx(free.energy_total_J, rel=1e-12)


def test_sweep_command_with_the_free_form(tmp_path, optima):
    out = tmp_path / "sweep.csv"
    argv = ["sweep", str(PRESET), "--robot-only", "--from", "3", "--to", "3", "--trajectory", "bspline", "-o", str(out)]
    assert cli.main(argv) == 0
    rows = list(csv.DictReader(out.read_text().splitlines()))
    assert len(rows) == 1 and rows[0]["configuration"] == "robot_only, regen, bspline"
    assert rows[0]["status"] == "optimal"
    assert float(rows[0]["energy_total_J"]) == pytest.approx(optima["robot_regen"][1].energy_total_J, rel=1e-6)


def test_beyond_the_434_comparison(cell):
    """The study's numbers: the free form against the 434 at T and with T free, savings in J and %."""
    c = compare_free_form(cell, Case(robot_only=True, via_timing="paper"), 3.0, (2.8, 3.6), control_points=20)
    data = c.to_json()
    assert set(data["status"].values()) == {"optimal"}
    for key, saving in (("at_cycle_time", c.saving_at_cycle_time), ("free_cycle_time", c.saving_free_cycle_time)):
        d = data[key]
        assert d["saving_J"] == pytest.approx(d["energy_434_J"] - d["energy_free_form_J"], rel=1e-12)
        assert d["saving_percent"] == pytest.approx(100 * d["saving_J"] / d["energy_434_J"], rel=1e-12)
        assert saving.saving_J > 0.1  # the free form of only 20 control points already saves > 0.1 J
    assert 2.8 - 1e-9 <= data["free_cycle_time"]["cycle_time_free_form_s"] <= 3.6 + 1e-9  # at a bound to rounding
    assert c.free_cycle_time[1].energy_total_J <= c.at_cycle_time[1].energy_total_J * (1 + 1e-9)

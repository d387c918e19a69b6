"""The optimiser (Eq. 22): feasibility on a finer grid, solver agreement, local optimality, failures.

Each check is against something the solver did not compute itself: the exact model
on a grid ten times finer than the solver's, a second solver, perturbations of the
optimum, scipy's finite differences of the functions handed to the solver.
"""

from __future__ import annotations

import json
import logging
import subprocess
import sys

import numpy as np
import pytest
from conftest import PRESET, REPO

from drake_cell.case import Case
from drake_cell.cell.case_model import FEASIBILITY_TOLERANCE, CaseModel
from drake_cell.optimization.cycle_time_sweep import SweepRange, sweep_model
from drake_cell.optimization.solution import Status
from drake_cell.optimization.solve import initial_guesses, optimize_model, scale_to
from drake_cell.optimization.timing_program import SCREEN, TimingProblem
from drake_cell.pipeline.evaluation import evaluate_vector, profiles
from drake_cell.pipeline.motion import every_segment, fit_motion, samples_at
from drake_cell.pipeline.peaks import quantities

CASES = {
    "robot_regen": Case(robot_only=True, via_timing="paper"),
    "redundant_regen": Case(via_timing="paper"),
    "redundant_non_regen": Case(drives="per-drive", via_timing="paper"),
    "robot_non_regen": Case(robot_only=True, drives="per-drive", via_timing="paper"),
    "robot_regen_limits": Case(robot_only=True, position_limits=True, via_timing="paper"),  # beyond the paper
}


@pytest.fixture(scope="module")
def models(cell):
    return {k: CaseModel.build(cell, c) for k, c in CASES.items()}


@pytest.fixture(scope="module")
def optima(models):
    return {k: optimize_model(model, cycle_time=3.0) for k, model in models.items()}


def _energy(model: CaseModel, x: np.ndarray) -> float:
    """The exact energy of a timing vector, evaluated afresh."""
    return evaluate_vector(model, x).energy_total_J


def _fine_violation(model: CaseModel, x: np.ndarray) -> float:
    """Largest relative excess of any bounded quantity over its limit, on a grid 10x the solver's."""
    s = np.linspace(0.0, 1.0, 10 * (len(model.solver_nodes) + 2))
    f, _ = quantities(samples_at(model, fit_motion(model, x), *every_segment(model.num_segments, s)))
    lim = model.limits
    bounds = np.stack([lim.speed, lim.acceleration, lim.jerk, lim.motor_torque_Nm, lim.motor_power_W])
    return float(np.max(np.abs(f).max(axis=-1) / bounds - 1.0))


@pytest.mark.parametrize("name", CASES)
def test_solution_meets_every_constraint_on_a_finer_grid(optima, models, name):
    rec, model = optima[name], models[name]
    assert rec.success, rec.detail
    x = model.vector(rec.timing)
    nseg = model.num_segments
    assert np.sum(x[:nseg]) == pytest.approx(3.0, abs=1e-9)
    assert np.all(x[:nseg] >= model.cell.config.numerics.min_segment_time_s - 1e-12)
    if not model.case.robot_only:
        assert 0 < x[-1] <= 1.5 + 1e-12
    assert _fine_violation(model, x) <= 1e-6
    assert rec.max_violation <= 1e-6


def test_reported_energy_is_the_exact_energy_of_the_returned_timing(optima, models):
    for name, rec in optima.items():
        model = models[name]
        again = evaluate_vector(model, model.vector(rec.timing))
        assert rec.evaluation.energy_total_J == pytest.approx(again.energy_total_J, rel=1e-12)


@pytest.mark.parametrize("T", [2.6, 3.0, 4.5])
def test_snopt_and_ipopt_reach_the_same_energy(models, T, caplog):
    """...and IPOPT, which takes no variable scaling, is not given SNOPT's (Drake warned on every solve)."""
    model = models["redundant_regen"]
    with caplog.at_level(logging.WARNING, logger="drake"):
        e = {s: optimize_model(model, cycle_time=T, solver=s) for s in ("snopt", "ipopt")}
    assert [r.getMessage() for r in caplog.records if r.name == "drake"] == []
    assert all(r.success for r in e.values()), {s: r.detail for s, r in e.items()}
    es, ei = (e[s].evaluation.energy_total_J for s in ("snopt", "ipopt"))
    assert abs(es - ei) / min(es, ei) <= 0.005


@pytest.mark.parametrize("name", ["redundant_regen", "robot_non_regen"])
def test_no_small_feasible_perturbation_lowers_the_energy(optima, models, name):
    """First-order check: moves that keep sum T_i = T and the limits never lower E (to the solver's tolerance)."""
    rec, model = optima[name], models[name]
    x0 = model.vector(rec.timing)
    e0 = rec.evaluation.energy_total_J
    nseg = model.num_segments
    rng = np.random.default_rng(3)
    problem = TimingProblem(model, cycle_time=3.0)
    tol = 1e-7
    tried = 0
    for _ in range(60):
        d = rng.normal(size=x0.size)
        d[:nseg] -= d[:nseg].mean()  # keep the cycle time
        for step in (1e-3, 1e-4):
            x = x0 + step * d / np.linalg.norm(d)
            if np.any(x[:nseg] < model.cell.config.numerics.min_segment_time_s):
                continue
            if problem.check.violation(x)[0] > 0:
                continue
            tried += 1
            e = _energy(model, model.vector(model.timing(x)))
            assert e >= e0 * (1 - tol), (step, e - e0)
    assert tried > 20


@pytest.mark.parametrize("name", ["redundant_regen", "redundant_non_regen", "robot_regen_limits"])
def test_gradients_handed_to_the_solver_match_central_differences(models, name):
    model = models[name]
    problem = TimingProblem(model, cycle_time=3.0)
    # A generic timing: the symmetric guesses tie peaks at both ends of a segment, where max() has no derivative.
    x = initial_guesses(model, 3.0)["chord"] * np.random.default_rng(5).uniform(0.9, 1.1, model.num_vars)
    cost, d_cost, g, dg = problem.functions.at(x)
    eps = 1e-6
    fd_cost, fd_g = np.zeros_like(d_cost), np.zeros_like(dg)
    for k in range(x.size):
        xp, xm = x.copy(), x.copy()
        xp[k] += eps
        xm[k] -= eps
        fp, fm = problem.functions.at(xp), problem.functions.at(xm)
        fd_cost[k] = (fp[0] - fm[0]) / (2 * eps)
        fd_g[:, k] = (fp[2] - fm[2]) / (2 * eps)
    np.testing.assert_allclose(d_cost, fd_cost, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(dg, fd_g, rtol=1e-5, atol=1e-6)
    value_cost, value_g = problem.functions.values(x)  # the same values without any gradient
    np.testing.assert_allclose(value_cost, cost, rtol=1e-13)
    np.testing.assert_allclose(value_g, g, rtol=1e-12, atol=1e-14)


def test_position_limits_hold_at_their_optimum_and_cost_energy(optima, models):
    """Without the limits the quill rises past its 0.4 m stroke at T = 3 s; with them it stays within
    (checked on a dense grid of the returned timing), and the energy is no lower."""
    model = models["robot_regen_limits"]
    free, held = optima["robot_regen"], optima["robot_regen_limits"]
    assert held.success, held.detail
    lower, upper = model.cell.position_limits
    t = np.linspace(0.0, 3.0, 60001)
    # the joint positions of a timing re-fitted afresh (not the solution's own trajectory)
    q_free, q_held = (profiles(model, evaluate_vector(model, model.vector(r.timing)), t)["q"] for r in (free, held))
    span = upper - lower
    print(
        f"highest quill: {q_free[:, 2].max():.4f} m free, {q_held[:, 2].max():.4f} m held; "
        f"E {free.evaluation.energy_total_J:.4f} J -> {held.evaluation.energy_total_J:.4f} J"
    )
    assert q_free[:, 2].max() > upper[2]  # the limits matter here
    assert np.all(q_held <= upper + 1e-6 * span) and np.all(q_held >= lower - 1e-6 * span)
    assert held.evaluation.energy_total_J >= free.evaluation.energy_total_J * (1 - 1e-9)


def test_a_limit_left_out_at_the_start_is_brought_back_where_it_binds(models):
    """The program holds only the limit rows above SCREEN of their bound at its start. From the chord guess of a
    6 s cycle (every peak below that) at T = 2.2 s, the robot alone's first run ends past the power limit of j3;
    the rows that came near join the program, and the answer is the one from optimize's own starts, at that
    limit, with every row checked on the exact model."""
    model = models["robot_regen"]
    problem = TimingProblem(model, cycle_time=2.2)
    x0 = initial_guesses(model, 6.0)["chord"]
    assert np.max(problem.functions.values(x0)[1][: problem.limits.n_peaks]) < SCREEN
    got = problem.solve(x0, "snopt", "chord@6s")
    reference = optimize_model(model, cycle_time=2.2)
    assert got.success and reference.success, got.detail
    assert "again with the limits that came near" in got.detail
    assert got.binding.startswith("peak motor power of j3") and got.max_violation <= FEASIBILITY_TOLERANCE
    assert got.evaluation.energy_total_J == pytest.approx(reference.evaluation.energy_total_J, rel=1e-9)


def test_free_cycle_time_is_no_worse_than_the_sweep(models):
    model = models["redundant_regen"]
    free = optimize_model(model, cycle_time_range=(2.0, 7.0))
    assert free.success, free.detail
    swept = sweep_model(model, SweepRange(4.0, 2.0, 0.25), progress=False)
    best_T, best = swept.best()
    assert free.evaluation.energy_total_J <= best.evaluation.energy_total_J * (1 + 1e-6)
    assert abs(free.evaluation.cycle_time_s - best_T) <= 0.5


def test_sweep_stops_with_a_clear_infeasible_status(models):
    model = models["robot_regen"]
    result = sweep_model(model, SweepRange(3.0, 0.6, 0.2), progress=False)
    assert result.stopped_at_s is not None, "the sweep should reach a cycle time the drives cannot follow"
    last = result.solutions[-1]
    assert last.status in (Status.INFEASIBLE, Status.FAILED) and not last.success
    assert last.status in ("infeasible", "failed")
    assert last.evaluation is None
    assert result.shortest_feasible_s == pytest.approx(result.stopped_at_s + 0.2)
    assert all(r.success for r in result.solutions[:-1])


@pytest.mark.parametrize("name", ["robot_regen", "redundant_non_regen"])
def test_sweep_has_no_poor_local_optima(models, name):
    """Each optimum is no worse than a solve started from its shorter neighbour's optimum, scaled."""
    model = models[name]
    result = sweep_model(model, SweepRange(4.0, 2.5, 0.5), progress=False)
    pts = result.feasible
    assert len(pts) >= 3
    for (T, rec), (_, shorter) in zip(pts[:-1], pts[1:], strict=True):
        x0 = scale_to(model, model.vector(shorter.timing), T)
        again = TimingProblem(model, cycle_time=T).solve(x0, start="shorter")
        if again.success:
            assert rec.evaluation.energy_total_J <= again.evaluation.energy_total_J * (1 + 1e-6), T


def test_infeasible_cycle_time_exits_nonzero_with_the_binding_limit():
    out = subprocess.run(
        [sys.executable, "-m", "drake_cell.cli", "optimize", str(PRESET), "--cycle-time", "0.8", "--robot-only"],
        capture_output=True,
        text=True,
        cwd=REPO,
    )
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr
    assert "peak" in lines[0] or "segment time" in lines[0]


def test_position_limits_flag_of_optimize():
    """`optimize --position-limits` records the case and returns a timing whose joint ranges are
    within the URDF's limits; the flag belongs to optimize and sweep only."""
    run = [sys.executable, "-m", "drake_cell.cli"]
    args = [str(PRESET), "--robot-only", "--cycle-time", "3", "--position-limits", "--json"]
    out = subprocess.run(run + ["optimize", *args], capture_output=True, text=True, cwd=REPO)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["case"]["position_limits"] is True
    assert d["status"] == "optimal", d["detail"]
    e = d["evaluation"]
    assert e["case"]["position_limits"] is True
    upper, lower = e["joint_position_limit"]["upper"], e["joint_position_limit"]["lower"]
    for j in range(3):
        tol = 1e-6 * (upper[j] - lower[j])
        assert lower[j] - tol <= e["joint_range"]["min"][j] and e["joint_range"]["max"][j] <= upper[j] + tol
    bad = subprocess.run(run + ["evaluate", str(PRESET), "--segment-times", "0.6,0.6,0.6,0.6,0.6", "--position-limits"],
                         capture_output=True, text=True, cwd=REPO)  # fmt: skip
    assert bad.returncode == 2 and "--position-limits" in bad.stderr


def test_optimize_json_evaluates_to_the_same_energy():
    run = [sys.executable, "-m", "drake_cell.cli"]
    out = subprocess.run(
        run + ["optimize", str(PRESET), "--cycle-time", "3", "--json"],
        capture_output=True,
        text=True,
        cwd=REPO,
        check=True,
    )
    opt = json.loads(out.stdout)
    assert opt["status"] == "optimal" and opt["evaluation"]["cycle_time_s"] == pytest.approx(3.0)
    assert sum(opt["timing"]["segment_times_s"]) == pytest.approx(3.0)
    times = ",".join(repr(t) for t in opt["timing"]["segment_times_s"])
    ta = repr(opt["timing"]["accel_time_s"])
    ev = subprocess.run(
        run
        + ["evaluate", str(PRESET), "--segment-times", times, "--accel-time", ta, "--branch", opt["branch"], "--json"],
        capture_output=True,
        text=True,
        cwd=REPO,
        check=True,
    )
    again = json.loads(ev.stdout)
    assert again["energy_J"]["total"] == pytest.approx(opt["evaluation"]["energy_J"]["total"], rel=1e-9)


def test_synchronized_optimum_touches_every_via_point_in_the_workpiece_frame(cell):
    """With synchronized via timing the table may not run ahead of the robot: every via-point is reached
    in the table frame, within the reach, and the reach constraint's gradient is exact."""
    model = CaseModel.build(cell, Case(via_timing="synchronized"))
    rec = optimize_model(model, cycle_time=3.0)
    assert rec.success, rec.detail
    x = model.vector(rec.timing)
    plan = model.plan
    r, dr = plan.reach_excess(x, gradient=True)
    assert np.all(r <= 1e-9)
    h = 1e-6
    fd = np.array(
        [(plan.reach_excess(x + h * e)[0] - plan.reach_excess(x - h * e)[0]) / (2 * h) for e in np.eye(x.size)]
    )
    np.testing.assert_allclose(dr, fd, atol=1e-6)
    t_via = np.concatenate([[0.0], np.cumsum(x[:-1])])
    prof = profiles(model, rec.evaluation, t_via)
    p_TE = cell.in_workpiece_frame(cell.tool_positions(prof["q"]), prof["q4"])  # the plant's kinematics
    np.testing.assert_allclose(p_TE, cell.config.task.via_points_m, atol=1e-9)

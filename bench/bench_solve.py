"""One energy-optimal solve (paper task, redundant cell, regenerative, T = 3 s, cold start), against SLSQP;
and one free-form solve of the same case (the B-spline of the default K, warm-started from the 434 optimum),
against the 434's solve time of the same run. The free form's SNOPT path on the energy's kinks is chaotic: a
start moved by rounding (1e-13 relative) can take twice the evaluations of another. Its figure is the median
over the fitted start and BSPLINE_STARTS - 1 such neighbours of it (a fixed seed), not the luck of one path.

Ours: the MathematicalProgram with exact gradients, solved by SNOPT. Baseline, in
the same run: scipy's SLSQP on finite-difference gradients of the same model
(the same cost and constraint values, computed without gradients) from the same
starts, what a Python user would reach for. The two are timed interleaved (one SLSQP solve after every third of
ours), so that the machine's drift over a run falls on both alike. Also the largest relative excess of our energy
over SLSQP's, over a handful of cycle times and all four cases.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import minimize

from drake_cell import Case, Cell, Drives
from drake_cell.cell.case_model import CaseModel
from drake_cell.cell.presets import MODELS_DIR
from drake_cell.optimization.solve import initial_guesses, optimize_model
from drake_cell.optimization.timing_program import TimingProblem
from drake_cell.pipeline import freeform
from drake_cell.pipeline.evaluation import evaluate_vector
from drake_cell.trajectories.bspline import DEFAULT_CONTROL_POINTS

PRESET = MODELS_DIR / "paper_literal.yaml"
RUNS = 10
SLSQP_EVERY = 3  # one SLSQP solve after every third of ours (4 of 10): it takes ten times as long
CASES = [
    Case(robot_only=r, drives=d, via_timing="paper")
    for r in (True, False)
    for d in (Drives.REGENERATIVE, Drives.PER_DRIVE)
]
CYCLE_TIMES = (2.5, 3.0, 4.0, 5.5)
BSPLINE_STARTS = 7
ROUNDING = 1e-13  # relative: the neighbours of the free form's start


def solve_bspline(cell: Cell, case: Case, T: float) -> tuple[list[float], list[int]]:
    """Wall times and evaluations of the free-form solve at the default K from the B-spline fitted to the 434
    optimum at T, and from BSPLINE_STARTS - 1 neighbours of it moved by rounding."""
    model_434 = CaseModel.build(cell, case)
    rec = optimize_model(model_434, cycle_time=T)
    model = CaseModel.build(cell, case, control_points=DEFAULT_CONTROL_POINTS)
    x0 = freeform.fit(model, model_434.vector(rec.timing), rec.robot_trajectory)
    rng = np.random.default_rng(0)
    times, evaluations = [], []
    for k in range(BSPLINE_STARTS):
        x = x0 * (1 + ROUNDING * rng.standard_normal(x0.shape)) if k else x0
        t0 = time.perf_counter()
        sol = TimingProblem(model, cycle_time=T).solve(x, "snopt", "434 optimum")
        times.append(time.perf_counter() - t0)
        evaluations.append(sol.evaluations)
    return times, evaluations


def solve_ours(model: CaseModel, T: float) -> tuple[float, float | None]:
    """Best energy over the chord and centripetal starts, and the wall time of all of it (cold start)."""
    t0 = time.perf_counter()
    problem = TimingProblem(model, cycle_time=T)
    recs = [problem.solve(x0, "snopt", name) for name, x0 in initial_guesses(model, T).items()]
    elapsed = time.perf_counter() - t0
    good = [r.energy_total_J for r in recs if r.success]
    return elapsed, min(good) if good else None


def solve_slsqp(model: CaseModel, T: float) -> tuple[float, float | None]:
    """The same problem, functions and starts with SLSQP and 2-point finite differences of their values
    (computed without gradients, as a user would; the cost and the constraints share each point's values)."""
    t0 = time.perf_counter()
    problem = TimingProblem(model, cycle_time=T)
    nseg, nvar = problem.nseg, model.num_vars
    last: dict[bytes, tuple[float, np.ndarray]] = {}

    def values(x: np.ndarray) -> tuple[float, np.ndarray]:
        key = x.tobytes()
        if key not in last:
            last.clear()
            last[key] = problem.functions.values(x)
        return last[key]

    bounds = [(model.min_segment_time_s, None)] * nvar
    cons = [
        {"type": "eq", "fun": lambda x: np.sum(x[:nseg]) - T},
        {"type": "ineq", "fun": lambda x: 1.0 - values(x)[1]},
    ]
    if model.plan.table_moves:
        cons.append({"type": "ineq", "fun": lambda x: np.sum(x[:nseg]) / 2 - x[-1]})
    best = None
    for x0 in initial_guesses(model, T).values():
        res = minimize(
            lambda x: values(x)[0],
            x0,
            method="SLSQP",
            bounds=bounds,
            constraints=cons,
            options={"maxiter": 300, "ftol": 1e-10},
        )
        viol, _ = problem.check.violation(res.x)
        if res.success and viol <= 1e-6:
            e = evaluate_vector(model, res.x).energy_total_J
            best = e if best is None else min(best, e)
    return time.perf_counter() - t0, best


def run() -> dict:
    cell = Cell.from_yaml(PRESET)
    model = CaseModel.build(cell, Case(via_timing="paper"))  # compiles the dynamics once
    solve_ours(model, 3.0)  # warm up
    ours, slsqp = [], []
    for k in range(RUNS):  # interleaved: a slow stretch of the machine falls on both alike
        ours.append(solve_ours(model, 3.0)[0])
        if k % SLSQP_EVERY == 0:
            slsqp.append(solve_slsqp(model, 3.0)[0])
    bspline, bspline_evaluations = solve_bspline(cell, Case(via_timing="paper"), 3.0)
    excess = 0.0
    for case in CASES:
        model_c = CaseModel.build(cell, case)
        for T in CYCLE_TIMES:
            _, e_ours = solve_ours(model_c, T)
            _, e_ref = solve_slsqp(model_c, T)
            if e_ref is not None:
                excess = max(excess, (e_ours - e_ref) / e_ref if e_ours is not None else np.inf)
    return {
        "solve_median_s": float(np.median(ours)),
        "solve_slsqp_median_s": float(np.median(slsqp)),
        "solve_speedup": float(np.median(slsqp) / np.median(ours)),
        "energy_excess_vs_slsqp": float(excess),
        "bspline_solve_median_s": float(np.median(bspline)),
        "bspline_solve_max_s": float(np.max(bspline)),
        "bspline_evaluations_median": float(np.median(bspline_evaluations)),
        "bspline_vs_434_solve": float(np.median(bspline) / np.median(ours)),
    }

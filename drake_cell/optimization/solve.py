"""Solving Eq. 22 for a cell and case: starting guesses, the best of several starts, the public optimize()."""

from __future__ import annotations

import dataclasses as dc
from collections.abc import Mapping, Sequence

import numpy as np

from drake_cell.case import Case, Drives
from drake_cell.cell.case_model import FEASIBILITY_TOLERANCE, CaseModel
from drake_cell.cell.plant import Cell
from drake_cell.errors import DrakeCellError, InfeasibleError, expect_type
from drake_cell.optimization.backends import backend
from drake_cell.optimization.solution import Solution
from drake_cell.optimization.timing_program import TimingProblem
from drake_cell.pipeline import freeform
from drake_cell.pipeline.motion import fit_motion
from drake_cell.timing import MAX_DURATION_S, MIN_DURATION_S, Timing, check_cycle_times, default_accel_time
from drake_cell.trajectories.bspline import control_points_for

FREE_CYCLE_STARTS = 3  # cycle times inside the range at which a free-cycle-time solve starts
# The task's own cycle-time range (task_cycle_time_range): from T_f / TASK_RANGE_BELOW to TASK_RANGE_ABOVE x T_f,
# T_f the shortest cycle time at which the chord-length timing, scaled, keeps every limit. Over the shipped
# presets' cases (both via timings, the robot alone, both kinds of drive) the free optima lie at 1.18 to 5.62
# times T_f (the most: irb120_rail, the paper's via timing, per-drive: T* = 4.528 s, T_f = 0.806 s); below T_f
# the range leaves room for an optimised timing faster than the guess.
TASK_RANGE_BELOW = 2.0
TASK_RANGE_ABOVE = 8.0
TASK_RANGE_SCAN = 1.05  # the ratio of consecutive cycle times scanned for T_f


def initial_guesses(model: CaseModel, cycle_time: float) -> dict[str, np.ndarray]:
    """Chord-length and centripetal distributions of T over the segments (paper Section 3, ref. 25).

    Distances are those of the end-effector between via-points in the world, as the robot
    sees them with the table at rest at the start (robot alone) or by the paper's via timing.
    """
    nseg = model.num_segments
    x_mid = model.vector(
        Timing(
            tuple(np.full(nseg, cycle_time / nseg)), None if model.case.robot_only else default_accel_time(cycle_time)
        )
    )
    p_W, _ = model.plan.world_positions(x_mid)
    d = np.linalg.norm(np.diff(p_W, axis=0), axis=1)
    out = {}
    for name, w in (("chord", d), ("centripetal", np.sqrt(d))):
        w = np.maximum(w, 1e-9)
        T = np.maximum(cycle_time * w / w.sum(), model.min_segment_time_s)
        T *= cycle_time / T.sum()
        out[name] = T if model.case.robot_only else np.append(T, default_accel_time(cycle_time))
    return out


def task_cycle_time_range(cell: Cell, case: Case = Case()) -> tuple[float, float]:
    """The free cycle time's default range for the cell's own task: (T_f / TASK_RANGE_BELOW, TASK_RANGE_ABOVE T_f),
    T_f the shortest cycle time at which the chord-length guess (paper Section 3), scaled, meets every
    constraint of Eq. 22 with the exact model: scanned from the segments' minimum by factors of
    TASK_RANGE_SCAN, on the preset's IK branch.

    Raises:
        InfeasibleError: no scanned cycle time up to MAX_DURATION_S / TASK_RANGE_ABOVE makes the guess feasible.
    """
    expect_type(cell, Cell, "cell")
    expect_type(case, Case, "case")
    model = CaseModel.build(cell, case)
    T = max(model.num_segments * model.min_segment_time_s, MIN_DURATION_S)
    while T <= MAX_DURATION_S / TASK_RANGE_ABOVE:
        x = initial_guesses(model, T)["chord"]
        if TimingProblem(model, cycle_time=T).check.violation(x)[0] <= FEASIBILITY_TOLERANCE:
            return T / TASK_RANGE_BELOW, TASK_RANGE_ABOVE * T
        T *= TASK_RANGE_SCAN
    raise InfeasibleError(
        f"cycle time range: no cycle time up to {MAX_DURATION_S / TASK_RANGE_ABOVE:g} s lets the chord-length "
        "timing keep every limit; give the range (--t-min, --t-max)"
    )


def scale_to(model: CaseModel, x: np.ndarray, cycle_time: float) -> np.ndarray:
    """A decision vector scaled to a new cycle time (segment times and t_a in proportion; control points kept)."""
    nv = model.num_vars
    return np.concatenate([x[:nv] * (cycle_time / np.sum(x[: model.num_segments])), x[nv:]])


def best_of_starts(
    problem: TimingProblem, starts: Mapping[str, np.ndarray], solver: str = "snopt", solved: Sequence[Solution] = ()
) -> Solution:
    """Solves from every start; the optimal solution of least energy (among those and the ``solved`` ones of the
    same problem), or, when none is optimal, the one nearest to feasibility. Before it says so, what a careful
    user would try next (fallback_starts; the free form's starts come from the 434's optima, which had theirs)."""
    solutions = [*solved, *(problem.solve(x0, solver, name) for name, x0 in starts.items())]
    if not any(s.success for s in solutions) and problem.model.control_points is None:
        more = fallback_starts(problem, solutions, solver)
        solutions += [problem.solve(x0, solver, name) for name, x0 in more.items()]
    return best_solution(solutions)


def best_solution(solutions: list[Solution]) -> Solution:
    """The optimal solution of least energy, or, when none is optimal, the one nearest to feasibility."""
    good = [s for s in solutions if s.success]
    if good:
        return min(good, key=lambda s: s.energy_total_J)
    return min(solutions, key=lambda s: s.max_violation)


def fallback_starts(problem: TimingProblem, failed: list[Solution], solver: str) -> dict[str, np.ndarray]:
    """Starts after no start ended optimal: where a solve stopped at a feasible point it could not confirm; with
    the cycle time free, optimize's default starts spread over the range that were not among those tried; at a
    fixed cycle time T the free-cycle-time optimum in [T / 2, T] scaled to T (a slower motion keeps within
    limits that a faster one meets, with the same via-points reached at the same fractions of the cycle)."""
    model = problem.model
    starts = {f"{s.start}, again": model.vector(s.timing) for s in failed if s.max_violation <= FEASIBILITY_TOLERANCE}
    if problem.cycle_time_range is not None:
        tried = {s.start for s in failed}
        spread = default_starts(model, None, problem.cycle_time_range)
        starts.update({name: x for name, x in spread.items() if name not in tried})
    T = problem.cycle_time
    if T is not None and T / 2 >= model.num_segments * model.min_segment_time_s:
        free = best_of_starts(
            TimingProblem(model, cycle_time_range=(T / 2, T)), initial_guesses(model, 0.75 * T), solver
        )
        if free.success:
            starts[f"free cycle time {free.timing.cycle_time_s:.4g} s, scaled"] = scale_to(
                model, model.vector(free.timing), T
            )
    return starts


def default_starts(model: CaseModel, cycle_time: float | None, cycle_time_range: tuple[float, float] | None):
    """The chord and centripetal guesses at the cycle time, or spread over the range for a free cycle time."""
    if cycle_time is not None:
        return initial_guesses(model, cycle_time)
    assert cycle_time_range is not None  # given when the cycle time is free
    lo, hi = cycle_time_range
    starts = {}
    for T in np.linspace(lo, hi, FREE_CYCLE_STARTS + 2)[1:-1]:
        starts.update({f"{k}@{T:.2f}s": v for k, v in initial_guesses(model, T).items()})
    return starts


def optimize_model(
    model: CaseModel,
    cycle_time: float | None = None,
    cycle_time_range: tuple[float, float] | None = None,
    solver: str = "snopt",
    starts: Mapping[str, np.ndarray] | None = None,
    keep_tangencies: bool = True,
) -> Solution:
    """optimize() on a built case model, from decision vectors (default: the chord and centripetal guesses;
    for the free form, the B-spline fitted to each distinct 434 optimum from them, and without regeneration
    the regenerative free form's optimum from there too: from the 434's shape the non-regenerative free form
    finds poorer local optima). ``keep_tangencies`` as in TimingProblem.

    The non-regenerative free form's regenerative start is that optimum without its kept tangencies: from the
    one with them (K = 60, T = 3 s, the robot alone: 15.7958 against 15.8037 J) it ends at 20.5201 J, from the
    one without at 20.4632 J (the kinks' luck: each start's own local optimum)."""
    if starts is None:
        starts = default_starts(model, cycle_time, cycle_time_range)
        if model.control_points is not None:
            starts = free_form_starts(model, cycle_time, cycle_time_range, solver, starts)
            if not model.case.regenerative:
                regen = dc.replace(model, case=dc.replace(model.case, drives=Drives.REGENERATIVE))
                rec = optimize_model(regen, cycle_time, cycle_time_range, solver, keep_tangencies=False)
                if rec.success:
                    x = freeform.decision_vector(model, rec.timing, rec.robot_trajectory)
                    starts = {"regenerative optimum": x, **starts}
    problem = TimingProblem(model, cycle_time, cycle_time_range, keep_tangencies)
    return best_of_starts(problem, starts, solver)


def free_form_starts(
    model: CaseModel,
    cycle_time: float | None,
    cycle_time_range: tuple[float, float] | None,
    solver: str,
    timing_starts: Mapping[str, np.ndarray],
) -> dict[str, np.ndarray]:
    """The free form's starts: the B-spline fitted (least squares, through the via-points) to the 434 optimum
    from the timing starts, at its pass times; where the 434 solve is not optimal (a cycle time too short for
    the 434), to the 434 where it stopped."""
    model_434 = dc.replace(model, control_points=None)
    rec = optimize_model(model_434, cycle_time, cycle_time_range, solver, timing_starts)
    x = model_434.vector(rec.timing)
    spline = fit_motion(model_434, x, clamp=True).spline
    return {f"434 {rec.status.value} from {rec.start}": freeform.fit(model, x, spline.to_piecewise_polynomial())}


def optimize(
    cell: Cell,
    case: Case = Case(),
    *,
    cycle_time: float | None = None,
    cycle_time_range: tuple[float, float] | None = None,
    solver: str = "snopt",
    starts: Mapping[str, Timing] | None = None,
    trajectory: str = "434",
    branch: str | None = None,
) -> Solution:
    """The energy-optimal timing of Eq. 22 at a cycle time, or with the cycle time free in a range.

    The best of several starts (default: the chord-length and centripetal guesses, paper Section 3), each
    answer re-checked with the exact model, on every IK branch that keeps the joint limits (a SCARA's two
    elbows; a 6-axis arm's shoulder, elbow and wrist postures): the least energy of all, naming its branch.
    A solve that ends failed or infeasible says so in its status.

    Args:
        cell: the cell (its URDF, drives, linear unit and task).
        case: the configuration, drives, via timing, table formula and position limits.
        cycle_time: T in s, fixed; or
        cycle_time_range: (lower, upper) in s, T free between them.
        solver: "snopt" or "ipopt".
        starts: timings to start from (name -> Timing), instead of the default guesses.
        trajectory: "434" (the paper's spline) or "bspline" (beyond the paper: the free-form B-spline through
            the via-points, its shape, pass times and t_a optimised from the 434's optimum).
        branch: an IK branch's name (CaseModel.branches: "elbow+" or "elbow-" for a SCARA, "B1", ... for
            another arm; "B1" and the SCARA's first are the preset's) to solve on that branch alone; None:
            every branch.

    Returns:
        The Solution: its status, the binding limit, the timing and, when optimal, the exact Evaluation
        (energies in J per motor and of the table, peaks against limits, joint ranges, trajectories).

    Raises:
        DrakeCellError: an argument of the wrong type or value, named; an unreachable via-point (TaskError);
            a cycle time shorter than the segments' minimum allows (InfeasibleError).
    """
    expect_type(cell, Cell, "cell")
    expect_type(case, Case, "case")
    check_cycle_times(cycle_time, cycle_time_range)
    backend(solver)  # a wrong name is an error before any work
    if starts is not None:
        expect_type(starts, Mapping, "starts")
        if not starts:
            raise DrakeCellError("starts: expected at least one start (name -> Timing), got none")
        for name, start in starts.items():
            expect_type(start, Timing, f"starts[{name!r}]")
    if branch is not None:
        expect_type(branch, str, "branch")
    solutions = []
    for on_branch in CaseModel.on_every_branch(cell, case, control_points_for(trajectory), branch):
        x0 = None if starts is None else {k: on_branch.vector(t) for k, t in starts.items()}
        if x0 is not None and on_branch.control_points is not None:
            x0 = free_form_starts(on_branch, cycle_time, cycle_time_range, solver, x0)
        solutions.append(optimize_model(on_branch, cycle_time, cycle_time_range, solver, x0))
    return best_solution(solutions)

"""Energy-optimal timing (Eq. 22) as a Drake MathematicalProgram, solved by SNOPT or IPOPT.

Decision variables x = (T_1..T_{N-1}, t_a) (no t_a for the robot alone). Cost: E_robot + E_table. Constraints:
sum T_i = T (or T in a range, for the free cycle time); T_i >= the preset's minimum; 0 < t_a <= T/2; the limit
rows (optimization.limit_rows: the peaks of |speed|, |acceleration|, |jerk| of every joint and of |motor
torque|, |motor power| of every motor within their bounds; with synchronized via timing, every via-point within
the robot's reach; with ``Case.position_limits``, beyond the paper, every joint within the URDF's position
limits). Cost and constraints carry exact gradients (the motion's forward-mode derivatives), handed to the
solver through AutoDiffXd.

The cost is exactly the reported energy (pipeline.energy); the peaks are those of pipeline.peaks on a grid of
Gauss-Legendre nodes and the segment ends. The exact energy has kinks (where a joint's Coulomb sign flips,
where a drive's power touches zero): where the solver stalls on one, the point is accepted only if no small
feasible step lowers the energy (optimization.exact_check), and the solver restarts from a lower point if one
does, with every velocity that touches zero there kept on its side (optimization.tangencies). Every answer is
re-checked with the exact model before it is accepted, and polished if just past a bound. The answer is a
Solution holding a typed Timing.

Beyond the paper, the free form (CaseModel.control_points): x holds the B-spline's control points after the
timing vector (pipeline.freeform), its interior via-points are equality constraints at the pass times, and the
solver moves the free control points in whitened units (optimization.variables).

The parts: LimitRows (the limit rows and their screening), KeptTangencies and TangencyWatch, ExactCheck (the
exact violation and the kink test), SolverVariables (the solver's variables and their scaling), one Backend per
solver; TimingProblem holds the program, its functions with their cache, and the restart loop of solve().
"""

from __future__ import annotations

import dataclasses as dc
import time

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractValue, InitializeAutoDiff
from pydrake.solvers import MathematicalProgram, MathematicalProgramResult

from drake_cell import interrupt
from drake_cell.cell.case_model import FEASIBILITY_TOLERANCE, CaseModel
from drake_cell.errors import InfeasibleError
from drake_cell.optimization.backends import Backend, backend
from drake_cell.optimization.exact_check import ExactCheck
from drake_cell.optimization.functions import ProgramFunctions
from drake_cell.optimization.limit_rows import LimitRows
from drake_cell.optimization.solution import Solution, Status, violation_text
from drake_cell.optimization.tangencies import (
    TANGENCY_WATCH_RUNS,
    TANGENT_MARGIN,
    KeptTangencies,
    TangencyWatch,
)
from drake_cell.optimization.variables import SolverVariables
from drake_cell.pipeline import freeform
from drake_cell.pipeline.evaluation import evaluate_vector
from drake_cell.timing import check_cycle_times

INFEASIBLE_OUTCOMES = ("kInfeasibleConstraints", "kInfeasibleOrUnbounded")
RESTARTS = 4  # from a lower point next to where the solver stalled, or on from where it stopped short
POLISHED_UP_TO = 1e-3  # an answer past a bound by at most this (relative) is polished: that much inside, again
FREE_FORM_GAIN = 1e-6  # a restart of the free form that lowers E by less than this (relative) ends the solve
# The program holds the peak rows above this fraction of their bound at its start (LimitRows.screen): SNOPT works
# on fewer rows, and the peaks are sampled on fewer segments, at the same optima to 1e-13 J over the paper
# presets' solves (a row left out comes back where it comes near). The free form's is lower: at 0.6 its K study
# (paper_literal, T = 3 s) ended the redundant cell at K = 80 on a local optimum 0.0037 J above K = 60's.
SCREEN = 0.6
FREE_FORM_SCREEN = 0.5


@dc.dataclass
class _Run:
    """What one solver run left: the point, the solver's exit, and the exact check of the point."""

    x: np.ndarray
    outcome: str
    name: str  # Drake's SolutionResult
    stalled: bool
    at_limit: bool
    success: bool
    violation: float
    binding: str

    @property
    def feasible(self) -> bool:
        return self.violation <= FEASIBILITY_TOLERANCE


class TimingProblem:
    """The program of Eq. 22 for one case model and a fixed cycle time T (s) or a range of them."""

    def __init__(
        self,
        model: CaseModel,
        cycle_time: float | None = None,
        cycle_time_range: tuple[float, float] | None = None,
        keep_tangencies: bool = True,
    ):
        """``keep_tangencies=False``: where the solver stalls on a velocity touching zero, it does not restart with
        the velocity kept on its side (the non-regenerative free form's start, solve.optimize_model)."""
        check_cycle_times(cycle_time, cycle_time_range)
        self.model = model
        self.cycle_time, self.cycle_time_range = cycle_time, cycle_time_range
        self.nseg = model.num_segments
        self.free_form = model.control_points is not None
        t_min = model.min_segment_time_s
        T_lo = cycle_time if cycle_time is not None else cycle_time_range[0]  # type: ignore[index]
        if T_lo < self.nseg * t_min:
            raise InfeasibleError(
                f"cycle time {T_lo:g} s: expected at least {self.nseg} x the minimum segment "
                f"time {t_min:g} s = {self.nseg * t_min:g} s"
            )
        self.keep_tangencies = keep_tangencies
        self.limits = LimitRows(model)
        self.tangencies = KeptTangencies(model)
        self.functions = ProgramFunctions(model, self.limits, self.tangencies)
        self.check = ExactCheck(model, cycle_time, cycle_time_range, self.tangencies)
        self.variables = SolverVariables(model)
        self.n_eq = model.num_joints * (model.num_via - 2) if self.free_form else 0  # interior via-points
        self._preset = model.cell.to_dict()
        self.prog, self.vars = self._build()
        self.constraints = None
        self._bind()

    # ---- the program --------------------------------------------------------------
    def _wrap(self, cost: bool):
        """The cost, or the program's constraint rows, as a function of the solver's variables for the program."""

        def f(z):
            if z.dtype != object:
                out = self.functions.at(self.variables.decision(np.asarray(z, dtype=float)))
                return np.atleast_1d(out[0] if cost else self.limits.of_program(out[2]))
            out = self.functions.at(self.variables.decision(ExtractValue(z).ravel()))
            grad = self.variables.gradient(out[1] if cost else out[3], z)
            # pydrake's stubs type arrays as ndarray[float64[...]], which numpy's stubs read as a shape
            if cost:
                return AutoDiffXd(out[0], grad)  # pyright: ignore[reportArgumentType]
            return InitializeAutoDiff(self.limits.of_program(out[2]), grad)  # pyright: ignore[reportCallIssue, reportArgumentType]

        return f

    def _build(self) -> tuple[MathematicalProgram, np.ndarray]:
        """The program's variables, its linear constraints (durations, cycle time, t_a) and its cost."""
        # pydrake's stubs type arrays as ndarray[float64[...]] or ndarray[object[...]], which numpy's stubs read as
        # shapes, and the linear constraints' matrices as csc_matrix only (they take dense arrays and lists too)
        prog = MathematicalProgram()
        x = prog.NewContinuousVariables(self.variables.count, "x")
        t_min = self.model.min_segment_time_s
        Ti = x[: self.nseg]
        prog.AddBoundingBoxConstraint(t_min, np.inf, Ti)
        if self.cycle_time is not None:
            prog.AddLinearEqualityConstraint(np.ones((1, self.nseg)), [self.cycle_time], Ti)  # pyright: ignore[reportCallIssue, reportArgumentType]
        else:
            lo, hi = self.cycle_time_range  # type: ignore[misc]
            prog.AddLinearConstraint(np.ones((1, self.nseg)), [lo], [hi], Ti)  # pyright: ignore[reportCallIssue, reportArgumentType]
        if self.model.plan.table_moves:  # t_min <= t_a <= T / 2
            ta = x[self.nseg : self.nseg + 1]
            prog.AddBoundingBoxConstraint(t_min, np.inf, ta)
            prog.AddLinearConstraint(  # pyright: ignore[reportCallIssue]
                np.append(-0.5 * np.ones(self.nseg), 1.0)[None, :],  # pyright: ignore[reportArgumentType]
                [-np.inf],  # pyright: ignore[reportArgumentType]
                [0.0],  # pyright: ignore[reportArgumentType]
                x[: self.nseg + 1],
            )
        prog.AddCost(self._wrap(True), vars=x)
        return prog, x  # pyright: ignore[reportReturnType]

    def _bind(self) -> None:
        """(Re)binds the program's constraints as one: the limit rows it holds under their current bounds, the
        free form's via-points (equalities) and the kept tangencies. In one binding, the solver calls Python
        twice an evaluation (cost and constraints), each call with its variables as autodiff."""
        if self.constraints is not None:
            self.prog.RemoveConstraint(self.constraints)
        n_rows, n_kept = len(self.limits.rows), len(self.tangencies)
        lower = np.concatenate([np.full(n_rows, -np.inf), np.zeros(self.n_eq), np.full(n_kept, -np.inf)])
        upper = np.concatenate([self.limits.bounds, np.zeros(self.n_eq), np.full(n_kept, -TANGENT_MARGIN)])
        self.constraints = self.prog.AddConstraint(self._wrap(False), lower, upper, vars=self.vars)  # pyright: ignore[reportArgumentType]  # pydrake stub: ndarray[float64]
        self.functions.forget()  # the Jacobian's rows changed

    def screen(self, x: np.ndarray, fresh: bool) -> bool:
        """Holds the limit rows that matter at x (LimitRows.screen at SCREEN, the free form's FREE_FORM_SCREEN),
        keeping those held already unless ``fresh``; whether the rows changed."""
        fraction = FREE_FORM_SCREEN if self.free_form else SCREEN
        if not self.limits.screen(self.functions.values(x)[1], fraction, fresh):
            return False
        self._bind()
        return True

    def keep_tangencies_at(self, x: np.ndarray) -> bool:
        """Keeps every new tangency of x on its side (KeptTangencies.find with the exact peak speeds); whether
        there was one."""
        new = self.tangencies.find(x, self.check.peaks(x).speed)
        if new is None:
            return False
        self.tangencies.add(new)
        self._bind()
        return True

    def _release(self) -> None:
        """Drops the kept tangencies and restores the bounds of a solve."""
        self.tangencies.clear()
        self.variables.release()
        self.limits.restore()
        self._bind()

    # ---- solving ----------------------------------------------------------------
    def solve(self, x0: np.ndarray, solver: str = "snopt", start: str = "given") -> Solution:
        """Solves from x0; the answer is re-evaluated with the exact model before it is accepted.

        Where the solver stops short, what a careful user would do next: stalled at a kink of E, it goes on
        from a lower point next to it, with every velocity that touches zero there kept on its side (E has an
        infinite slope beyond; the free form's first run ends as soon as its iterates keep returning to such a
        velocity, TangencyWatch); out of iterations away from feasibility, on from where it stopped; an answer
        just past a bound (the exact check's finer grid, a kink of a peak) is polished: solved again with the
        bounds that much inside. A point is accepted as optimal only if the exact model finds it feasible and,
        where the solver did not converge on the program itself, no small feasible step lowers its energy.
        """
        chosen = backend(solver)
        solver_and_options = chosen.solver(self.free_form)
        self.functions.num_evaluations = 0
        t0 = time.perf_counter()
        x = x_start = np.asarray(x0, dtype=float)
        self.prog.ClearVariableScaling()  # IPOPT takes no scaling (Drake warns, and ignores it)
        steps: list[str] = []
        accepted, run = False, None
        last_violation = None  # where it last stopped short, infeasible
        energy, lowest = np.inf, None  # of the last stop at a feasible point; (energy, run) of the lowest
        try:
            for restart in range(RESTARTS + 1):
                if restart == 0:
                    self.screen(x, fresh=True)
                ended = self._run(chosen, solver_and_options, x, restart)
                if isinstance(ended, np.ndarray):  # the watch ended it: its iterates sat on a velocity touching zero
                    kept = self.keep_tangencies_at(ended)
                    steps.append(
                        "a velocity touched zero: kept off it" if kept else "on from where a velocity touched zero"
                    )
                    x = freeform.project(self.model, ended)
                    continue
                run, x = ended, ended.x
                if not run.feasible and self.screen(x, fresh=False):
                    steps.append("again with the limits that came near")
                    continue
                if run.feasible and not run.stalled and self.tangencies.kept is None:
                    accepted = run.success
                    break
                if not run.feasible:
                    before = self.check.violation(x_start)[0] if last_violation is None else last_violation
                    if run.violation <= POLISHED_UP_TO and run.name not in INFEASIBLE_OUTCOMES:
                        self.limits.polish(run.violation)
                        self._bind()
                        steps.append(f"polished ({run.violation:.2g} past)")
                    elif run.at_limit and run.violation < 0.5 * before:  # out of iterations, and getting nearer
                        steps.append("on from where it stopped")
                    else:
                        break
                    last_violation = run.violation
                    continue
                # A feasible stall on a kink of E (a joint's Coulomb sign flipping, a drive's power touching
                # zero), or a solution with velocities kept off zero: accepted only if no small feasible step
                # lowers E. The free form's solver stalls on kinks it cannot leave: it ends when a restart gains
                # less than FREE_FORM_GAIN of E.
                previous, energy = energy, self.check.energy(x)
                if lowest is None or energy < lowest[0]:
                    lowest = (energy, run)
                if self.free_form and previous - energy < FREE_FORM_GAIN * energy:
                    accepted = True
                    steps.append(f"a restart gains < {FREE_FORM_GAIN:g} of E")
                    break
                lower = self.check.lowering_step(x, energy)
                if lower is None:
                    accepted = True
                    steps.append("no lower point nearby")
                    break
                if self.keep_tangencies and self.keep_tangencies_at(x):
                    steps.append("velocities kept off zero")
                    continue
                x = x + lower[0]
                if self.free_form and energy - lower[1] < FREE_FORM_GAIN * energy:
                    # A restart from a point this little lower gains about as little (K = 60, T = 3 s, redundant:
                    # 3e-6 J in 47 evaluations after a step of 5e-6 J): the free form ends there.
                    violation, binding = self.check.violation(x)
                    run = dc.replace(run, x=x, violation=violation, binding=binding)
                    accepted = True
                    steps.append(f"a lower point nearby, by < {FREE_FORM_GAIN:g} of E")
                    break
                steps.append("from a lower point nearby")
        finally:
            self._release()
        assert run is not None  # the last run is never watched
        if accepted and run.feasible and lowest is not None and self.check.energy(x) > lowest[0]:
            # a restart ended above an earlier run's stop: that stop is the answer
            x, run = lowest[1].x, dc.replace(run, violation=lowest[1].violation, binding=lowest[1].binding)
            steps.append("back to the lowest stop")
        return self._solution(x, run, accepted, steps, solver, start, time.perf_counter() - t0)

    def _run(self, chosen: Backend, solver_and_options: tuple, x: np.ndarray, restart: int) -> _Run | np.ndarray:
        """One solver run from x: its _Run, or the point where the tangency watch ended it (a free-form run of
        a solver that is watched, never the solve's last run: a solve ends on a run its solver ended)."""
        y = self.variables.solver_vector(x)  # the free form's control points in units at x
        if chosen.scales_variables and (restart == 0 or self.free_form):
            self.variables.scale_durations(self.prog, self.vars, x)
        self.variables.read_scaling(self.prog, len(self.vars))
        watch = self.free_form and chosen.watches_tangencies and self.keep_tangencies
        self.functions.watch = TangencyWatch() if watch and restart < min(TANGENCY_WATCH_RUNS, RESTARTS) else None
        s, options = solver_and_options
        try:
            result: MathematicalProgramResult = s.Solve(self.prog, y, options)
        except RuntimeError:  # Drake's, about an exception raised in the functions
            if self.functions.watch is None or self.functions.watch.x is None:
                raise
        finally:
            watched, self.functions.watch = self.functions.watch, None
        interrupt.raise_if_pending()
        if watched is not None and watched.x is not None:
            return watched.x
        x = self.variables.decision(np.asarray(result.GetSolution(self.vars), dtype=float))
        stop = chosen.stop(result)
        if self.free_form:  # the via-points exactly (the solver meets its equalities to its tolerance)
            x = freeform.project(self.model, x)
        violation, binding = self.check.violation(x)
        name = result.get_solution_result().name
        return _Run(
            x, stop.outcome, name, stop.stalled, stop.at_iteration_limit, result.is_success(), violation, binding
        )

    def _solution(
        self, x: np.ndarray, run: _Run, accepted: bool, steps: list[str], solver: str, start: str, elapsed: float
    ) -> Solution:
        """The Solution of a solve that ended at x, on ``run`` (its exit, and the exact check of x): optimal where
        accepted and feasible, with its exact evaluation; infeasible where the solver said so of an infeasible
        point; failed otherwise."""
        if accepted and run.feasible:
            status = Status.OPTIMAL
        elif run.name in INFEASIBLE_OUTCOMES and not run.feasible:
            status = Status.INFEASIBLE
        else:  # the solver stopped short, or claimed success on a point the exact model rejects
            status = Status.FAILED
        detail = f"{solver}: {', '.join([run.outcome, *steps])}; " + violation_text(run.violation, run.binding)
        evaluation = evaluate_vector(self.model, x, self.check.peaks(x)) if status is Status.OPTIMAL else None
        return Solution(
            status=status,
            detail=detail,
            binding=run.binding,
            max_violation=run.violation,
            solver=solver,
            evaluations=self.functions.num_evaluations,
            solve_time_s=elapsed,
            start=start,
            case=self.model.case,
            timing=self.model.timing(x),
            evaluation=evaluation,
            preset=self._preset,
            trajectory="434" if not self.free_form else "bspline",
            branch=self.model.branch.name,
            cycle_time_range_s=self.cycle_time_range,
        )

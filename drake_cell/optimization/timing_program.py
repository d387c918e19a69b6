"""Energy-optimal timing (Eq. 22) as a Drake MathematicalProgram, solved by SNOPT or IPOPT.

Decision variables x = (T_1..T_{N-1}, t_a) (no t_a for the robot alone). Cost:
E_robot + E_table. Constraints: sum T_i = T (or T in a range, for the free cycle
time); T_i >= the preset's minimum; 0 < t_a <= T/2; the peaks of |speed|,
|acceleration|, |jerk| of every joint and of |motor torque|, |motor power| of
every motor within their bounds; with synchronized via timing, every via-point
within the robot's reach; with ``Case.position_limits`` (beyond the paper), every
joint within the URDF's position limits. Cost and constraints carry exact gradients (the
motion's forward-mode derivatives), handed to the solver through AutoDiffXd.

The cost is exactly the reported energy (drake_cell.pipeline.energy); the peaks are those of
drake_cell.pipeline.peaks on a grid of Gauss-Legendre nodes and the segment ends. The exact energy
has kinks (where a joint's Coulomb sign flips, where a drive's power touches zero): where
the solver stalls on one, the point is accepted only if no small feasible step lowers the
energy, and the solver restarts from a lower point if one does, with every velocity that
touches zero there (the root of an infinite slope of E) kept on its side. Every answer is
re-checked with the exact model before it is accepted, and polished if just past a bound.
The timing vector x lives only here and in the pipeline's stages; the answer is a Solution
holding a typed Timing.

Beyond the paper, the free form (CaseModel.control_points): x holds the B-spline's control points after the
timing vector (drake_cell.pipeline.freeform), its interior via-points are equality constraints at the pass times, and
SNOPT moves the free control points in units that whiten the energy's curvature at its start.
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.solvers import IpoptSolver, MathematicalProgram, SnoptSolver, SolverOptions

from drake_cell import interrupt
from drake_cell.cell.case_model import FEASIBILITY_TOLERANCE, CaseModel, Peaks
from drake_cell.errors import DrakeCellError
from drake_cell.numerics.quadrature import velocity_extremes
from drake_cell.numerics.samples import dense
from drake_cell.optimization.solution import Solution, Status, violation_text
from drake_cell.pipeline import freeform
from drake_cell.pipeline.energy import cell_energy
from drake_cell.pipeline.evaluation import evaluate_vector, exact_peaks
from drake_cell.pipeline.motion import Motion, every_segment, fit_motion, joint_samples
from drake_cell.pipeline.peaks import QUANTITIES, peak_nodes
from drake_cell.pipeline.ranges import position_excess

SOLVERS = {"snopt": SnoptSolver, "ipopt": IpoptSolver}
# Where a solver stopped short: SNOPT's info 32 "major iteration limit reached" and 41 "current point cannot be
# improved"; IPOPT's iteration limit, and its other failures (a tiny step, restoration failed, "local
# infeasibility" on a kink at points the exact check finds feasible), told apart by Drake's result only.
SNOPT_STALLED = {32: "SNOPT info 32", 41: "SNOPT info 41"}
IPOPT_STALLED = ("kIterationLimit", "kSolverSpecificError", "kInfeasibleConstraints")
INFEASIBLE_OUTCOMES = ("kInfeasibleConstraints", "kInfeasibleOrUnbounded")
RESTARTS = 4  # from a lower point next to where the solver stalled, or on from where it stopped short
POLISHED_UP_TO = 1e-3  # an answer past a bound by at most this (relative) is polished: that much inside, again
TANGENT_BELOW = 1e-5  # a velocity extremum this near zero (relative to the joint's peak speed) touches it
# A kept tangency's velocity stays this far (relative to the speed bound) on its side: beyond SNOPT's tolerance and
# the rest speed, below which a dip is no reversal (E jumps by 2e-6 J where a dip's depth crosses it).
TANGENT_MARGIN = 1e-7
SNOPT_MAJOR_ITERATIONS = 25  # near a kink SNOPT crawls on: more iterations gain < 1e-8 of E
# SNOPT's optimality tolerance for the 434's few variables: from 1e-6 to 1e-5, the 56 solves of each paper preset (4
# cases, T = 2 to 7 s, two starts) took 5 % and 7 % fewer evaluations, and their optima moved by 5e-10 of E at most
# (some down). The free form keeps 1e-6: it stops on its restarts' gains (FREE_FORM_GAIN).
OPTIMALITY_TOLERANCE = 1e-5
FREE_FORM_OPTIMALITY_TOLERANCE = 1e-6
IPOPT_ITERATIONS = 100  # IPOPT crawled for 27,000 evaluations (98 s) along a tangency before it failed
REFINED_FROM = 0.5  # a peak below this fraction of its bound on the solver's grid is not refined: it does not bind
# The free form's hundreds of variables need more major iterations than the 434's; without regeneration SNOPT then
# crawls along kinks: from 300 to 200 iterations, reproduce's free-form optima moved by at most 0.0008 J (3e-5 of E)
# and optimize's robot alone at T = 3 s from 20.4598 to 20.4629 J, for half the evaluations of those solves.
FREE_FORM_MAJOR_ITERATIONS = 200
FREE_FORM_GAIN = 1e-6  # a restart of the free form that lowers E by less than this (relative) ends the solve
# The program holds the limit rows that matter near its start: peaks above this fraction of their bound, every
# reach and position row (the rest are re-checked on the answer, and bring the solve back with them if one comes
# near). SNOPT then works on fewer rows, and the peaks are sampled on fewer segments: the 434's two starts at
# T = 3 s (bench_solve's) 53.5 -> 44.4 ms, the same optima to 1e-14 J. From 0.5 to 0.6: the 40 solves of each paper
# preset (4 cases, T = 2 to 5.5 s, two starts) 1.69 -> 1.54 s and 1.82 -> 1.71 s, the same optima to 1e-13 J, brought
# back by a limit that came near 1 and 4 times (against 1 and 3); at 0.7, the literal preset's 4 times, and slower.
# The free form keeps 0.5: at 0.6 its K study (paper_literal, T = 3 s) ended the redundant cell at K = 80 on a local
# optimum 0.0037 J above K = 60's (16.6473 against 16.6436 J; at 0.5, 16.6418 against 16.6446 J).
SCREEN = 0.6
FREE_FORM_SCREEN = 0.5
# The free form's first SNOPT run is watched for a velocity that touches zero (a tangency, _tangencies) every this
# many evaluations; one touched at TANGENCY_WATCH_CHECKS of the checks ends the run, and it goes on with the velocity
# kept on its side, as after a stall. (SNOPT stalls there, E's slope being infinite, but takes long to say so: T = 3
# s, K = 60, the redundant cell's first run returned to the quill's tangency in bursts (its line searches) from its
# 19th evaluation to its stall at the 155th.) Only the first run: a later one touches tangencies on its way that it
# then leaves (with every run watched, the robot alone's solve kept five stretches, one after another, and ran out of
# restarts).
TANGENCY_WATCH_EVERY = 5
TANGENCY_WATCH_CHECKS = 4
TANGENCY_WATCH_RUNS = 1


def _solver(solver: str, free_form: bool = False):
    """The solver and its options (the free form's: more major iterations, a full quasi-Newton Hessian)."""
    if solver not in SOLVERS:
        raise DrakeCellError(f"solver '{solver}': expected one of {', '.join(SOLVERS)}")
    options = SolverOptions()
    s = SOLVERS[solver]()
    if solver == "snopt":
        options.SetOption(s.solver_id(), "Major feasibility tolerance", 1e-8)
        options.SetOption(s.solver_id(), "Major optimality tolerance", OPTIMALITY_TOLERANCE)
        options.SetOption(s.solver_id(), "Major iterations limit", SNOPT_MAJOR_ITERATIONS)
        options.SetOption(s.solver_id(), "Verify level", -1)  # the gradients are checked by the tests
        if free_form:
            options.SetOption(s.solver_id(), "Major iterations limit", FREE_FORM_MAJOR_ITERATIONS)
            options.SetOption(s.solver_id(), "Major optimality tolerance", FREE_FORM_OPTIMALITY_TOLERANCE)
            options.SetOption(s.solver_id(), "Hessian full memory", 1)
            # On function values alone it stalls on the Coulomb kinks lower (K = 60, robot alone, T = 3 s:
            # 15.8037 J in 162 evaluations, against 15.8087 J in 103 with the derivative line search).
            options.SetOption(s.solver_id(), "Nonderivative linesearch", 0)
    else:
        options.SetOption(s.solver_id(), "tol", 1e-9)
        options.SetOption(s.solver_id(), "max_iter", IPOPT_ITERATIONS)
        options.SetOption(s.solver_id(), "print_level", 0)
    return s, options


def _stop(solver: str, result) -> tuple[bool, bool, str]:
    """Whether the solver stopped short of an answer, whether at its iteration limit, and the exit in words."""
    name = result.get_solution_result().name
    if solver == "snopt":
        info = result.get_solver_details().info
        return info in SNOPT_STALLED, info == 32, name + (f" ({SNOPT_STALLED[info]})" if info in SNOPT_STALLED else "")
    return name in IPOPT_STALLED, name == "kIterationLimit", name


class _TangencyTouchedError(Exception):
    """Raised from the functions to end a solver run whose iterates sit on a velocity that touches zero."""


class _TangencyWatch:
    """How many of a run's checks touched each new tangency (segment, joint), and the point where the run ended
    because one was touched at TANGENCY_WATCH_CHECKS of them."""

    def __init__(self):
        self.touched: dict[tuple[int, int], int] = {}  # checks at which each was touched
        self.x: np.ndarray | None = None


class TimingProblem:
    """The program of Eq. 22 for one case model and a fixed cycle time T or a range of them."""

    def __init__(
        self,
        model: CaseModel,
        cycle_time: float | None = None,
        cycle_time_range: tuple[float, float] | None = None,
        keep_tangencies: bool = True,
    ):
        """``keep_tangencies=False``: where the solver stalls on a velocity touching zero, it does not restart with
        the velocity kept on its side (the non-regenerative free form's start, solve.optimize_model)."""
        if (cycle_time is None) == (cycle_time_range is None):
            raise DrakeCellError("give either a cycle time or a cycle-time range")
        self.model = model
        self.cycle_time, self.cycle_time_range = cycle_time, cycle_time_range
        self.nseg = model.num_segments
        self.npieces = model.num_spline_segments
        self.free_form = model.control_points is not None
        self.redundant = model.plan.table_moves
        self.t_min = model.min_segment_time_s
        T_lo = cycle_time if cycle_time is not None else cycle_time_range[0]
        if T_lo < self.nseg * self.t_min:
            raise DrakeCellError(
                f"cycle time {T_lo:g} s: expected at least {self.nseg} x the minimum segment "
                f"time {self.t_min:g} s = {self.nseg * self.t_min:g} s"
            )
        # Grid for the peaks: Gauss-Legendre nodes and the segment ends.
        self.grid = np.concatenate([[0.0], model.solver_nodes, [1.0]])
        self.bounds = model.limits.stacked()
        self.peak_bounds = np.repeat(self.bounds.ravel(), self.npieces)  # of each peak (quantity, joint, segment)
        self.refine_floor = REFINED_FROM * self.bounds
        self.reach_constrained = model.plan.targets_move
        self.keep_tangencies = keep_tangencies
        self._cache_key: bytes | None = None
        self._cache = None
        self._exact: tuple[bytes, Peaks] | None = None
        self._kept: tuple[np.ndarray, ...] | None = None  # kept tangencies (segment, joint, window start, end, side)
        self._z_scale: np.ndarray | None = None  # in a solve: the variable scaling, the diagonal of z's gradient
        self._z_checked = False  # whether z's own was found to be it
        self._watch: _TangencyWatch | None = None  # in a free-form SNOPT run
        self.num_evaluations = 0
        self._preset = model.cell.to_dict()
        # The solver's variables y: the timing vector, then (free form) the free control points in units that
        # whiten the energy's curvature, x = offset + basis y (set at each start); the held control points are
        # no variables. The 434's y is x.
        self._basis: np.ndarray | None = None
        self._offset = np.zeros(model.num_decision_vars)
        if self.free_form:
            held, self._offset[held] = freeform.held_entries(model)
            self._free = np.setdiff1d(np.arange(model.num_vars, model.num_decision_vars), held)
        self.prog = self._build()

    # ---- the functions, with gradients, computed once per x ---------------------
    def functions(self, x: np.ndarray):
        """Cost E and its gradient; constraint values g (peaks / bounds, reach, via-points, tangencies) and the
        Jacobian of the program's rows of g (the limit rows in the program, then every row from n_g on)."""
        key = x.tobytes()
        if key == self._cache_key:
            return self._cache
        self.num_evaluations += 1
        self._cache_key, self._cache = key, self._functions(x, gradient=True)
        if self._watch is not None and self.num_evaluations % TANGENCY_WATCH_EVERY == 0:
            self._check_tangencies(x)
        return self._cache

    def _check_tangencies(self, x: np.ndarray) -> None:
        """The tangency watch's check at x: raises _TangencyTouchedError where a new tangency has been touched at
        TANGENCY_WATCH_CHECKS checks (its peak speeds from the velocity's extremes, exact for a polynomial)."""
        found = self._tangencies(x, exact=False)
        touched = set() if found is None else set(zip(found[0].tolist(), found[1].tolist(), strict=True))
        for t in touched:
            self._watch.touched[t] = self._watch.touched.get(t, 0) + 1
        if max(self._watch.touched.values(), default=0) >= TANGENCY_WATCH_CHECKS:
            self._watch.x = x.copy()
            raise _TangencyTouchedError

    def _program_rows(self, g: np.ndarray) -> np.ndarray:
        """The program's rows of the constraint values g: the limit rows in it (self.rows), then every row from n_g on
        (the free form's via-points and kept tangencies); those of the functions' Jacobian."""
        return np.concatenate([g[self.rows], g[self.n_g :]])

    def values(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """Cost E and constraint values g, as functions() but without any gradient (for finite differences)."""
        cost, _, g, _ = self._functions(x, gradient=False)
        return cost, g

    def _functions(self, x: np.ndarray, gradient: bool):
        model = self.model
        motion = fit_motion(model, x, gradient=gradient, clamp=True)
        # The peaks of the program's rows are sampled with the energy (with its gradients). With gradients and rows
        # left out (screened at the start), only the program's peaks are found, on their own segments: the rows
        # left out are NaN, and have no Jacobian rows (the solver never reads them; values() computes every row).
        rows = self.rows[self.rows < self.n_peaks]
        screened = gradient and rows.size < self.n_peaks
        read = peak_nodes(model, motion, self.grid, self.refine_floor, rows if screened else None)
        energy = cell_energy(model, motion, read.points())
        peak, d_peak = read.peaks(energy.extra)
        g_peak = np.abs(peak) / self.peak_bounds[read.index]
        dg_peak = None if d_peak is None else np.sign(peak)[None] * d_peak / self.peak_bounds[read.index]
        if screened:  # every peak's row, NaN where left out
            every = np.full(self.n_peaks, np.nan)
            every[read.index] = g_peak
            g_peak = every
        parts = [(g_peak, dg_peak)]
        nv = model.num_vars
        if self.reach_constrained:
            r, dr = model.plan.reach_excess(x[:nv], gradient)
            parts.append((r, None if dr is None else np.pad(dr, ((0, len(x) - nv), (0, 0)))))
        if model.case.position_limits:
            p, dp = position_excess(model, motion)
            parts.append((p.ravel(), None if dp is None else dp.reshape(len(x), -1)))
        if self.free_form:  # the via-points, equalities
            e, de = freeform.via_errors(model, x, gradient, clamp=True)
            parts.append((e.ravel(), None if de is None else de.reshape(len(x), -1)))
        if self._kept is not None:
            parts.append(self._kept_excess(motion))
        g = np.concatenate([v for v, _ in parts])
        if not gradient:
            return energy.total, None, g, None
        # The Jacobian (the program's rows: the limit rows in it, self.rows, then every row of g from n_g on; variables)
        return energy.total, energy.d_total, g, np.concatenate([d.T for _, d in parts])

    def decision(self, y: np.ndarray) -> np.ndarray:
        """The decision vector x of the solver's variables y."""
        return y if self._basis is None else self._offset + self._basis @ y

    def _solver_vector(self, x: np.ndarray) -> np.ndarray:
        """The solver's variables of a decision vector, with the free control points' units whitened at x."""
        if not self.free_form:
            return x
        nv = self.model.num_vars
        U, inverse = freeform.whitening(self.model, x, self._free)
        self._basis = np.zeros((len(x), nv + len(self._free)))
        self._basis[:nv, :nv] = np.eye(nv)
        self._basis[self._free, nv:] = inverse
        return np.concatenate([x[:nv], U @ x[self._free]])

    def _wrap(self, cost: bool):
        """The cost, or the program's constraints (_program_rows), as a function for the program."""

        def f(z):
            if z.dtype != object:
                out = self.functions(self.decision(np.asarray(z, dtype=float)))
                return np.atleast_1d(out[0] if cost else self._program_rows(out[2]))
            out = self.functions(self.decision(ExtractValue(z).ravel()))
            grad = out[1] if cost else out[3]
            if self._basis is not None:
                grad = grad @ self._basis
            grad = self._chain(grad, z)
            if cost:
                return AutoDiffXd(out[0], grad)
            return InitializeAutoDiff(self._program_rows(out[2]), grad)

        return f

    def _bind(self) -> None:
        """(Re)binds the program's constraints as one (_program_rows): the limit rows in it under their current upper
        bounds (self.limit_ub), the free form's via-points (equalities) and kept tangencies. In one binding, the
        solver calls Python twice an evaluation (cost and constraints), each call with its variables as autodiff."""
        if self.constraints is not None:
            self.prog.RemoveConstraint(self.constraints)
        n_kept = 0 if self._kept is None else len(self._kept[0])
        lower = np.concatenate([np.full(len(self.rows), -np.inf), np.zeros(self.n_eq), np.full(n_kept, -np.inf)])
        upper = np.concatenate([self.limit_ub, np.zeros(self.n_eq), np.full(n_kept, -TANGENT_MARGIN)])
        self.constraints = self.prog.AddConstraint(self._wrap(False), lower, upper, vars=self.vars)
        self._cache_key = None  # the Jacobian's rows changed

    def _chain(self, grad: np.ndarray, z: np.ndarray) -> np.ndarray:
        """A gradient with respect to the solver's variables y as the solver takes it: times the gradient that z (y as
        autodiff) carries, the program's variable scaling. In a solve, that diagonal is checked once against z's,
        then used as it is (extracting z's took a tenth of the free form's evaluation)."""
        if self._z_scale is None or not self._z_checked:
            dz = ExtractGradient(z)
            if self._z_scale is None or not np.array_equal(dz, np.diag(self._z_scale)):
                return grad @ dz
            self._z_checked = True
        return grad * self._z_scale

    def _build(self) -> MathematicalProgram:
        prog = MathematicalProgram()
        model = self.model
        nvar = model.num_vars + len(self._free) if self.free_form else model.num_vars
        x = prog.NewContinuousVariables(nvar, "x")
        self.vars = x
        Ti = x[: self.nseg]
        prog.AddBoundingBoxConstraint(self.t_min, np.inf, Ti)
        if self.cycle_time is not None:
            prog.AddLinearEqualityConstraint(np.ones((1, self.nseg)), [self.cycle_time], Ti)
        else:
            lo, hi = self.cycle_time_range
            prog.AddLinearConstraint(np.ones((1, self.nseg)), [lo], [hi], Ti)
        if self.redundant:  # t_min <= t_a <= T / 2
            ta = x[self.nseg : self.nseg + 1]
            prog.AddBoundingBoxConstraint(self.t_min, np.inf, ta)
            prog.AddLinearConstraint(
                np.append(-0.5 * np.ones(self.nseg), 1.0)[None, :], [-np.inf], [0.0], x[: self.nseg + 1]
            )
        prog.AddCost(self._wrap(True), vars=x)
        nj, npieces = model.num_joints, self.npieces
        n_g = 5 * nj * npieces + (model.num_via if self.reach_constrained else 0)
        n_g += 2 * nj * npieces if model.case.position_limits else 0
        ub = np.ones(n_g)
        ub[5 * nj * npieces :] = 0.0  # reach excess (m) <= 0, position excess <= 0
        self.n_g, self.n_peaks, self.limits_ub = n_g, 5 * nj * npieces, ub
        self.rows = np.arange(n_g)  # the limit rows in the program (screened at each start)
        self.limit_ub = ub  # their upper bounds in the program (polished: inside limits_ub)
        self.n_eq = nj * (model.num_via - 2) if self.free_form else 0  # the free form's interior via-points
        # The unit of each g in the relative violations of exact_violation (the reach in m, of the arm's length).
        self.g_unit = np.ones(n_g)
        if self.reach_constrained:
            first = 5 * nj * npieces
            self.g_unit[first : first + self.model.num_via] = self.model.plan.kinematics.reach_scale_m
        self.prog, self.constraints = prog, None
        self._bind()
        return prog

    # ---- solving ----------------------------------------------------------------
    def solve(self, x0: np.ndarray, solver: str = "snopt", start: str = "given") -> Solution:
        """Solves from x0; the answer is re-evaluated with the exact model before it is accepted.

        Where the solver stops short, what a careful user would do next: stalled at a kink of E, it goes on
        from a lower point next to it, with every velocity that touches zero there kept on its side (E has an
        infinite slope beyond; the free form's first run ends as soon as its iterates keep returning to such a
        velocity, TANGENCY_WATCH_EVERY); out of iterations away from feasibility, on from where it stopped; an answer
        just past a bound (the exact check's finer grid, a kink of a peak) is polished: solved again with the
        bounds that much inside. A point is accepted as optimal only if the exact model finds it feasible and,
        where the solver did not converge on the program itself, no small feasible step lowers its energy.
        """
        s, options = _solver(solver, self.free_form)
        self.num_evaluations = 0
        t0 = time.perf_counter()
        x = np.asarray(x0, dtype=float)
        self.prog.ClearVariableScaling()  # IPOPT takes no scaling (Drake warns, and ignores it)
        x_start, steps, accepted, last_violation = x, [], False, None  # the violation where it last stopped short
        energy = np.inf  # of the last stop at a feasible point
        lowest = None  # (energy, x, violation, binding) of the lowest of them
        try:
            for restart in range(RESTARTS + 1):
                if restart == 0:
                    self._screen(x, fresh=True)
                y = self._solver_vector(x)  # the free form's control points in units at x
                if solver == "snopt" and (restart == 0 or self.free_form):
                    # Each duration in units of its start: SNOPT's first quasi-Newton steps are then of the
                    # right size for short and long segments alike (about 13 % fewer evaluations).
                    nv = self.model.num_vars
                    for v, scale in zip(self.vars[:nv], np.maximum(x[:nv], self.t_min), strict=True):
                        self.prog.SetVariableScaling(v, float(scale))
                self._z_scale, self._z_checked = np.ones(len(self.vars)), False
                for i, scale in self.prog.GetVariableScaling().items():
                    self._z_scale[i] = scale
                # (never the last run: the solve ends on a run the solver itself ended)
                watch = self.free_form and solver == "snopt" and self.keep_tangencies
                watch = watch and restart < min(TANGENCY_WATCH_RUNS, RESTARTS)
                self._watch = _TangencyWatch() if watch else None
                try:
                    result = s.Solve(self.prog, y, options)
                except RuntimeError:  # Drake's, about an exception raised in the functions
                    if self._watch is None or self._watch.x is None:
                        raise
                finally:
                    watched, self._watch = self._watch, None
                interrupt.raise_if_pending()
                if watched is not None and watched.x is not None:  # its iterates sat on a velocity touching zero
                    if self._keep_tangencies(watched.x):
                        steps.append("a velocity touched zero: kept off it")
                    else:
                        steps.append("on from where a velocity touched zero")
                    x = freeform.project(self.model, watched.x)
                    continue
                x = self.decision(np.asarray(result.GetSolution(self.vars), dtype=float))
                stalled, at_limit, outcome = _stop(solver, result)
                name = result.get_solution_result().name
                if self.free_form:  # the via-points exactly (the solver meets its equalities to its tolerance)
                    x = freeform.project(self.model, x)
                violation, binding = self.exact_violation(x)
                feasible = violation <= FEASIBILITY_TOLERANCE
                if not feasible and self._screen(x, fresh=False):
                    steps.append("again with the limits that came near")
                    continue
                if feasible and not stalled and self._kept is None:
                    accepted = result.is_success()
                    break
                if not feasible:
                    before = self.exact_violation(x_start)[0] if last_violation is None else last_violation
                    if violation <= POLISHED_UP_TO and name not in INFEASIBLE_OUTCOMES:
                        self.limit_ub = self.limit_ub - 2 * violation * self.g_unit[self.rows]
                        self._bind()
                        steps.append(f"polished ({violation:.2g} past)")
                    elif at_limit and violation < 0.5 * before:  # out of iterations, and getting nearer
                        steps.append("on from where it stopped")
                    else:
                        break
                    last_violation = violation
                    continue
                # The exact energy has kinks (where a joint's Coulomb sign flips, where a drive's power
                # touches zero); the solver stalls on a minimum at a kink, or crawls along one. Such a
                # point (or a solution with velocities kept off zero) is accepted only if no small
                # feasible step lowers E. The free form's solver stalls on kinks it cannot leave: it ends
                # when a restart gains less than FREE_FORM_GAIN of E.
                previous, energy = energy, self.energy(x)
                if lowest is None or energy < lowest[0]:
                    lowest = (energy, x, violation, binding)
                if self.free_form and previous - energy < FREE_FORM_GAIN * energy:
                    accepted = True
                    steps.append(f"a restart gains < {FREE_FORM_GAIN:g} of E")
                    break
                lower = self.lowering_step(x, energy)
                if lower is None:
                    accepted = True
                    steps.append("no lower point nearby")
                    break
                if self.keep_tangencies and self._keep_tangencies(x):
                    steps.append("velocities kept off zero")
                elif self.free_form and energy - lower[1] < FREE_FORM_GAIN * energy:
                    # A restart from a point this little lower gains about as little (K = 60, T = 3 s, redundant:
                    # 3e-6 J in 47 evaluations after a step of 5e-6 J): the free form ends there.
                    x = x + lower[0]
                    violation, binding = self.exact_violation(x)
                    feasible = violation <= FEASIBILITY_TOLERANCE
                    accepted = True
                    steps.append(f"a lower point nearby, by < {FREE_FORM_GAIN:g} of E")
                    break
                else:
                    x = x + lower[0]
                    steps.append("from a lower point nearby")
        finally:
            self._release()
        if accepted and feasible and lowest is not None and self.energy(x) > lowest[0]:
            # a restart ended above an earlier run's stop: that stop is the answer (seen in an experiment that
            # stopped SNOPT's runs early, since taken out: with the tangencies kept there, K = 40, redundant, the
            # restart ended at 16.811 J against 16.654 J)
            _, x, violation, binding = lowest
            steps.append("back to the lowest stop")
        elapsed = time.perf_counter() - t0
        if accepted and feasible:
            status = Status.OPTIMAL
        elif name in INFEASIBLE_OUTCOMES and not feasible:
            status = Status.INFEASIBLE
        else:  # the solver stopped short, or claimed success on a point the exact model rejects
            status = Status.FAILED
        detail = f"{solver}: {', '.join([outcome, *steps])}; " + violation_text(violation, binding)
        evaluation = evaluate_vector(self.model, x, self._exact_peaks(x)) if status is Status.OPTIMAL else None
        return Solution(
            status=status,
            detail=detail,
            binding=binding,
            max_violation=violation,
            solver=solver,
            evaluations=self.num_evaluations,
            solve_time_s=elapsed,
            start=start,
            case=self.model.case,
            timing=self.model.timing(x),
            evaluation=evaluation,
            preset=self._preset,
            trajectory="434" if not self.free_form else "bspline",
        )

    def _screen(self, x: np.ndarray, fresh: bool) -> bool:
        """Puts the limit rows that matter at x into the program (peaks above SCREEN of their bound, the free form's
        FREE_FORM_SCREEN; every other row), and, unless ``fresh``, keeps those already there with their bounds;
        whether the rows changed."""
        screen = FREE_FORM_SCREEN if self.free_form else SCREEN
        keep = (np.arange(self.n_g) >= self.n_peaks) | (self.values(x)[1][: self.n_g] >= screen)
        if not fresh:
            keep[self.rows] = True
        rows = np.flatnonzero(keep)
        if np.array_equal(rows, self.rows):
            return False
        ub = self.limits_ub[rows]
        if not fresh:  # the rows already there keep their (polished) bounds
            ub[np.isin(rows, self.rows)] = self.limit_ub
        self.rows, self.limit_ub = rows, ub
        self._bind()
        return True

    # ---- tangencies: a velocity touching zero, kept on its side ------------------------
    def _keep_tangencies(self, x: np.ndarray) -> bool:
        """Adds every velocity extremum of x that touches zero without crossing it (within TANGENT_BELOW of the
        joint's peak speed) to the kept tangencies; whether there was a new one.

        Where a velocity dips through zero, a pair of Coulomb cuts appears, and the energy of the dip grows as
        the square root of its depth: E has an infinite slope there, on which SNOPT's steps stall. Kept on its
        side (the velocity's lowest value in the window between its neighbouring extremes, a smooth constraint),
        the tangency becomes a bound that SNOPT moves along.
        """
        new = self._tangencies(x, exact=True)
        if new is None:
            return False
        self._kept = new if self._kept is None else tuple(np.concatenate(p) for p in zip(self._kept, new, strict=True))
        self._bind()
        return True

    def _tangencies(self, x: np.ndarray, exact: bool) -> tuple[np.ndarray, ...] | None:
        """The new tangencies of x (segment, joint, window start, end, side), with the free form's stretches
        (_stretches), or None; each joint's peak speed from the exact peaks, or (not ``exact``, the watch's) from
        the velocity's extremes and the segments' ends."""
        motion = fit_motion(self.model, x, clamp=True)
        ext = velocity_extremes(motion.spline.coeffs)  # (nseg, nj, ne), sorted, 1.0 where there are fewer
        seg, joint, which = np.nonzero((ext > 1e-6) & (ext < 1 - 1e-6))
        s0 = ext[seg, joint, which]
        k = np.arange(seg.size)
        js = joint_samples(motion, seg, s0)
        qd, jerk = js.q[1][joint, k], js.q[3][joint, k]
        # The window between the neighbouring extremes (or the segment's ends).
        bounded = np.concatenate([np.zeros((*ext.shape[:2], 1)), ext, np.ones((*ext.shape[:2], 1))], axis=-1)
        a, b = bounded[seg, joint, which], bounded[seg, joint, which + 2]
        side = np.sign(jerk)  # +1: a minimum of qd, kept >= 0
        if exact:
            peak_speed = self._exact_peaks(x).speed
        else:
            peak_speed = np.abs(joint_samples(motion, *every_segment(len(ext), np.array([0.0]))).q[1]).max(axis=1)
            np.maximum.at(peak_speed, joint, np.abs(qd))
        near = TANGENT_BELOW * peak_speed[joint]
        ends = joint_samples(motion, np.concatenate([seg, seg]), np.concatenate([a, b])).q[1]
        ends = side * ends[np.tile(joint, 2), np.arange(2 * k.size)].reshape(2, -1)
        # A tangency: the extremum touches zero, the window's ends are clearly on its side (not the start of
        # the cycle, at rest, where a velocity leaves zero one way or the other). The free form's knot intervals
        # are short: where its velocity hugs zero, their ends are near zero too; on its side is enough, away
        # from the cycle's ends.
        if self.free_form:
            away = np.all(ends > -near, axis=0) & (seg > 0) & (seg < len(ext) - 1)
        else:
            away = np.all(ends > near, axis=0)
        touch = (np.abs(qd) <= near) & (side != 0) & away
        if self._kept is not None:  # not kept already
            for k_seg, k_joint, k_a, k_b, _ in zip(*self._kept, strict=True):
                touch &= ~((seg == k_seg) & (joint == k_joint) & (s0 > k_a) & (s0 < k_b))
        if not np.any(touch):
            return None
        new = tuple(v[touch] for v in (seg, joint, a, b, side))
        if self.free_form:
            before = () if self._kept is None else zip(self._kept[0], self._kept[1], strict=True)
            new = self._stretches(motion, ext, new, TANGENT_BELOW * peak_speed, set(before))
        return new

    @staticmethod
    def _stretches(
        motion: Motion, ext: np.ndarray, new: tuple[np.ndarray, ...], near: np.ndarray, taken: set[tuple[int, int]]
    ) -> tuple[np.ndarray, ...]:
        """The free form's new tangencies (segment, joint, window start, end, side), each with every knot interval
        around it on which its joint's velocity stays on its side (within ``near``, per joint) kept whole, up to
        the intervals at the cycle's ends (at rest there) and to those (segment, joint) ``taken`` already (a new
        tangency in the stretch of another is kept by it).

        Where the velocity hugs zero over a stretch (the quill descending as slowly as the cycle allows, its
        Coulomb friction carrying part of its weight), a tangency kept in one interval moves on to the next one,
        a round each (K = 60, T = 3 s, the robot alone: four rounds, 577 evaluations, 15.7999 J); with the
        stretch kept, one round (326 evaluations, 15.7958 J)."""
        nseg, nj = ext.shape[:2]
        points = np.concatenate([np.zeros((nseg, nj, 1)), ext, np.ones((nseg, nj, 1))], axis=-1)  # ends, extremes
        n = points.shape[-1]
        qd = joint_samples(motion.without_gradient(), np.repeat(np.arange(nseg), nj * n), points.ravel()).q[1]
        qd = qd[np.tile(np.repeat(np.arange(nj), n), nseg), np.arange(nseg * nj * n)].reshape(nseg, nj, n)
        kept, whole = [], set()
        for seg, joint, a, b, side in zip(*new, strict=True):
            if (seg, joint) in whole:  # in the stretch of another of the new tangencies
                continue
            kept.append((seg, joint, a, b, side))
            on_side = np.all(side * qd[:, joint] > -near[joint], axis=1)
            taken.add((seg, joint))
            for step in (-1, 1):
                k = seg + step
                while 0 < k < nseg - 1 and on_side[k] and (k, joint) not in taken:
                    kept.append((k, joint, 0.0, 1.0, side))
                    taken.add((k, joint))
                    whole.add((k, joint))
                    k += step
        return tuple(np.array(c) for c in zip(*kept, strict=True))

    def _kept_excess(self, motion: Motion) -> tuple[np.ndarray, np.ndarray | None]:
        """-side qd / speed bound at the lowest point of side qd in each kept tangency's window (<= 0: on its
        side), and its gradient (the point is an extremum or a window's end: the gradient there is exact)."""
        seg, joint, a, b, side = self._kept
        k = np.arange(seg.size)
        ext = velocity_extremes(motion.spline.coeffs)[seg, joint]  # (K, ne)
        cand = np.column_stack([a, b, np.where((ext > a[:, None]) & (ext < b[:, None]), ext, a[:, None])])
        n = cand.shape[1]
        qd = joint_samples(motion.without_gradient(), np.repeat(seg, n), cand.ravel()).q[1]
        low = cand[k, np.argmin(side[:, None] * qd[np.repeat(joint, n), np.arange(n * k.size)].reshape(-1, n), axis=1)]
        js = joint_samples(motion, seg, low)
        scale = -side / self.model.limits.speed[joint]
        return scale * js.q[1][joint, k], None if js.d_q is None else scale * dense(js.d_q[1][:, joint, k], js.slots)

    def _release(self) -> None:
        """Drops the kept tangencies and restores the bounds of a solve."""
        self._kept = self._z_scale = None
        self.limit_ub = self.limits_ub[self.rows]
        self._bind()

    def energy(self, x: np.ndarray) -> float:
        """The exact energy of x (IK clamped, as in the solver)."""
        return cell_energy(self.model, fit_motion(self.model, x, clamp=True)).total

    def lowering_step(
        self, x: np.ndarray, e0: float, step: float = 1e-4, tol: float = 1e-8
    ) -> tuple[np.ndarray, float] | None:
        """A feasible step of +-``step`` s along each timing direction (keeping sum T_i) that lowers
        the exact energy ``e0`` of x by more than ``tol`` relative, and the energy there; or None: a
        first-order check of a kink. A step
        feasible here keeps every kept tangency at least as far on its side as x does (E has an infinite
        slope beyond; nearer to it, the step would only spend the tangency's margin)."""
        kept = None if self._kept is None else self._kept_excess(fit_motion(self.model, x, clamp=True))[0]
        n = self.model.num_vars
        nseg = self.nseg
        dirs = []
        for k in range(n):
            d = np.zeros(n)
            d[k] = 1.0
            if k < nseg and self.cycle_time is not None:
                d[:nseg] -= 1.0 / nseg  # keep the cycle time
            dirs += [d, -d]

        def moved(h: float, d: np.ndarray) -> tuple[np.ndarray, float]:
            y = x + h * np.pad(d, (0, len(x) - n)) / np.linalg.norm(d)
            if self.free_form:  # the control points follow to keep the via-points
                y = freeform.project(self.model, y)
            return y, self.energy(y)

        for d in dirs:
            y, e = moved(step, d)
            if e < e0 * (1 - tol) and self.exact_violation(y)[0] <= 0:
                if kept is None or np.all(self._kept_excess(fit_motion(self.model, y, clamp=True))[0] <= kept):
                    # The free form stalls farther from its optimum in timing: the step doubles while E falls.
                    h = step
                    while self.free_form:
                        z, ez = moved(2 * h, d)
                        if not (ez < e and self.exact_violation(z)[0] <= 0):
                            break
                        y, e, h = z, ez, 2 * h
                    return y - x, e
        return None

    def _exact_peaks(self, x: np.ndarray) -> Peaks:
        """The exact peaks of x (raises DrakeCellError if a via-point is out of reach); the last one is kept."""
        key = x.tobytes()
        if self._exact is None or self._exact[0] != key:
            self._exact = (key, exact_peaks(self.model, fit_motion(self.model, x)))
        return self._exact[1]

    def exact_violation(self, x: np.ndarray) -> tuple[float, str]:
        """Largest relative violation of every constraint, with the exact model, and which limit it is."""
        model, nseg = self.model, self.nseg
        names = model.cell.joint_names
        T = x[:nseg]
        viol = {"segment time >= minimum": float(np.max((self.t_min - T) / self.t_min))}
        Tsum = T.sum()
        if self.cycle_time is not None:
            viol["sum of segment times = T"] = abs(Tsum - self.cycle_time) / self.cycle_time
        else:
            lo, hi = self.cycle_time_range
            viol["cycle time in range"] = max(lo - Tsum, Tsum - hi) / lo
        if self.redundant:
            viol["t_a <= T/2"] = (x[nseg] - Tsum / 2) / Tsum
            viol["t_a > 0"] = -x[nseg] / Tsum
            if self.reach_constrained:
                r, _ = model.plan.reach_excess(x[: model.num_vars])
                k = int(np.argmax(r))
                viol[f"via-point {k + 1} within reach"] = float(r[k]) / model.plan.kinematics.reach_scale_m
        if self.free_form:
            miss = freeform.via_point_misses(model, x)
            k = int(np.argmax(miss))
            viol[f"via-point {k + 1} passed ({miss[k]:.2g} m off)"] = float(miss[k]) / freeform.VIA_POINT_SCALE_M
        if model.case.position_limits:
            p, _ = position_excess(model, fit_motion(model, x, clamp=True))
            side, j, i = np.unravel_index(int(np.argmax(p)), p.shape)
            where = f"{('lowest', 'highest')[side]} position of {names[j]} in segment {i + 1}"
            viol[f"{where} within the URDF's limits"] = float(p[side, j, i])
        try:
            peaks = self._exact_peaks(x)
        except DrakeCellError as e:
            return np.inf, str(e)
        fields = ("speed", "acceleration", "jerk", "motor_torque_Nm", "motor_power_W")
        for q, name in enumerate(fields):
            ratio = getattr(peaks, name) / self.bounds[q] - 1.0
            j = int(np.argmax(ratio))
            unit = ("N m", "W")[q - 3] if q >= 3 else ""
            value = getattr(peaks, name)[j]
            viol[f"peak {QUANTITIES[q]} of {names[j]}: {value:.4g} {unit} against {self.bounds[q, j]:g}"] = float(
                ratio[j]
            )
        worst = max(viol, key=viol.get)
        if viol[worst] <= FEASIBILITY_TOLERANCE:  # all met: name the limit nearest to its bound
            worst = max((k for k in viol if k.startswith("peak")), key=viol.get)
        return float(max(viol[worst], 0.0)), worst

"""Energy-optimal timing (Eq. 22) as a Drake MathematicalProgram, solved by SNOPT or IPOPT.

Decision variables x = (T_1..T_{N-1}, t_a) (no t_a for the robot alone). Cost:
E_robot + E_table. Constraints: sum T_i = T (or T in a range, for the free cycle
time); T_i >= the preset's minimum; 0 < t_a <= T/2; the peaks of |speed|,
|acceleration|, |jerk| of every joint and of |motor torque|, |motor power| of
every motor within their bounds; with synchronized via timing, every via-point
within the robot's reach; with ``Case.position_limits`` (beyond the paper), every
joint within the URDF's position limits. Cost and constraints carry exact gradients (the
motion's forward-mode derivatives), handed to the solver through AutoDiffXd.

The cost is exactly the reported energy (drake_cell.energy); the peaks are those of
drake_cell.peaks on a grid of Gauss-Legendre nodes and the segment ends. The exact energy
has kinks (where a joint's Coulomb sign flips, where a drive's power touches zero): where
SNOPT stalls on one, the point is accepted only if no small feasible step lowers the energy,
and SNOPT restarts from a lower point if one does. Every answer is re-checked with the exact
model before it is accepted. The timing vector x lives only here and in the pipeline's stages;
the answer is a Solution holding a typed Timing.
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.solvers import IpoptSolver, MathematicalProgram, SnoptSolver, SolverOptions

from drake_cell.energy import cell_energy
from drake_cell.errors import DrakeCellError
from drake_cell.evaluation import evaluate_vector, exact_peaks
from drake_cell.model import FEASIBILITY_TOLERANCE, CaseModel, Peaks
from drake_cell.motion import every_segment, fit_motion, samples_at
from drake_cell.peaks import QUANTITIES, peak_nodes
from drake_cell.ranges import position_excess
from drake_cell.solution import Solution, Status

SOLVERS = {"snopt": SnoptSolver, "ipopt": IpoptSolver}
SNOPT_STALLED = (32, 41)  # SNOPT's exits "major iteration limit reached", "current point cannot be improved"
SNOPT_RESTARTS = 4  # from a lower point next to where SNOPT stalled
SNOPT_MAJOR_ITERATIONS = 25  # near a kink SNOPT crawls on: more iterations gain < 1e-8 of E
REFINED_FROM = 0.5  # a peak below this fraction of its bound on the solver's grid is not refined: it does not bind


class TimingProblem:
    """The program of Eq. 22 for one case model and a fixed cycle time T or a range of them."""

    def __init__(
        self,
        model: CaseModel,
        cycle_time: float | None = None,
        cycle_time_range: tuple[float, float] | None = None,
    ):
        if (cycle_time is None) == (cycle_time_range is None):
            raise DrakeCellError("give either a cycle time or a cycle-time range")
        self.model = model
        self.cycle_time, self.cycle_time_range = cycle_time, cycle_time_range
        self.nseg = model.num_segments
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
        self.refine_floor = REFINED_FROM * self.bounds
        self.reach_constrained = model.plan.targets_move
        self._cache_key: bytes | None = None
        self._cache = None
        self._exact: tuple[bytes, Peaks] | None = None
        self.num_evaluations = 0
        self._preset = model.cell.to_dict()
        self.prog = self._build()

    # ---- the functions, with gradients, computed once per x ---------------------
    def functions(self, x: np.ndarray):
        """Cost E and its gradient; constraint values g (peaks / bounds, reach) and their Jacobian."""
        key = x.tobytes()
        if key == self._cache_key:
            return self._cache
        self.num_evaluations += 1
        self._cache_key, self._cache = key, self._functions(x, gradient=True)
        return self._cache

    def values(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """Cost E and constraint values g, as functions() but without any gradient (for finite differences)."""
        cost, _, g, _ = self._functions(x, gradient=False)
        return cost, g

    def _functions(self, x: np.ndarray, gradient: bool):
        model = self.model
        motion = fit_motion(model, x, gradient=gradient, clamp=True)
        grid_samples = samples_at(model, motion.without_gradient(), *every_segment(self.nseg, self.grid))
        where = peak_nodes(model, motion, self.grid, grid_samples, self.refine_floor)
        energy = cell_energy(model, motion, where.nodes())
        peak, d_peak = where.peaks(energy.extra)
        g_peak = (np.abs(peak) / self.bounds[:, :, None]).reshape(-1)
        dg_peak = None
        if gradient:
            dg_peak = (np.sign(peak)[None] * d_peak / self.bounds[None, :, :, None]).reshape(len(x), -1)
        parts = [(g_peak, dg_peak)]
        if self.reach_constrained:
            parts.append(model.plan.reach_excess(x, gradient))
        if model.case.position_limits:
            p, dp = position_excess(model, motion)
            parts.append((p.ravel(), None if dp is None else dp.reshape(len(x), -1)))
        g = np.concatenate([v for v, _ in parts])
        if not gradient:
            return energy.total, None, g, None
        return energy.total, energy.d_total, g, np.concatenate([d for _, d in parts], axis=1).T

    def _wrap(self, which: int):
        def f(z):
            if z.dtype != object:
                return np.atleast_1d(self.functions(np.asarray(z, dtype=float))[which])
            x = ExtractValue(z).ravel()
            dz = ExtractGradient(z)
            out = self.functions(x)
            value, grad = out[which], out[which + 1]
            if which == 0:
                return AutoDiffXd(value, grad @ dz)
            return InitializeAutoDiff(value, grad @ dz)

        return f

    def _build(self) -> MathematicalProgram:
        prog = MathematicalProgram()
        nvar = self.model.num_vars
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
            prog.AddBoundingBoxConstraint(self.t_min, np.inf, x[-1])
            prog.AddLinearConstraint(np.append(-0.5 * np.ones(self.nseg), 1.0)[None, :], [-np.inf], [0.0], x)
        prog.AddCost(self._wrap(0), vars=x)
        nj = len(self.model.cell.joint_names)
        n_g = 5 * nj * self.nseg + (self.model.num_via if self.reach_constrained else 0)
        n_g += 2 * nj * self.nseg if self.model.case.position_limits else 0
        ub = np.ones(n_g)
        ub[5 * nj * self.nseg :] = 0.0  # reach excess (m) <= 0, position excess <= 0
        prog.AddConstraint(self._wrap(2), np.full(n_g, -np.inf), ub, vars=x, description="peaks")
        return prog

    # ---- solving ----------------------------------------------------------------
    def solve(self, x0: np.ndarray, solver: str = "snopt", start: str = "given") -> Solution:
        """Solves from x0; the answer is re-evaluated with the exact model before it is accepted."""
        if solver not in SOLVERS:
            raise DrakeCellError(f"solver '{solver}': expected one of {', '.join(SOLVERS)}")
        options = SolverOptions()
        if solver == "snopt":
            s = SnoptSolver()
            options.SetOption(s.solver_id(), "Major feasibility tolerance", 1e-8)
            options.SetOption(s.solver_id(), "Major optimality tolerance", 1e-6)
            options.SetOption(s.solver_id(), "Major iterations limit", SNOPT_MAJOR_ITERATIONS)
            options.SetOption(s.solver_id(), "Verify level", -1)  # the gradients are checked by the tests
        else:
            s = IpoptSolver()
            options.SetOption(s.solver_id(), "tol", 1e-9)
            options.SetOption(s.solver_id(), "print_level", 0)
        self.num_evaluations = 0
        t0 = time.perf_counter()
        x = np.asarray(x0, dtype=float)
        # Each duration in units of its start: SNOPT's first quasi-Newton steps are then of the
        # right size for short and long segments alike (about 13 % fewer evaluations).
        for v, scale in zip(self.vars, np.maximum(x, self.t_min), strict=True):
            self.prog.SetVariableScaling(v, float(scale))
        for restart in range(SNOPT_RESTARTS + 1):
            result = s.Solve(self.prog, x, options)
            x = np.asarray(result.GetSolution(self.vars), dtype=float)
            violation, binding = self.exact_violation(x)
            outcome = result.get_solution_result().name
            feasible = violation <= FEASIBILITY_TOLERANCE
            stalled_at_minimum = False
            if solver != "snopt" or result.get_solver_details().info not in SNOPT_STALLED or not feasible:
                break
            # The exact energy has kinks (where a joint's Coulomb sign flips, where a drive's power
            # touches zero); SNOPT stalls on a minimum at a kink, or runs out of major iterations
            # crawling along one. Such a point is accepted only if no small feasible step lowers E;
            # if one does, SNOPT starts again from there.
            step = self.lowering_step(x)
            info = result.get_solver_details().info
            outcome = f"SNOPT info {info}, " + ("no lower point nearby" if step is None else "a lower point nearby")
            if restart:
                outcome += f" (after {restart} restarts)"
            stalled_at_minimum = step is None
            if stalled_at_minimum:
                break
            x = x + step
        elapsed = time.perf_counter() - t0
        if (result.is_success() or stalled_at_minimum) and feasible:
            status = Status.OPTIMAL
        elif outcome in ("kInfeasibleConstraints", "kInfeasibleOrUnbounded") and not feasible:
            status = Status.INFEASIBLE
        else:  # the solver stopped short, or claimed success on a point the exact model rejects
            status = Status.FAILED
        detail = f"{solver}: {outcome}; exact max violation {violation:.3g} ({binding})"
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
        )

    def energy(self, x: np.ndarray) -> float:
        """The exact energy of x (IK clamped, as in the solver)."""
        return cell_energy(self.model, fit_motion(self.model, x, clamp=True)).total

    def lowering_step(self, x: np.ndarray, step: float = 1e-4, tol: float = 1e-8) -> np.ndarray | None:
        """A feasible step of +-``step`` s along each timing direction (keeping sum T_i) that lowers
        the exact energy by more than ``tol`` relative, or None: a first-order check of a kink."""
        e0 = self.energy(x)
        n = self.model.num_vars
        nseg = self.nseg
        dirs = []
        for k in range(n):
            d = np.zeros(n)
            d[k] = 1.0
            if k < nseg and self.cycle_time is not None:
                d[:nseg] -= 1.0 / nseg  # keep the cycle time
            dirs += [d, -d]
        for d in dirs:
            y = x + step * d / np.linalg.norm(d)
            if self.energy(y) < e0 * (1 - tol) and self.exact_violation(y)[0] <= 0:
                return y - x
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
            viol["t_a <= T/2"] = (x[-1] - Tsum / 2) / Tsum
            viol["t_a > 0"] = -x[-1] / Tsum
            if self.reach_constrained:
                r, _ = model.plan.reach_excess(x)
                k = int(np.argmax(r))
                viol[f"via-point {k + 1} within reach"] = float(r[k]) / model.plan.kinematics.reach_scale_m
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
        if viol[worst] <= 1e-12:  # all met (to rounding): name the limit nearest to its bound
            worst = max((k for k in viol if k.startswith("peak")), key=viol.get)
        return float(max(viol[worst], 0.0)), worst

"""Energy-optimal timing (Eq. 22) as a Drake MathematicalProgram, solved by SNOPT or IPOPT.

Decision variables x = (T_1..T_{N-1}, t_a) (no t_a for the robot alone). Cost:
E_robot + E_table. Constraints: sum T_i = T (or T in a range, for the free cycle
time); T_i >= the preset's minimum; 0 < t_a <= T/2; the peaks of |speed|,
|acceleration|, |jerk| of every joint and of |motor torque|, |motor power| of
every motor within their bounds; with synchronized via timing, every via-point
within the robot's reach; with ``Case.position_limits`` (beyond the paper), every
joint within the URDF's position limits. Cost and constraints carry exact gradients (the
evaluator's forward-mode derivatives), handed to the solver through AutoDiffXd.

The cost is exactly the reported energy (drake_cell.evaluate); the peaks are
those of drake_cell.peaks on a grid of Gauss-Legendre nodes and the segment ends.
The exact energy has kinks (where a joint's Coulomb sign flips, where a drive's
power touches zero): where SNOPT stalls on one, the point is accepted only if no
small feasible step lowers the energy, and SNOPT restarts from a lower point if
one does. Every answer is re-checked with the exact model before it is accepted.
"""

from __future__ import annotations

import dataclasses as dc
import time

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.solvers import IpoptSolver, MathematicalProgram, SnoptSolver, SolverOptions

from drake_cell.errors import UserError
from drake_cell.evaluate import FEASIBILITY_TOLERANCE, Evaluation, Evaluator
from drake_cell.peaks import QUANTITIES, peak_nodes

SOLVERS = {"snopt": SnoptSolver, "ipopt": IpoptSolver}
SNOPT_STALLED = (32, 41)  # SNOPT's exits "major iteration limit reached", "current point cannot be improved"
SNOPT_RESTARTS = 4  # from a lower point next to where SNOPT stalled
SNOPT_MAJOR_ITERATIONS = 25  # near a kink SNOPT crawls on: more iterations gain < 1e-8 of E


@dc.dataclass(frozen=True)
class SolveRecord:
    """What one solve did, and the exact evaluation of its answer (None unless it succeeded)."""

    solver: str
    status: str  # "optimal", "infeasible" or "failed"
    detail: str
    iterations: int  # gradient evaluations: Drake's SNOPT/IPOPT bindings expose no iteration count
    solve_time_s: float
    max_violation: float  # largest relative constraint violation, re-evaluated with the exact model
    binding: str  # the limit nearest to (or farthest past) its bound
    start: str
    x: np.ndarray
    evaluation: Evaluation | None

    @property
    def success(self) -> bool:
        return self.status == "optimal"

    def to_json_dict(self) -> dict:
        out = {
            "status": self.status,
            "detail": self.detail,
            "solver": self.solver,
            "iterations": self.iterations,
            "solve_time_s": self.solve_time_s,
            "max_violation": self.max_violation,
            "binding": self.binding,
            "start": self.start,
        }
        if self.evaluation is not None:
            out.update(self.evaluation.to_json_dict())
        else:  # where the solver stopped, for the record (its energy is not a result)
            out["last_iterate"] = self.x.tolist()
        return out


class TimingProblem:
    """The program of Eq. 22 for one evaluator and a fixed cycle time T or a range of them."""

    def __init__(
        self,
        evaluator: Evaluator,
        cycle_time: float | None = None,
        cycle_time_range: tuple[float, float] | None = None,
    ):
        if (cycle_time is None) == (cycle_time_range is None):
            raise ValueError("give either a cycle time or a cycle-time range")
        self.ev = ev = evaluator
        self.cycle_time, self.cycle_time_range = cycle_time, cycle_time_range
        self.nseg = ev.num_via - 1
        self.redundant = not ev.case.robot_only
        self.t_min = ev.cell.config.numerics.min_segment_time_s
        T_lo = cycle_time if cycle_time is not None else cycle_time_range[0]
        if T_lo < self.nseg * self.t_min:
            raise UserError(
                f"cycle time {T_lo:g} s: expected at least {self.nseg} x the minimum segment "
                f"time {self.t_min:g} s = {self.nseg * self.t_min:g} s"
            )
        # Grid for the peaks: Gauss-Legendre nodes and the segment ends.
        self.grid = np.concatenate([[0.0], ev.nodes, [1.0]])
        lim = ev.limits
        self.bounds = np.stack([lim.speed, lim.acceleration, lim.jerk, lim.motor_torque_Nm, lim.motor_power_W])
        self._cache_key: bytes | None = None
        self._cache = None
        self.num_evaluations = 0
        self.prog = self._build()

    # ---- the functions, with gradients, computed once per x ---------------------
    def functions(self, x: np.ndarray):
        """Cost E and its gradient; constraint values g (peaks / bounds, reach) and their Jacobian."""
        key = x.tobytes()
        if key == self._cache_key:
            return self._cache
        self.num_evaluations += 1
        self._cache_key, self._cache = key, self._functions(x, with_gradient=True)
        return self._cache

    def values(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """Cost E and constraint values g, as functions() but without any gradient (for finite differences)."""
        cost, _, g, _ = self._functions(x, with_gradient=False)
        return cost, g

    def _functions(self, x: np.ndarray, with_gradient: bool):
        ev = self.ev
        ev.spline(x, with_gradient=with_gradient, strict=False)  # fitted once for every sample below
        where = peak_nodes(ev, x, self.grid, ev.samples(x, self.grid, strict=False), strict=False)
        cost, d_cost, at = ev.energy_and_samples(x, where.nodes(), with_gradient, strict=False)
        peak, d_peak = where.peaks(at)
        g_peak = (np.abs(peak) / self.bounds[:, :, None]).reshape(-1)
        dg_peak = None
        if with_gradient:
            dg_peak = (np.sign(peak)[None] * d_peak / self.bounds[None, :, :, None]).reshape(len(x), -1)
        parts = [(g_peak, dg_peak)]
        if ev.case.via_timing == "synchronized" and self.redundant:
            parts.append(ev.reach_excess(x, with_gradient=with_gradient))
        if ev.case.position_limits:
            p, dp = self.position_excess(x, with_gradient=with_gradient)
            parts.append((p.ravel(), None if dp is None else dp.reshape(len(x), -1)))
        g = np.concatenate([v for v, _ in parts])
        if not with_gradient:
            return cost, None, g, None
        return cost, d_cost, g, np.concatenate([d for _, d in parts], axis=1).T

    def position_excess(self, x: np.ndarray, with_gradient: bool = False):
        """How far each joint's lowest / highest position in each segment lies beyond the URDF's limits,
        relative to the joint's range (2, 3, nseg; <= 0 within), and d/dx (nvar, 2, 3, nseg)."""
        lower, upper = self.ev.cell.position_limits
        span = (upper - lower)[:, None]
        ext, d_ext = self.ev.position_extremes(x, with_gradient, strict=False)
        excess = np.stack([(lower[:, None] - ext[0]) / span, (ext[1] - upper[:, None]) / span])
        if not with_gradient:
            return excess, None
        return excess, np.stack([-d_ext[:, 0], d_ext[:, 1]], axis=1) / span[None, None]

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
        nvar = self.ev.num_vars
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
        n_g = 15 * self.nseg + (self.ev.num_via if self.ev.case.via_timing == "synchronized" and self.redundant else 0)
        n_g += 6 * self.nseg if self.ev.case.position_limits else 0
        ub = np.ones(n_g)
        ub[15 * self.nseg :] = 0.0  # reach excess (m) <= 0, position excess <= 0
        prog.AddConstraint(self._wrap(2), np.full(n_g, -np.inf), ub, vars=x, description="peaks")
        return prog

    # ---- solving ----------------------------------------------------------------
    def solve(self, x0: np.ndarray, solver: str = "snopt", start: str = "given") -> SolveRecord:
        """Solves from x0; the answer is re-evaluated with the exact model before it is accepted."""
        if solver not in SOLVERS:
            raise UserError(f"solver '{solver}': expected one of {', '.join(SOLVERS)}")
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
            status = "optimal"
        elif outcome in ("kInfeasibleConstraints", "kInfeasibleOrUnbounded") and not feasible:
            status = "infeasible"
        else:  # the solver stopped short, or claimed success on a point the exact model rejects
            status = "failed"
        detail = f"{solver}: {outcome}; exact max violation {violation:.3g} ({binding})"
        evaluation = (
            self.ev.evaluate(x[: self.nseg], x[-1] if self.redundant else None) if status == "optimal" else None
        )
        return SolveRecord(
            solver, status, detail, self.num_evaluations, elapsed, violation, binding, start, x, evaluation
        )

    def lowering_step(self, x: np.ndarray, step: float = 1e-4, tol: float = 1e-8) -> np.ndarray | None:
        """A feasible step of +-``step`` s along each timing direction (keeping sum T_i) that lowers
        the exact energy by more than ``tol`` relative, or None: a first-order check of a kink."""
        e0 = self.ev.energy(x)[0]
        n = self.ev.num_vars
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
            if self.ev.energy(y, strict=False)[0] < e0 * (1 - tol) and self.exact_violation(y)[0] <= 0:
                return y - x
        return None

    def exact_violation(self, x: np.ndarray) -> tuple[float, str]:
        """Largest relative violation of every constraint, with the exact model, and which limit it is."""
        ev, nseg = self.ev, self.nseg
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
            if ev.case.via_timing == "synchronized":
                r, _ = ev.reach_excess(x)
                k = int(np.argmax(r))
                viol[f"via-point {k + 1} within reach"] = float(r[k]) / float(np.sum(ev.cell.link_lengths))
        if ev.case.position_limits:
            p, _ = self.position_excess(x)
            side, j, i = np.unravel_index(int(np.argmax(p)), p.shape)
            viol[f"{('lowest', 'highest')[side]} position of j{j + 1} in segment {i + 1} within the URDF's limits"] = (
                float(p[side, j, i])
            )
        try:
            peaks = ev.peaks(x)
        except UserError as e:
            return np.inf, str(e)
        names = ("speed", "acceleration", "jerk", "motor_torque_Nm", "motor_power_W")
        for q, name in enumerate(names):
            ratio = getattr(peaks, name) / self.bounds[q] - 1.0
            j = int(np.argmax(ratio))
            unit = ("N m", "W")[q - 3] if q >= 3 else ""
            viol[
                f"peak {QUANTITIES[q]} of j{j + 1}: {getattr(peaks, name)[j]:.4g} {unit} against {self.bounds[q, j]:g}"
            ] = float(ratio[j])
        worst = max(viol, key=viol.get)
        if viol[worst] <= 1e-12:  # all met (to rounding): name the limit nearest to its bound
            worst = max((k for k in viol if k.startswith("peak")), key=viol.get)
        return float(max(viol[worst], 0.0)), worst


def initial_guesses(ev: Evaluator, cycle_time: float) -> dict[str, np.ndarray]:
    """Chord-length and centripetal distributions of T over the segments (paper Section 3, ref. 25).

    Distances are those of the end-effector between via-points in the world, as the robot
    sees them with the table at rest at the start (robot alone) or by the paper's via timing.
    """
    nseg = ev.num_via - 1
    x_mid = ev.check_timing(np.full(nseg, cycle_time / nseg), None if ev.case.robot_only else cycle_time / 3)
    p_W, _ = ev.via_world_positions(x_mid)
    d = np.linalg.norm(np.diff(p_W, axis=0), axis=1)
    t_min = ev.cell.config.numerics.min_segment_time_s
    out = {}
    for name, w in (("chord", d), ("centripetal", np.sqrt(d))):
        w = np.maximum(w, 1e-9)
        T = np.maximum(cycle_time * w / w.sum(), t_min)
        T *= cycle_time / T.sum()
        out[name] = T if ev.case.robot_only else np.append(T, cycle_time / 3)
    return out


def scale_to(x: np.ndarray, nseg: int, cycle_time: float) -> np.ndarray:
    """A timing scaled to a new cycle time (segment times and t_a in proportion)."""
    return x * (cycle_time / np.sum(x[:nseg]))


def optimize(
    ev: Evaluator,
    cycle_time: float | None = None,
    cycle_time_range: tuple[float, float] | None = None,
    solver: str = "snopt",
    starts: dict[str, np.ndarray] | None = None,
) -> SolveRecord:
    """The best of the solves from the given starts (default: chord and centripetal guesses).

    For a free cycle time, the guesses are spread over the range. Returns the best
    successful record, or, when none succeeded, the one nearest to feasibility.
    """
    problem = TimingProblem(ev, cycle_time, cycle_time_range)
    if starts is None:
        if cycle_time is not None:
            starts = initial_guesses(ev, cycle_time)
        else:
            lo, hi = cycle_time_range
            starts = {}
            for T in np.linspace(lo, hi, 5)[1:-1]:
                starts.update({f"{k}@{T:.2f}s": v for k, v in initial_guesses(ev, T).items()})
    records = [problem.solve(x0, solver, name) for name, x0 in starts.items()]
    good = [r for r in records if r.success]
    if good:
        return min(good, key=lambda r: r.evaluation.energy_total_J)
    return min(records, key=lambda r: r.max_violation)

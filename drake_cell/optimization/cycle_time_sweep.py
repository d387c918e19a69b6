"""The sweep of Figs. 2 and 7: the optimum at each cycle time, from long to short, until infeasible.

Each T starts from the previous optimum scaled to the new T and from the
chord-length and centripetal guesses (paper Section 3), and keeps the best.
"""

from __future__ import annotations

import csv
import dataclasses as dc
import io
from collections.abc import Callable, Mapping, Sequence

import numpy as np
from tqdm import tqdm

from drake_cell.case import Case
from drake_cell.cell.case_model import CaseModel
from drake_cell.cell.plant import Cell
from drake_cell.errors import DrakeCellError, expect_type
from drake_cell.optimization.backends import backend
from drake_cell.optimization.solution import Solution
from drake_cell.optimization.solve import best_of_starts, free_form_starts, initial_guesses, scale_to
from drake_cell.optimization.timing_program import TimingProblem
from drake_cell.output import write_atomic
from drake_cell.pipeline import freeform
from drake_cell.timing import MAX_DURATION_S, PAPER_CYCLE_TIME_RANGE_S
from drake_cell.trajectories.bspline import control_points_for


@dc.dataclass(frozen=True)
class SweepResult:
    """The optimum at each cycle time swept (the last one may have failed), and where it stopped."""

    solutions: tuple[Solution, ...]
    cycle_times_s: tuple[float, ...]

    @property
    def feasible(self) -> list[tuple[float, Solution]]:
        return [(T, r) for T, r in zip(self.cycle_times_s, self.solutions, strict=True) if r.success]

    @property
    def shortest_feasible_s(self) -> float | None:
        f = self.feasible
        return min(T for T, _ in f) if f else None

    @property
    def stopped_at_s(self) -> float | None:
        """The first cycle time with no feasible solution (None when the sweep reached its end)."""
        bad = [T for T, r in zip(self.cycle_times_s, self.solutions, strict=True) if not r.success]
        return bad[0] if bad else None

    def best(self) -> tuple[float, Solution] | None:
        f = self.feasible
        return min(f, key=lambda p: p[1].energy_total_J) if f else None


MAX_SWEEP_POINTS = 10_000  # a sweep longer than this is a mistake in its range or step
# After its first point, a sweep of the 434 starts from its previous optimum and from these of the paper's guesses
# (solve.initial_guesses): on the study's twelve sweeps of 51 points (2026-12-15), the optima from all three starts
# agreed to 3e-10 relative at every point of the paper's eight, and to 1e-6 at all but three of the synchronized
# ones' 204: at two the centripetal start ended 3e-3 higher (the previous and chord starts found the optimum), at
# one the previous 1.6e-6 higher (the chord and centripetal starts 1e-7 apart). A third start cost 40 % of a
# sweep's CPU.
CONTINUED_WITH = ("chord",)


@dc.dataclass(frozen=True)
class SweepRange:
    """The cycle times swept, from long to short: t_from, t_from - step, ... down to t_to (s)."""

    t_from: float = PAPER_CYCLE_TIME_RANGE_S[1]
    t_to: float = PAPER_CYCLE_TIME_RANGE_S[0]
    step: float = 0.1  # the paper does not state its step

    def __post_init__(self):
        values = (self.t_from, self.t_to, self.step)
        if not all(isinstance(v, (int, float)) and np.isfinite(v) for v in values):
            raise DrakeCellError(f"sweep range: expected finite numbers in s, got {values}")
        if not (self.step > 0 and self.t_to > 0 and MAX_DURATION_S >= self.t_from >= self.t_to):
            raise DrakeCellError(
                f"sweep range: expected {MAX_DURATION_S:g} s >= from >= to > 0 and step > 0, got {values}"
            )
        if (self.t_from - self.t_to) / self.step + 1 > MAX_SWEEP_POINTS:
            raise DrakeCellError(
                f"sweep range: {(self.t_from - self.t_to) / self.step + 1:.3g} cycle times, expected at most "
                f"{MAX_SWEEP_POINTS} (a larger step or a shorter range)"
            )

    def cycle_times(self) -> np.ndarray:
        """t_from, t_from - step, ... down to t_to (inclusive, to rounding)."""
        n = int(np.floor((self.t_from - self.t_to) / self.step + 1e-9)) + 1
        return np.round(self.t_from - self.step * np.arange(n), 10)

    @classmethod
    def add_arguments(cls, parser, number: Callable[[str], float] = float) -> None:
        """The sweep's --from, --to, --step options of a command line (one definition for every command), each
        read by ``number``."""
        d = cls()
        parser.add_argument(
            "--from", dest="t_from", type=number, default=d.t_from, help=f"longest T (s; default {d.t_from:g})"
        )
        parser.add_argument(
            "--to", dest="t_to", type=number, default=d.t_to, help=f"shortest T (s; default {d.t_to:g})"
        )
        parser.add_argument("--step", type=number, default=d.step, help=f"step of T (s; default {d.step:g})")

    @classmethod
    def from_arguments(cls, args) -> SweepRange:
        return cls(args.t_from, args.t_to, args.step)


def sweep_model(
    model: CaseModel,
    sweep_range: SweepRange = SweepRange(),
    solver: str = "snopt",
    progress: bool = True,
    label: str = "sweep",
) -> SweepResult:
    """Optimum at each T from sweep_range.t_from down to sweep_range.t_to; halts at the first T with no feasible
    solution.
    The 434 starts from the paper's guesses at the first T, then from its previous optimum and CONTINUED_WITH;
    the free form from the 434's optimum at T (fitted) and from its previous optimum."""
    solutions, times = [], []
    previous: np.ndarray | None = None
    bar = tqdm(sweep_range.cycle_times(), desc=label, unit="T", disable=not progress, leave=False)
    for T in bar:
        starts = initial_guesses(model, float(T))
        if model.control_points is not None:
            starts = free_form_starts(model, float(T), None, solver, starts)
        elif previous is not None:
            starts = {k: starts[k] for k in CONTINUED_WITH}
        if previous is not None:
            starts = {"previous": scale_to(model, previous, float(T)), **starts}
        problem = TimingProblem(model, cycle_time=float(T))
        rec = best_of_starts(problem, starts, solver)
        solutions.append(rec)
        times.append(float(T))
        if not rec.success:
            break
        previous = freeform.decision_vector(model, rec.timing, rec.robot_trajectory)
        bar.set_postfix(E=f"{rec.energy_total_J:.3f} J")
    bar.close()
    return SweepResult(tuple(solutions), tuple(times))


def sweep(
    cell: Cell,
    case: Case = Case(),
    sweep_range: SweepRange = SweepRange(),
    solver: str = "snopt",
    progress: bool = False,
    trajectory: str = "434",
    branch: str | None = None,
) -> SweepResult:
    """The energy-optimal timing at each cycle time of the range, from long to short (paper Figs. 2 and 7); it
    stops at the first cycle time without a feasible solution. On one IK branch: each optimum starts from the
    previous one's.

    Args:
        cell, case: as for optimize().
        sweep_range: the cycle times, from SweepRange.t_from down to t_to by step (s).
        solver: "snopt" or "ipopt".
        progress: a progress bar on standard error.
        trajectory: "434" or "bspline" (the free form's optima).
        branch: the IK branch's name (as for optimize()); None: the preset's.

    Returns:
        The SweepResult: a Solution per cycle time swept, the shortest feasible one, and why it stopped.
    """
    expect_type(cell, Cell, "cell")
    expect_type(case, Case, "case")
    expect_type(sweep_range, SweepRange, "sweep_range")
    backend(solver)
    control_points = control_points_for(trajectory)
    if branch is None:
        model = CaseModel.build(cell, case, control_points=control_points)
    else:
        expect_type(branch, str, "branch")
        model = CaseModel.on_every_branch(cell, case, control_points, branch)[0]
    return sweep_model(model, sweep_range, solver, progress)


CSV_PARTS = ("configuration", "cycle_time_s", "status", "energy_total_J", "energy_robot_J", "energy_table_J")
CSV_TIMING = ("accel_time_s", "accel_ratio", "segment_times_s", "solver", "start", "max_violation", "binding")


def csv_fields(joint_names: Sequence[str]) -> tuple[str, ...]:
    """The sweep CSV's header: the configuration, the cycle time and the energies of the parts, then an
    ``energy_<joint>_J`` per robot joint (its motor's energy), then the timing and how the solve ended."""
    return (*CSV_PARTS, *(f"energy_{name}_J" for name in joint_names), *CSV_TIMING)


def _joint_names(solution: Solution) -> tuple[str, ...] | None:
    """The robot joints of the solution's cell: its evaluation's, else its preset's motors' (None without either)."""
    if solution.evaluation is not None:
        return solution.evaluation.joint_names
    if solution.preset is not None:
        return tuple(m["joint"] for m in solution.preset["motors"])
    return None


def sweep_joint_names(results: Mapping[str, SweepResult]) -> tuple[str, ...]:
    """The robot joints of the sweeps' cell, in its motors' order, from their solutions; DrakeCellError unless
    the solutions name the joints of one cell."""
    names = {n for result in results.values() for r in result.solutions if (n := _joint_names(r)) is not None}
    if len(names) > 1:
        found = "; ".join(", ".join(n) for n in sorted(names))
        raise DrakeCellError(f"sweep CSV: the sweeps are of cells with different robot joints ({found})")
    if not names:
        raise DrakeCellError("sweep CSV: no solution of the sweeps names its cell's robot joints")
    return names.pop()


def sweep_csv(results: Mapping[str, SweepResult]) -> str:
    """Sweeps of one cell as CSV text (csv_fields of its joints): one row per configuration and cycle time,
    energies per part and per motor, every row as wide as the header (a failed solve's energies empty)."""
    joints = sweep_joint_names(results)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(csv_fields(joints))
    for name, result in results.items():
        for T, r in zip(result.cycle_times_s, result.solutions, strict=True):
            e = r.evaluation
            ta = e.accel_time_s if e is not None else None
            row = [name, f"{T:.4f}", r.status.value]
            if e is not None:
                energies = (e.energy_total_J, e.energy_robot_J, e.energy_table_J, *e.energy_per_motor_J)
                row += [f"{v:.9g}" for v in energies]
            else:
                row += [""] * (3 + len(joints))
            row += [
                "" if ta is None else f"{ta:.6g}",
                "" if ta is None else f"{ta / T:.6g}",
                " ".join(f"{t:.6g}" for t in r.timing.segment_times_s),
                r.solver, r.start, f"{r.max_violation:.3g}", r.binding,
            ]  # fmt: skip
            w.writerow(row)
    return buf.getvalue()


def write_sweep_csv(results: Mapping[str, SweepResult], path) -> None:
    """Writes the sweeps' CSV (sweep_csv) atomically."""
    write_atomic(path, sweep_csv(results))

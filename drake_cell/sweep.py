"""The sweep of Figs. 2 and 7: the optimum at each cycle time, from long to short, until infeasible.

Each T starts from the previous optimum scaled to the new T and from the
chord-length and centripetal guesses (paper Section 3), and keeps the best.
"""

from __future__ import annotations

import csv
import dataclasses as dc
import io

import numpy as np
from tqdm import tqdm

from drake_cell.errors import UserError
from drake_cell.evaluate import Evaluator
from drake_cell.io import write_atomic
from drake_cell.optimize import SolveRecord, TimingProblem, initial_guesses, scale_to


@dc.dataclass(frozen=True)
class SweepResult:
    """The optimum at each cycle time swept (the last one may have failed), and where it stopped."""

    records: tuple[SolveRecord, ...]
    cycle_times_s: tuple[float, ...]

    @property
    def feasible(self) -> list[tuple[float, SolveRecord]]:
        return [(T, r) for T, r in zip(self.cycle_times_s, self.records, strict=True) if r.success]

    @property
    def shortest_feasible_s(self) -> float | None:
        f = self.feasible
        return min(T for T, _ in f) if f else None

    @property
    def stopped_at_s(self) -> float | None:
        """The first cycle time with no feasible solution (None when the sweep reached its end)."""
        bad = [T for T, r in zip(self.cycle_times_s, self.records, strict=True) if not r.success]
        return bad[0] if bad else None

    def best(self) -> tuple[float, SolveRecord] | None:
        f = self.feasible
        return min(f, key=lambda p: p[1].evaluation.energy_total_J) if f else None


def cycle_times(t_from: float, t_to: float, step: float) -> np.ndarray:
    """t_from, t_from - step, ... down to t_to (inclusive, to rounding)."""
    if step <= 0 or t_to <= 0 or t_from < t_to:
        raise UserError(f"sweep range: expected from >= to > 0 and step > 0, got {t_from}, {t_to}, {step}")
    n = int(np.floor((t_from - t_to) / step + 1e-9)) + 1
    return np.round(t_from - step * np.arange(n), 10)


def sweep(
    ev: Evaluator,
    t_from: float = 7.0,
    t_to: float = 2.0,
    step: float = 0.1,
    solver: str = "snopt",
    progress: bool = True,
    label: str = "sweep",
) -> SweepResult:
    """Optimum at each T from t_from down to t_to; halts at the first T with no feasible solution."""
    nseg = ev.num_via - 1
    records, times = [], []
    previous: SolveRecord | None = None
    bar = tqdm(cycle_times(t_from, t_to, step), desc=label, unit="T", disable=not progress, leave=False)
    for T in bar:
        starts = initial_guesses(ev, float(T))
        if previous is not None:
            starts = {"previous": scale_to(previous.x, nseg, float(T)), **starts}
        problem = TimingProblem(ev, cycle_time=float(T))
        tried = [problem.solve(x0, solver, name) for name, x0 in starts.items()]
        good = [r for r in tried if r.success]
        rec = (
            min(good, key=lambda r: r.evaluation.energy_total_J) if good else min(tried, key=lambda r: r.max_violation)
        )
        records.append(rec)
        times.append(float(T))
        if not rec.success:
            break
        previous = rec
        bar.set_postfix(E=f"{rec.evaluation.energy_total_J:.3f} J")
    bar.close()
    return SweepResult(tuple(records), tuple(times))


CSV_FIELDS = (
    "configuration", "cycle_time_s", "status", "energy_total_J", "energy_robot_J", "energy_table_J",
    "energy_j1_J", "energy_j2_J", "energy_j3_J", "accel_time_s", "accel_ratio", "segment_times_s",
    "solver", "start", "max_violation", "binding",
)  # fmt: skip


def sweep_csv(results: dict[str, SweepResult]) -> str:
    """Sweeps as CSV text: one row per configuration and cycle time, energies per part and per motor."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_FIELDS)
    for name, result in results.items():
        for T, r in zip(result.cycle_times_s, result.records, strict=True):
            e = r.evaluation
            ta = e.accel_time_s if e is not None else None
            row = [name, f"{T:.4f}", r.status]
            if e is not None:
                energies = (e.energy_total_J, e.energy_robot_J, e.energy_table_J, *e.energy_per_motor_J)
                row += [f"{v:.9g}" for v in energies]
            else:
                row += [""] * 6
            row += [
                "" if ta is None else f"{ta:.6g}",
                "" if ta is None else f"{ta / T:.6g}",
                " ".join(f"{t:.6g}" for t in r.x[: len(r.x) - (ta is not None)]),
                r.solver, r.start, f"{r.max_violation:.3g}", r.binding,
            ]  # fmt: skip
            w.writerow(row)
    return buf.getvalue()


def write_sweep_csv(results: dict[str, SweepResult], path) -> None:
    """Writes the sweeps' CSV atomically."""
    write_atomic(path, sweep_csv(results))

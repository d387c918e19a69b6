"""Beyond the 434: the free-form B-spline against the paper's 434 spline, for one cell and case, and the
section of `drake-cell reproduce` that shows it.

At a cycle time T, the 434 optimum (Eq. 22) against the free form's at the same T; and the free form's
own free-cycle-time optimum against the 434's. The free form starts from the 434 optimum at T (its
B-spline fitted through the via-points); its free-cycle-time solve from the 434's free-cycle-time
optimum, and from its own optimum at T where that needs less.
"""

from __future__ import annotations

import dataclasses as dc
from pathlib import Path

from drake_cell.case import Case
from drake_cell.cell.case_model import CaseModel
from drake_cell.cell.plant import Cell
from drake_cell.optimization.solution import Solution
from drake_cell.optimization.solve import best_solution, optimize_model
from drake_cell.output import merge_json, write_atomic, write_json
from drake_cell.paper.study import CASES, CONFIGS, case_of
from drake_cell.pipeline import freeform
from drake_cell.render import figures
from drake_cell.timing import PAPER_CYCLE_TIME_RANGE_S
from drake_cell.trajectories.bspline import DEFAULT_CONTROL_POINTS

CYCLE_TIME_S = 3.0  # the issue's comparison point (paper Section 4's T range holds it for both configurations)


@dc.dataclass(frozen=True)
class Saving:
    """The free form's energy against the 434's: saving_J = E_434 - E_free (> 0: the free form needs less)."""

    energy_434_J: float
    energy_free_form_J: float

    @property
    def saving_J(self) -> float:
        return self.energy_434_J - self.energy_free_form_J

    @property
    def saving_percent(self) -> float:
        return 100.0 * self.saving_J / self.energy_434_J

    def to_json(self) -> dict:
        return {
            "energy_434_J": self.energy_434_J,
            "energy_free_form_J": self.energy_free_form_J,
            "saving_J": self.saving_J,
            "saving_percent": self.saving_percent,
        }


@dc.dataclass(frozen=True)
class FreeFormComparison:
    """The four optima of one cell and case: the 434 and the free form at T, and both with T free in a range."""

    case: Case
    cycle_time_s: float
    cycle_time_range_s: tuple[float, float]
    at_cycle_time: tuple[Solution, Solution]  # (434, free form) at T
    free_cycle_time: tuple[Solution, Solution]  # (434, free form), each at its own optimal T

    @property
    def solved(self) -> bool:
        return all(s.success for s in (*self.at_cycle_time, *self.free_cycle_time))

    @property
    def saving_at_cycle_time(self) -> Saving:
        """The free form at T against the 434 at T (DrakeCellError if either did not solve)."""
        a, b = self.at_cycle_time
        return Saving(a.energy_total_J, b.energy_total_J)

    @property
    def saving_free_cycle_time(self) -> Saving:
        """The free form's free-cycle-time optimum against the 434's."""
        a, b = self.free_cycle_time
        return Saving(a.energy_total_J, b.energy_total_J)

    def to_json(self) -> dict:
        """The numbers for a report: energies, savings in J and %, the optimal cycle times, the status of each."""
        a, b = self.free_cycle_time
        out = {
            "case": self.case.to_json(),
            "cycle_time_s": self.cycle_time_s,
            "cycle_time_range_s": list(self.cycle_time_range_s),
            "status": {
                "434": self.at_cycle_time[0].status.value,
                "free_form": self.at_cycle_time[1].status.value,
                "434_free_cycle_time": a.status.value,
                "free_form_free_cycle_time": b.status.value,
            },
        }
        if self.solved:
            out["at_cycle_time"] = self.saving_at_cycle_time.to_json()
            out["free_cycle_time"] = {
                **self.saving_free_cycle_time.to_json(),
                "cycle_time_434_s": a.timing.cycle_time_s,
                "cycle_time_free_form_s": b.timing.cycle_time_s,
            }
        return out


def compare_free_form(
    cell: Cell,
    case: Case,
    cycle_time: float = CYCLE_TIME_S,
    cycle_time_range: tuple[float, float] = PAPER_CYCLE_TIME_RANGE_S,
    solver: str = "snopt",
    control_points: int = DEFAULT_CONTROL_POINTS,
) -> FreeFormComparison:
    """The 434 and the free form, each at ``cycle_time`` and with the cycle time free in ``cycle_time_range``."""
    model_434 = CaseModel.build(cell, case)
    model = CaseModel.build(cell, case, control_points=control_points)
    at_434 = optimize_model(model_434, cycle_time=cycle_time, solver=solver)
    free_434 = optimize_model(model_434, cycle_time_range=cycle_time_range, solver=solver)

    def fitted(rec: Solution) -> dict:
        return (
            {}
            if not rec.success
            else {rec.start: freeform.fit(model, model_434.vector(rec.timing), rec.robot_trajectory)}
        )

    at_free = optimize_model(model, cycle_time=cycle_time, solver=solver, starts=fitted(at_434) or None)
    at_start = {}
    if at_free.success:
        at_start[f"free form at {cycle_time:g} s"] = freeform.decision_vector(
            model, at_free.timing, at_free.robot_trajectory
        )
    first = fitted(free_434) or at_start
    free_free = optimize_model(model, cycle_time_range=cycle_time_range, solver=solver, starts=first or None)
    # With T free the optimum needs at most the energy at T: from the optimum at T too, where it does not (from the
    # 434's start it needs less in every case of reproduce, and the second solve cost up to 34 s).
    needs_less = free_free.success and at_start and free_free.energy_total_J <= at_free.energy_total_J
    if at_start and first is not at_start and not needs_less:
        again = optimize_model(model, cycle_time_range=cycle_time_range, solver=solver, starts=at_start)
        free_free = best_solution([free_free, again])
    return FreeFormComparison(case, cycle_time, cycle_time_range, (at_434, at_free), (free_434, free_free))


# ---- the section of `drake-cell reproduce` --------------------------------------------------------------
def comparison_unit(preset: str, case: str, config: str) -> FreeFormComparison:
    """One comparison of the reproduce section (a unit of work for its pool): preset file, case, configuration."""
    return compare_free_form(Cell.from_yaml(preset), case_of(config, CASES[case]))


def units(presets: dict[str, Path]) -> dict[tuple[str, str, str], tuple[str, str, str]]:
    """The section's comparisons, (preset, case, configuration) -> the arguments of comparison_unit."""
    return {(p, c, g): (str(path), c, g) for p, path in presets.items() for c in CASES for g in CONFIGS}


def write_section(
    out: Path, presets: dict[str, Path], comparisons: dict[tuple[str, str, str], FreeFormComparison]
) -> None:
    """Writes out/beyond_434/ (the numbers, and per comparison the joint-speed, path and motor-power figures with
    both families overlaid), adds the numbers to summary.json and the section to REPORT.md."""
    folder = out / "beyond_434"
    data = {f"{p}/{c}/{g}": v.to_json() for (p, c, g), v in comparisons.items()}
    write_json(folder / "beyond_434.json", data)
    merge_json(out / "summary.json", {"beyond_434": data})
    lines = [
        "",
        "## Beyond the 434",
        "",
        f"The free-form B-spline ({DEFAULT_CONTROL_POINTS} control points per joint, the via-points as equalities "
        "at free pass times; drake_cell.pipeline.freeform) against the paper's 434 spline, same model and limits: at "
        f"T = {CYCLE_TIME_S:g} s, and each at its own optimal cycle time in [{PAPER_CYCLE_TIME_RANGE_S[0]:g}, "
        f"{PAPER_CYCLE_TIME_RANGE_S[1]:g}] s. Saving = E_434 - E_free form.",
        "",
        "| preset | case | configuration | 434 at T [J] | free form at T [J] | saving [J] | saving [%] "
        "| 434 free T [J] (T*) | free form free T [J] (T*) | saving [J] | saving [%] |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    shown = []
    for (p, c, g), v in comparisons.items():
        if not v.solved:
            status = ", ".join(f"{k} {s}" for k, s in v.to_json()["status"].items())
            lines.append(f"| {p} | {c} | {g} | {status} | | | | | | | |")
            continue
        at, free = v.saving_at_cycle_time, v.saving_free_cycle_time
        t434, tfree = (s.timing.cycle_time_s for s in v.free_cycle_time)
        lines.append(
            f"| {p} | {c} | {g} | {at.energy_434_J:.4f} | {at.energy_free_form_J:.4f} | {at.saving_J:.4f} | "
            f"{at.saving_percent:.2f} | {free.energy_434_J:.4f} ({t434:.3f} s) | {free.energy_free_form_J:.4f} "
            f"({tfree:.3f} s) | {free.saving_J:.4f} | {free.saving_percent:.2f} |"
        )
        model = CaseModel.build(Cell.from_yaml(presets[p]), v.case)
        pair = dict(zip(figures.FAMILIES, v.at_cycle_time, strict=True))
        pair = {k: (model, rec) for k, rec in pair.items()}
        where = folder / p / c / g
        label = f"{p}, {c}, {g.replace('_', ' ')}, T = {v.cycle_time_s:g} s"
        figures.plot_joint_profiles(
            pair, "speed", where / "joint_speed.png", f"Joint speed, 434 and free form ({label})"
        )
        figures.plot_path(pair, where / "path.png", f"End-effector path, 434 and free form ({label})")
        figures.plot_motor_power(
            pair, where / "motor_power.png", f"Motor power, 434 and free form ({label})", v.case.regenerative
        )
        shown.append(f"`beyond_434/{p}/{c}/{g}/`")
    lines += ["", "The joint speed, path and motor power at T, both families overlaid: " + ", ".join(shown) + "."]
    report = out / "REPORT.md"
    write_atomic(report, report.read_text() + "\n".join(lines) + "\n")

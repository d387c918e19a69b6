"""One study case of the paper, end to end: sweeps and free-cycle-time optima (computed once), then its files.

A case is a preset and a kind of drive (regenerative or not); it compares the two configurations, the
robot alone and the redundant cell, with the paper's via timing. :func:`solve_case` computes everything
the report and the figures need; :func:`write_case` renders it into ``<out>/<preset>/<case>/``: sweep.csv,
optimum_robot_only.json, optimum_redundant.json, the PNG figures of Figs. 2-10 and animation.html; beyond
the paper, optimum_<configuration>_position_limits.json, the optima within the URDF's joint position limits,
and optimum_redundant_synchronized.json, the redundant cell's optimum with the synchronized via timing (the
robot alone is the same with either via timing: its table stands still). :func:`run_shared_bus` adds the third
kind of drive, a shared DC bus, into ``<out>/<preset>/shared_bus/``.
"""

from __future__ import annotations

import dataclasses as dc
from pathlib import Path

import numpy as np

from drake_cell.case import Case, Drives, TableFormula, ViaTiming
from drake_cell.cell.case_model import CaseModel
from drake_cell.cell.plant import Cell
from drake_cell.optimization.cycle_time_sweep import SweepRange, SweepResult, sweep_model, write_sweep_csv
from drake_cell.optimization.solution import Solution
from drake_cell.optimization.solve import default_starts, optimize_model
from drake_cell.output import write_atomic
from drake_cell.pipeline.evaluation import profiles
from drake_cell.timing import Timing

CONFIGS = ("robot_only", "redundant")
CASES = {d.folder: d for d in (Drives.REGENERATIVE, Drives.PER_DRIVE)}  # the paper's two kinds, by study name


def case_of(
    config: str,
    drives: Drives,
    table_formula: TableFormula = "corrected",
    position_limits: bool = False,
    via_timing: ViaTiming = "paper",
) -> Case:
    """The case of a configuration (the paper's via timing unless given)."""
    return Case(
        robot_only=config == "robot_only",
        drives=drives,
        via_timing=via_timing,
        table_formula=table_formula,
        position_limits=position_limits,
    )


def run_sweep(
    preset: str,
    config: str,
    drives: Drives,
    sweep_range: SweepRange,
    solver: str = "snopt",
    via_timing: ViaTiming = "paper",
) -> SweepResult:
    """The sweep of one configuration (a unit of work for a process pool)."""
    model = CaseModel.build(Cell.from_yaml(preset), case_of(config, drives, via_timing=via_timing))
    return sweep_model(model, sweep_range, solver, progress=False)


def free_optimum(
    model: CaseModel, swept: SweepResult | None, sweep_range: SweepRange, solver: str = "snopt"
) -> Solution:
    """The energy-optimal cycle time in [t_to, t_from], started from the sweep's best points."""
    T_range = (sweep_range.t_to, sweep_range.t_from)
    if swept is None or swept.best() is None:
        return optimize_model(model, cycle_time_range=T_range, solver=solver)
    feasible = swept.feasible
    k = int(np.argmin([r.energy_total_J for _, r in feasible]))
    starts = {
        f"sweep T = {feasible[i][0]:g} s": model.vector(feasible[i][1].timing)
        for i in range(max(0, k - 1), min(len(feasible), k + 2))
    }
    return optimize_model(model, cycle_time_range=T_range, solver=solver, starts=starts)


def table_regenerated_J(model: CaseModel, solution: Solution, samples: int = 20001) -> float:
    """The energy the table feeds back over the cycle: the integral of min(P_LU, 0) (Eq. 7), trapezoid rule."""
    e = solution.evaluation
    assert e is not None, solution.detail  # an optimum's
    t = np.linspace(0.0, e.cycle_time_s, samples)
    P = profiles(model, e, t)["table_power"]
    return float(-np.trapezoid(np.minimum(P, 0.0), t))


def via_misses_mm(solution: Solution) -> np.ndarray:
    """How far (mm) the tool frame's origin is from each via-point at its time (Evaluation.via_point_miss_m)."""
    e = solution.evaluation
    assert e is not None and e.via_point_miss_m is not None, solution.detail  # an optimum's
    return 1e3 * e.via_point_miss_m


@dc.dataclass(frozen=True)
class CaseResult:
    """The outcome of one case with one via timing: its sweeps, its free-cycle-time optima per configuration,
    and beyond the paper the optima within the URDF's position limits (paper via timing only); at the redundant
    optimum (None if it failed) the table's regenerated energy and the via-point misses (mm, each via-point);
    with the paper's via timing, the same case with the synchronized one where it was computed."""

    preset: str
    case: str
    sweeps: dict[str, SweepResult]
    optima: dict[str, Solution]
    within_limits: dict[str, Solution]
    table_regenerated_J: float | None
    via_miss_mm: np.ndarray | None
    via_timing: str = "paper"
    synchronized: CaseResult | None = None


def _redundant_numbers(model: CaseModel, solution: Solution) -> tuple[float | None, np.ndarray | None]:
    """The table's regenerated energy and the via-point misses at the redundant cell's optimum (None if failed)."""
    if not solution.success:
        return None, None
    return table_regenerated_J(model, solution), via_misses_mm(solution)


def solve_case(
    preset: str,
    case: str,
    sweeps: dict[str, SweepResult],
    sweep_range: SweepRange,
    synchronized_sweep: SweepResult | None = None,
) -> CaseResult:
    """The free-cycle-time optima of a case from its sweeps, with and without the position limits; with the
    redundant cell's sweep for the synchronized via timing, its optimum too."""
    drives = CASES[case]
    cell = Cell.from_yaml(preset)
    models = {c: CaseModel.build(cell, case_of(c, drives)) for c in CONFIGS}
    optima = {c: free_optimum(models[c], sweeps[c], sweep_range) for c in CONFIGS}
    within = {
        c: free_optimum(CaseModel.build(cell, case_of(c, drives, position_limits=True)), sweeps[c], sweep_range)
        for c in CONFIGS
    }
    result = CaseResult(
        preset, case, sweeps, optima, within, *_redundant_numbers(models["redundant"], optima["redundant"])
    )
    if synchronized_sweep is None:
        return result
    model = CaseModel.build(cell, case_of("redundant", drives, via_timing="synchronized"))
    red = free_optimum(model, synchronized_sweep, sweep_range)
    sync = CaseResult(
        preset,
        case,
        {**sweeps, "redundant": synchronized_sweep},
        {**optima, "redundant": red},
        {},
        *_redundant_numbers(model, red),
        via_timing="synchronized",
    )
    return dc.replace(result, synchronized=sync)


def printed_eq21_optima(preset: str, case: str, sweep_range: SweepRange) -> dict[str, Solution]:
    """The redundant cell's free-cycle-time optimum with the paper's Eq. 21 as printed (a unit of work)."""
    model = CaseModel.build(Cell.from_yaml(preset), case_of("redundant", CASES[case], "printed"))
    return {"redundant": free_optimum(model, None, sweep_range)}


def run_shared_bus(
    preset: str, config: str, starts: dict[str, Timing], out_dir: Path, sweep_range: SweepRange, solver: str = "snopt"
) -> Solution:
    """The free-cycle-time optimum of a configuration on a shared DC bus (the paper's via timing), written as
    ``<out_dir>/optimum_<config>.json`` (a unit of work for a process pool).

    Its starts are ``starts`` (the other kinds of drive's optima: the constraints of Eq. 22 do not involve the
    drives, so their timings are feasible here, the per-drive one with less energy on the bus but for the
    table's braking) and the chord and centripetal guesses over the range."""
    model = CaseModel.build(Cell.from_yaml(preset), case_of(config, Drives.SHARED_BUS))
    T_range = (sweep_range.t_to, sweep_range.t_from)
    x0 = {f"{name} optimum": model.vector(t) for name, t in starts.items()} | default_starts(model, None, T_range)
    solution = optimize_model(model, cycle_time_range=T_range, solver=solver, starts=x0)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_atomic(out_dir / f"optimum_{config}.json", solution.dumps() + "\n")
    return solution


def write_case(result: CaseResult, out_dir: Path, animate: bool = True) -> Path:
    """Every file of a case from its results: the CSV, the optima's JSON, the figures, the animation."""
    from drake_cell.render import figures

    drives = CASES[result.case]
    cell = Cell.from_yaml(result.preset)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_sweep_csv({c: result.sweeps[c] for c in CONFIGS}, out_dir / "sweep.csv")
    for c in CONFIGS:
        write_atomic(out_dir / f"optimum_{c}.json", result.optima[c].dumps() + "\n")
        write_atomic(out_dir / f"optimum_{c}_position_limits.json", result.within_limits[c].dumps() + "\n")
    if result.synchronized is not None:
        sync = result.synchronized.optima["redundant"]
        write_atomic(out_dir / "optimum_redundant_synchronized.json", sync.dumps() + "\n")
    pairs = {
        c: (CaseModel.build(cell, case_of(c, drives)), result.optima[c]) for c in CONFIGS if result.optima[c].success
    }
    label = f"{Path(result.preset).stem}, {drives.words} drives"
    figures.plot_energy_vs_cycle_time(
        result.sweeps, out_dir / "energy_vs_cycle_time.png", f"Energy against T ({label})", result.optima
    )
    figures.plot_joint_profiles(pairs, "speed", out_dir / "joint_speed.png", f"Joint speed at the optima ({label})")
    figures.plot_joint_profiles(
        pairs, "acceleration", out_dir / "joint_acceleration.png", f"Joint acceleration at the optima ({label})"
    )
    figures.plot_path(pairs, out_dir / "path.png", f"End-effector path, workpiece frame ({label})")
    figures.plot_motor_power(
        pairs, out_dir / "motor_power.png", f"Motor power at the optima ({label})", drives.regenerative
    )
    if animate and len(pairs) == 2:
        from drake_cell.render.animate import export_animation

        motions = []
        for c in CONFIGS:
            e = result.optima[c].evaluation
            assert e is not None  # both optimal: pairs holds two
            motions.append((cell, e))
        export_animation(motions, out_dir / "animation.html", ["robot alone", "redundant cell"])
    return out_dir


def run_case(
    preset: str, case: str, out_root: Path, sweep_range: SweepRange = SweepRange(), animate: bool = True
) -> CaseResult:
    """One case, sequentially: both sweeps, both optima, all files, in <out_root>/<preset>/<case>/."""
    drives = CASES[case]
    sweeps = {c: run_sweep(preset, c, drives, sweep_range) for c in CONFIGS}
    result = solve_case(preset, case, sweeps, sweep_range)
    write_case(result, Path(out_root) / Path(preset).stem / case, animate)
    return result

"""One study case of the paper, end to end: sweeps, free-cycle-time optima, files and figures.

A case is a preset and a kind of drive (regenerative or not); it compares the two
configurations, the robot alone and the redundant cell, with the paper's via timing.
Everything is written into ``<out>/<preset>/<case>/``: sweep.csv, optimum_robot_only.json,
optimum_redundant.json, the PNG figures of Figs. 2-10, and animation.html; beyond the paper,
optimum_<configuration>_position_limits.json, the optima within the URDF's joint position limits.
"""

from __future__ import annotations

import dataclasses as dc
from pathlib import Path

import numpy as np

from drake_cell.cell import Cell
from drake_cell.config import load_config
from drake_cell.evaluate import Case, Evaluator
from drake_cell.io import write_json
from drake_cell.optimize import SolveRecord, optimize
from drake_cell.sweep import SweepResult, sweep, write_sweep_csv

CONFIGS = ("robot_only", "redundant")
CASES = {"regen": True, "non_regen": False}


@dc.dataclass(frozen=True)
class SweepRange:
    """The cycle times swept, from long to short (paper: 7 s to 2 s)."""

    t_from: float = 7.0
    t_to: float = 2.0
    step: float = 0.1


def case_of(config: str, regenerative: bool, table_formula: str = "corrected", position_limits: bool = False) -> Case:
    """The evaluator's case of a configuration, with the paper's via timing."""
    return Case(
        robot_only=config == "robot_only",
        regenerative=regenerative,
        via_timing="paper",
        table_formula=table_formula,
        position_limits=position_limits,
    )


def run_sweep(preset: str, config: str, regenerative: bool, rng: SweepRange, solver: str = "snopt") -> SweepResult:
    """The sweep of one configuration (a unit of work for a process pool)."""
    ev = Evaluator(Cell(load_config(preset)), case_of(config, regenerative))
    return sweep(ev, rng.t_from, rng.t_to, rng.step, solver, progress=False)


def free_optimum(ev: Evaluator, swept: SweepResult | None, rng: SweepRange, solver: str = "snopt") -> SolveRecord:
    """The energy-optimal cycle time in [t_to, t_from], started from the sweep's best points."""
    if swept is None or swept.best() is None:
        return optimize(ev, cycle_time_range=(rng.t_to, rng.t_from), solver=solver)
    feasible = swept.feasible
    k = int(np.argmin([r.evaluation.energy_total_J for _, r in feasible]))
    starts = {
        f"sweep T = {feasible[i][0]:g} s": feasible[i][1].x for i in range(max(0, k - 1), min(len(feasible), k + 2))
    }
    return optimize(ev, cycle_time_range=(rng.t_to, rng.t_from), solver=solver, starts=starts)


def optimum_json(record: SolveRecord, preset: str) -> dict:
    """The optimize JSON: the record, its exact evaluation, and the preset it came from."""
    return {"preset": str(preset), **record.to_json_dict()}


@dc.dataclass(frozen=True)
class CaseResult:
    """The outcome of one case: its sweeps and optima per configuration, and where they were written."""

    preset: str
    case: str
    sweeps: dict[str, SweepResult]
    optima: dict[str, SolveRecord]
    out_dir: Path
    within_limits: dict[str, SolveRecord]  # the optima with the URDF's position limits (beyond the paper)


def finish_case(
    preset: str, case: str, sweeps: dict[str, SweepResult], out_dir: Path, rng: SweepRange, animate: bool = True
) -> CaseResult:
    """Free-cycle-time optima from the sweeps, then every file of the case (a unit of work)."""
    from drake_cell import figures

    regenerative = CASES[case]
    cell = Cell(load_config(preset))
    evs = {c: Evaluator(cell, case_of(c, regenerative)) for c in CONFIGS}
    optima = {c: free_optimum(evs[c], sweeps[c], rng) for c in CONFIGS}
    within = {
        c: free_optimum(Evaluator(cell, case_of(c, regenerative, position_limits=True)), sweeps[c], rng)
        for c in CONFIGS
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    write_sweep_csv({c: sweeps[c] for c in CONFIGS}, out_dir / "sweep.csv")
    for c in CONFIGS:
        write_json(out_dir / f"optimum_{c}.json", optimum_json(optima[c], preset))
        write_json(out_dir / f"optimum_{c}_position_limits.json", optimum_json(within[c], preset))
    pairs = {c: (evs[c], optima[c]) for c in CONFIGS if optima[c].success}
    label = f"{Path(preset).stem}, {'regenerative' if regenerative else 'non-regenerative'} drives"
    figures.plot_energy_vs_cycle_time(
        sweeps, out_dir / "energy_vs_cycle_time.png", f"Energy against T ({label})", optima
    )
    figures.plot_joint_profiles(pairs, "speed", out_dir / "joint_speed.png", f"Joint speed at the optima ({label})")
    figures.plot_joint_profiles(
        pairs, "acceleration", out_dir / "joint_acceleration.png", f"Joint acceleration at the optima ({label})"
    )
    figures.plot_path(pairs, out_dir / "path.png", f"End-effector path, workpiece frame ({label})")
    figures.plot_motor_power(pairs, out_dir / "motor_power.png", f"Motor power at the optima ({label})", regenerative)
    if animate and len(pairs) == 2:
        from drake_cell.animate import export_animation

        export_animation(
            [optimum_json(optima[c], preset) for c in CONFIGS],
            out_dir / "animation.html",
            ["robot alone", "redundant cell"],
        )
    return CaseResult(preset, case, sweeps, optima, out_dir, within)


def run_case(
    preset: str, case: str, out_root: Path, rng: SweepRange = SweepRange(), animate: bool = True
) -> CaseResult:
    """One case, sequentially: both sweeps, both optima, all files, in <out_root>/<preset>/<case>/."""
    regenerative = CASES[case]
    sweeps = {c: run_sweep(preset, c, regenerative, rng) for c in CONFIGS}
    return finish_case(preset, case, sweeps, Path(out_root) / Path(preset).stem / case, rng, animate)

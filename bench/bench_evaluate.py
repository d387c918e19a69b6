"""Evaluations per second of one full evaluation (robot and table energy of one timing, redundant cell,
regenerative drives, at the default quadrature): the paper's SCARA task, and the 6-axis arm on the rail
(irb120_rail) as evaluate_per_s_6axis.

Baseline, in the same run: a plain loop of the plant's CalcInverseDynamics over the
same samples (what the energy integral would cost without the compiled dynamics).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from pydrake.multibody.tree import MultibodyForces

from drake_cell import Case, Cell, Timing
from drake_cell.cell.case_model import CaseModel
from drake_cell.cell.presets import MODELS_DIR
from drake_cell.pipeline.energy import cell_energy, velocity_pieces
from drake_cell.pipeline.motion import fit_motion, samples_at

PRESET = MODELS_DIR / "paper_literal.yaml"
PRESET_6AXIS = MODELS_DIR / "irb120_rail.yaml"  # a 6-axis arm on the rail, the same evaluation


def _rate(fn, min_time: float = 1.0) -> float:
    n, start = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - start) < min_time or n < 3:
        fn()
        n += 1
    return n / elapsed


def rates(preset: str | Path) -> tuple[float, float, int]:
    """Evaluations per second of one preset (redundant cell, regenerative, equal segments of 0.6 s, t_a = T/3),
    of the baseline over the same samples, and the number of samples."""
    cell = Cell.from_yaml(preset)
    model = CaseModel.build(cell, Case(via_timing="paper"))  # compiles the dynamics
    x = model.vector(Timing((0.6,) * (model.num_via - 1)))

    def energy():
        return cell_energy(model, fit_motion(model, x)).total

    motion = fit_motion(model, x)
    _, (seg, s, _) = velocity_pieces(model, motion.spline)  # the points the energy integral samples
    sm = samples_at(model, motion, seg, s)
    plant, context = cell.plant, cell.plant.CreateDefaultContext()
    forces = MultibodyForces(plant)
    nq = plant.num_positions()
    idx = cell.robot_q_index

    def baseline():
        for k in range(sm.q.shape[-1]):
            q, v, a = (np.zeros(nq) for _ in range(3))
            q[idx], v[idx], a[idx] = sm.q[0][:, k], sm.q[1][:, k], sm.q[2][:, k]
            plant.SetPositions(context, q)  # pyright: ignore[reportArgumentType] (pydrake's stubs: a shape)
            plant.SetVelocities(context, v)  # pyright: ignore[reportArgumentType]
            plant.CalcForceElementsContribution(context, forces)
            plant.CalcInverseDynamics(context, a, forces)  # pyright: ignore[reportArgumentType]

    return _rate(energy), _rate(baseline), int(sm.q.shape[-1])


def run() -> dict:
    ours, base, samples = rates(PRESET)
    ours6, base6, samples6 = rates(PRESET_6AXIS)
    return {
        "evaluate_per_s": ours,
        "evaluate_baseline_per_s": base,
        "evaluate_speedup": ours / base,
        "evaluate_samples": samples,
        "evaluate_per_s_6axis": ours6,
        "evaluate_baseline_per_s_6axis": base6,
        "evaluate_speedup_6axis": ours6 / base6,
        "evaluate_samples_6axis": samples6,
    }

"""Evaluations per second of one full evaluation (robot and table energy of one timing, paper task,
redundant cell, regenerative drives, at the default quadrature).

Baseline, in the same run: a plain loop of the plant's CalcInverseDynamics over the
same samples (what the energy integral would cost without the compiled dynamics).
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.multibody.tree import MultibodyForces

from drake_cell import Case, Cell, Timing
from drake_cell.energy import cell_energy, velocity_pieces
from drake_cell.model import CaseModel
from drake_cell.motion import fit_motion, samples_at
from drake_cell.presets import MODELS_DIR

PRESET = MODELS_DIR / "paper_literal.yaml"


def _rate(fn, min_time: float = 1.0) -> float:
    n, start = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - start) < min_time or n < 3:
        fn()
        n += 1
    return n / elapsed


def run() -> dict:
    cell = Cell.from_yaml(PRESET)
    model = CaseModel.build(cell, Case())  # compiles the dynamics
    x = model.vector(Timing((0.6,) * 5))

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
            plant.SetPositions(context, q)
            plant.SetVelocities(context, v)
            plant.CalcForceElementsContribution(context, forces)
            plant.CalcInverseDynamics(context, a, forces)

    ours = _rate(energy)
    base = _rate(baseline)
    return {
        "evaluate_per_s": ours,
        "evaluate_baseline_per_s": base,
        "evaluate_speedup": ours / base,
        "evaluate_samples": int(sm.q.shape[-1]),
    }

"""Evaluations per second of one full evaluation (robot and table energy of one timing, paper task,
redundant cell, regenerative drives, at the default quadrature).

Baseline, in the same run: a plain loop of the plant's CalcInverseDynamics over the
same samples (what the energy integral would cost without the compiled dynamics).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from pydrake.multibody.tree import MultibodyForces

from drake_cell.cell import Cell
from drake_cell.config import load_config
from drake_cell.evaluate import Case, Evaluator

PRESET = Path(__file__).resolve().parent.parent / "models" / "paper_literal.yaml"


def _rate(fn, min_time: float = 1.0) -> float:
    n, start = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - start) < min_time or n < 3:
        fn()
        n += 1
    return n / elapsed


def run() -> dict:
    cell = Cell(load_config(PRESET))
    ev = Evaluator(cell, Case())
    x = ev.check_timing(np.full(5, 0.6))
    ev.energy(x)  # warm up (compiles the dynamics)
    _, (seg, s, _) = ev.velocity_pieces(ev.spline(x))  # the points the energy integral samples
    sm = ev.samples_at(x, seg, s)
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

    ours = _rate(lambda: ev.energy(x))
    base = _rate(baseline)
    return {
        "evaluate_per_s": ours,
        "evaluate_baseline_per_s": base,
        "evaluate_speedup": ours / base,
        "evaluate_samples": int(sm.q.shape[-1]),
    }

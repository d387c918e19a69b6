"""The timing program's functions at a decision vector x: the cost E with its gradient, and the constraint
values g with the Jacobian of the program's rows, computed once per x.

g holds the limit rows (optimization.limit_rows), then the free form's via-point errors (equalities), then the
kept tangencies' excess (optimization.tangencies). The peaks of the program's rows are sampled with the energy,
with its gradients, on the solver's grid (pipeline.peaks); with rows left out by the screen, only the program's
peaks are found, on their own segments.
"""

from __future__ import annotations

import numpy as np

from drake_cell.cell.case_model import CaseModel
from drake_cell.optimization.limit_rows import LimitRows
from drake_cell.optimization.tangencies import TANGENCY_WATCH_EVERY, KeptTangencies, TangencyWatch
from drake_cell.pipeline import freeform
from drake_cell.pipeline.energy import cell_energy
from drake_cell.pipeline.motion import fit_motion
from drake_cell.pipeline.peaks import peak_nodes
from drake_cell.pipeline.ranges import position_excess, via_position_excess

REFINED_FROM = 0.5  # a peak below this fraction of its bound on the solver's grid is not refined: it does not bind


class ProgramFunctions:
    """The functions of one case model's program, with its limit rows and kept tangencies; the last x's kept."""

    def __init__(self, model: CaseModel, limits: LimitRows, tangencies: KeptTangencies):
        self.model = model
        self.limits, self.tangencies = limits, tangencies
        self.free_form = model.control_points is not None
        self.grid = np.concatenate([[0.0], model.solver_nodes, [1.0]])  # the peaks' grid: nodes and segment ends
        self.refine_floor = REFINED_FROM * model.limits.stacked()
        self.num_evaluations = 0
        self.watch: TangencyWatch | None = None  # in a watched free-form run
        self._cache: tuple[bytes, tuple] | None = None

    def forget(self) -> None:
        """Drops the kept functions (the program's rows changed)."""
        self._cache = None

    def at(self, x: np.ndarray) -> tuple:
        """compute(x) with gradients, kept for the next call at the same x (the solver asks for the cost and the
        constraints separately); in a watched run, every TANGENCY_WATCH_EVERY evaluations, the watch's check."""
        key = x.tobytes()
        if self._cache is not None and self._cache[0] == key:
            return self._cache[1]
        self.num_evaluations += 1
        self._cache = (key, self.compute(x, gradient=True))
        if self.watch is not None and self.num_evaluations % TANGENCY_WATCH_EVERY == 0:
            self.watch.check(x, self.tangencies.find(x))
        return self._cache[1]

    def values(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """Cost E (J) and every constraint value g at x, without any gradient (for finite differences)."""
        cost, _, g, _ = self.compute(x, gradient=False)
        return cost, g

    def compute(self, x: np.ndarray, gradient: bool) -> tuple:
        """(E, dE/dx, g, the Jacobian of the program's rows of g) at x; without ``gradient``, the gradients are
        None and g holds every row. g: the limit rows (LimitRows), then the free form's via-point errors, then
        the kept tangencies' excess."""
        model = self.model
        motion = fit_motion(model, x, gradient=gradient, clamp=True)
        # The peaks of the program's rows are sampled with the energy (with its gradients). With gradients and
        # rows left out (screened at the start), only the program's peaks are found, on their own segments: the
        # rows left out are NaN, and have no Jacobian rows (the solver never reads them).
        rows, n_peaks = self.limits.peak_rows, self.limits.n_peaks
        screened = gradient and rows.size < n_peaks
        read = peak_nodes(model, motion, self.grid, self.refine_floor, rows if screened else None)
        energy = cell_energy(model, motion, read.points())
        peak, d_peak = read.peaks(energy.extra)
        scale = self.limits.peak_scale[read.index]
        g_peak = np.abs(peak) / scale
        dg_peak = None if d_peak is None else np.sign(peak)[None] * d_peak / scale
        if screened:  # every peak's row, NaN where left out
            every = np.full(n_peaks, np.nan)
            every[read.index] = g_peak
            g_peak = every
        parts = [(g_peak, dg_peak)]
        nv = model.num_vars
        if model.plan.targets_move:
            r, dr = model.plan.reach_excess(x[:nv], gradient)
            parts.append((r, None if dr is None else np.pad(dr, ((0, len(x) - nv), (0, 0)))))
            v, dv = via_position_excess(model, x[:nv], gradient)
            parts.append((v.ravel(), None if dv is None else np.pad(dv.reshape(nv, -1), ((0, len(x) - nv), (0, 0)))))
        if model.case.position_limits:
            p, dp = position_excess(model, motion)
            parts.append((p.ravel(), None if dp is None else dp.reshape(len(x), -1)))
        if self.free_form:  # the via-points, equalities
            e, de = freeform.via_errors(model, x, gradient, clamp=True)
            parts.append((e.ravel(), None if de is None else de.reshape(len(x), -1)))
        if self.tangencies.kept is not None:
            parts.append(self.tangencies.excess(motion))
        g = np.concatenate([v for v, _ in parts])
        if not gradient:
            return energy.total, None, g, None
        return energy.total, energy.d_total, g, np.concatenate([d.T for _, d in parts])  # pyright: ignore[reportOptionalMemberAccess]  # each d is set here

"""Peaks of the bounded quantities in each segment: on a grid of nodes, then refined between them.

The bounded quantities (Eq. 22) are |speed|, |acceleration|, |jerk| of every
joint and |motor torque|, |motor power| of every motor. The largest grid value of
each quantity, joint and segment is refined three times to the vertex of the
parabola through its neighbours, the last time 1/4096 of a segment apart, and
rounded to a fine lattice (peak_nodes), and evaluated there exactly; where the grid
node is higher (a peak at a segment end) the node is kept (PeakNodes.peaks). The
gradient is taken at the chosen node, which is held fixed as x varies: the peak's
gradient is exact, and the peak is smooth to 1e-6 of its gradient. The optimiser
samples the nodes in the same pass as the energy.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from drake_cell.model import CaseModel
from drake_cell.motion import Motion, every_segment, samples_at
from drake_cell.quadrature import parabola_vertex
from drake_cell.samples import Samples

QUANTITIES = ("joint speed", "joint acceleration", "joint jerk", "motor torque", "motor power")
NQ = len(QUANTITIES)
STEP = 1 / 4096  # the last refinement: the parabola through the refined vertex -+ STEP (of a segment)
LATTICE = 2**20  # refined nodes are multiples of 1 / LATTICE of a segment


def quantities(sm: Samples) -> tuple[np.ndarray, np.ndarray | None]:
    """(5, nj, n) speed, acceleration, jerk, motor torque, motor power; and (nvar, 5, nj, n) if sampled so."""
    f = np.stack([sm.q[1], sm.q[2], sm.q[3], sm.motor.torque, sm.motor.power])
    if sm.d_q is None:
        return f, None
    return f, np.stack([sm.d_q[1], sm.d_q[2], sm.d_q[3], sm.motor.d_torque, sm.motor.d_power], axis=1)


def _own(f: np.ndarray, nseg: int, per: int) -> np.ndarray:
    """From samples (5, nj, nseg * 5 nj * per, ...) at the nodes of every (quantity, joint), pick each one's own."""
    nj = f.shape[1]
    f = f.reshape(NQ, nj, nseg, NQ * nj, per, *f.shape[3:])
    m = (nj * np.arange(NQ)[:, None] + np.arange(nj)[None, :])[:, :, None]
    return f[np.arange(NQ)[:, None, None], np.arange(nj)[None, :, None], np.arange(nseg)[None, None, :], m]


@dc.dataclass(frozen=True)
class PeakNodes:
    """Where each peak (quantity, joint, segment) is read: its refined node and its largest grid node."""

    refined: np.ndarray  # (5, nj, nseg) normalised times, on the lattice (or grid nodes)
    on_grid: np.ndarray  # (5, nj, nseg) normalised times of the largest grid value

    def nodes(self) -> np.ndarray:
        """Both nodes of every (quantity, joint) in each segment, (nseg, 5 * nj * 2): sample these."""
        _, nj, nseg = self.refined.shape
        both = np.stack([self.refined, self.on_grid], -1)  # (5, nj, nseg, 2)
        return both.reshape(NQ * nj, nseg, 2).transpose(1, 0, 2).reshape(nseg, -1)

    def peaks(self, sm: Samples) -> tuple[np.ndarray, np.ndarray | None]:
        """Signed value at the peak of |f| (5, nj, nseg), and its gradient if sampled so, from samples at nodes().

        Where the grid node is higher than the refined one (a peak at a segment end), it is kept.
        """
        nseg = self.refined.shape[-1]
        f, df = quantities(sm)
        own = _own(f, nseg, 2)  # (5, nj, nseg, 2): refined, grid
        use_grid = np.abs(own[..., 1]) > np.abs(own[..., 0])
        peak = np.where(use_grid, own[..., 1], own[..., 0])
        if df is None:
            return peak, None
        d_own = np.moveaxis(_own(np.moveaxis(df, 0, -1), nseg, 2), -1, 0)  # (nvar, 5, nj, nseg, 2)
        return peak, np.where(use_grid[None], d_own[..., 1], d_own[..., 0])


def _abs_at(model: CaseModel, motion: Motion, which: tuple[np.ndarray, ...], s: np.ndarray) -> np.ndarray:
    """|f| of the peaks ``which`` = (quantity, joint, segment) index arrays (m,) at their normalised times s (m, 3)."""
    q, j, seg = (np.repeat(i, s.shape[1]) for i in which)
    f, _ = quantities(samples_at(model, motion.without_gradient(), seg, s.ravel()))
    return np.abs(f[q, j, np.arange(q.size)]).reshape(s.shape)


def peak_nodes(
    model: CaseModel, motion: Motion, grid: np.ndarray, grid_samples: Samples, floor: np.ndarray | None = None
) -> PeakNodes:
    """The nodes of the peaks from samples on a grid of every segment: refined three times between grid nodes,
    rounded to the lattice. With ``floor`` (5, 3), only the peaks whose grid value reaches it are refined (the
    others keep their grid node)."""
    nseg = motion.num_segments
    g_grid, _ = quantities(grid_samples)
    nj = g_grid.shape[1]
    a_grid = np.abs(g_grid).reshape(NQ, nj, nseg, len(grid))
    k_max = np.argmax(a_grid, axis=-1)
    refined = grid[k_max]
    top = np.take_along_axis(a_grid, k_max[..., None], -1)[..., 0]
    which = np.nonzero(top >= (0.0 if floor is None else floor[:, :, None]))
    if which[0].size == 0:
        return PeakNodes(refined=refined, on_grid=grid[k_max])
    k = np.clip(k_max[which], 1, len(grid) - 2)
    a = a_grid[which]  # (m, grid)
    y = [np.take_along_axis(a, (k + o)[:, None], -1)[:, 0] for o in (-1, 0, 1)]
    s1 = parabola_vertex(grid[k - 1], grid[k], grid[k + 1], *y)
    # Second pass: the parabola through s1 -+ a quarter of the local grid spacing.
    delta = 0.25 * np.diff(grid)[k - 1]
    s3 = np.stack([np.clip(s1 - delta, 0, 1), s1, np.clip(s1 + delta, 0, 1)], -1)  # (m, 3)
    f3 = _abs_at(model, motion, which, s3)
    # Third pass: the parabola through the vertex -+ STEP. Its vertex is within 1e-6 of STEP of the peak,
    # where the second pass's was a STEP off a quarter of the time: rounded to a lattice of STEP, the peak
    # jumped by 4e-7 as x moved, and its gradient by 3e-4 (on which SNOPT stalled, 1e-6 past a bound).
    s2 = parabola_vertex(*s3.T, *f3.T)
    s_3 = np.clip(s2[:, None] + np.array([-STEP, 0.0, STEP]), 0, 1)
    s_top = parabola_vertex(*s_3.T, *_abs_at(model, motion, which, s_3).T, highest=True)  # at a jump: the highest
    # Snapped to a fixed lattice, the node is piecewise constant in x: the gradient at the node is the
    # exact gradient of the function the solver sees, at a cost below 1e-12 of the peak.
    refined[which] = np.round(s_top * LATTICE) / LATTICE
    return PeakNodes(refined=refined, on_grid=grid[k_max])


def segment_peaks(model: CaseModel, motion: Motion, grid: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """Signed value at the peak of |f| of each quantity, joint and segment (5, nj, nseg), and its gradient
    if the motion has them."""
    nseg = motion.num_segments
    where = peak_nodes(model, motion, grid, samples_at(model, motion.without_gradient(), *every_segment(nseg, grid)))
    return where.peaks(samples_at(model, motion, *every_segment(nseg, where.nodes())))

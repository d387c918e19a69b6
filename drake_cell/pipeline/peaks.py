"""Peaks of the bounded quantities in each segment: on a grid of nodes, then refined between them.

The bounded quantities (Eq. 22) are |speed|, |acceleration|, |jerk| of every
joint and |motor torque|, |motor power| of every motor. The largest grid value of
each quantity, joint and segment is refined twice to the vertex of the parabola
through its neighbours (peak_nodes); the peak is the top of the parabola through
the exact values at the vertex and 1/4096 of a segment either side (PeakNodes.peaks),
or the grid node where that is higher (a peak at a segment end). The points are
held fixed (on a fine lattice) as x varies: the peak's gradient is exact, and the
peak is smooth in x. The optimiser samples the points in the same pass as the energy.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from drake_cell.cell.case_model import CaseModel
from drake_cell.numerics.quadrature import parabola_vertex
from drake_cell.numerics.samples import Samples, dense
from drake_cell.pipeline.motion import Motion, every_segment, samples_at

QUANTITIES = ("joint speed", "joint acceleration", "joint jerk", "motor torque", "motor power")
NQ = len(QUANTITIES)
STEP = 1 / 4096  # the peak: the top of the parabola through the refined vertex -+ STEP (of a segment)
LATTICE = 2**20  # refined points are multiples of 1 / LATTICE of a segment


def quantities(sm: Samples) -> tuple[np.ndarray, np.ndarray | None]:
    """(5, nj, n) speed, acceleration, jerk, motor torque, motor power; and (nvar, 5, nj, n) if sampled so."""
    f = np.stack([sm.q[1], sm.q[2], sm.q[3], sm.motor.torque, sm.motor.power])
    if sm.d_q is None:
        return f, None
    assert sm.motor.d_torque is not None and sm.motor.d_power is not None  # sampled with gradients
    return f, np.stack([sm.d_q[1], sm.d_q[2], sm.d_q[3], sm.motor.d_torque, sm.motor.d_power], axis=1)


@dc.dataclass(frozen=True)
class PeakNodes:
    """Where each peak (quantity, joint, segment) is read: its largest grid node, and for each refined peak three
    points STEP apart about its refined vertex (the peak is then the top of the parabola through them). All the
    peaks, or some of them (peak_nodes)."""

    shape: tuple[int, int, int]  # (5, nj, nseg): every peak
    index: np.ndarray  # (p,) the peaks read, flat indices into shape, ascending
    on_grid: np.ndarray  # (p,) normalised time of each one's largest grid value
    refined: np.ndarray  # (m,) positions in index of the refined peaks
    near: np.ndarray  # (m, 3) normalised times STEP apart, on the lattice

    def points(self) -> tuple[np.ndarray, np.ndarray]:
        """The points (segment, s) to sample: every peak's grid node, then the three of each refined peak."""
        seg = np.unravel_index(self.index, self.shape)[2]
        return np.concatenate([seg, np.repeat(seg[self.refined], 3)]), np.concatenate([self.on_grid, self.near.ravel()])

    def peaks(self, sm: Samples) -> tuple[np.ndarray, np.ndarray | None]:
        """Signed value at the peak of |f| (p,) of each peak read, and its gradient (nvar, p) if sampled so, from
        samples at points().

        Where the grid node is higher than the refined top (a peak at a segment end), it is kept.
        """
        if self.index.size == 0:  # every peak screened out (TimingProblem's rows)
            return np.zeros(0), None if sm.d_q is None else np.zeros((sm.num_vars, 0))
        f, df = quantities(sm)
        q, j, _ = np.unravel_index(self.index, self.shape)
        k = np.arange(self.index.size)
        peak = f[q, j, k]
        d_peak = None if df is None else df[:, q, j, k]
        r = self.refined
        cols = (k.size + np.arange(3 * r.size)).reshape(-1, 3)  # each refined peak's three samples
        y = f[q[r, None], j[r, None], cols]
        top, weight = _parabola_top(np.abs(y))
        higher = top > np.abs(peak[r])
        r, y, top, weight, cols = (v[higher] for v in (r, y, top, weight, cols))
        side = np.sign(y[:, 1])
        peak[r] = side * top
        if d_peak is not None:  # d|y_i| = sign(y_i) dy_i
            assert df is not None  # d_peak is read from it
            d_peak[:, r] = side * np.einsum("mi,vmi->vm", weight * np.sign(y), df[:, q[r, None], j[r, None], cols])
        if d_peak is not None and sm.slots is not None:  # slots per point: the first p are the peaks' grid nodes
            d_peak = dense(d_peak, sm.slots.at(k))
        return peak, d_peak


def _parabola_top(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The top of the parabola through three equally spaced values (m, 3) where it lies between the outer two, else
    the highest of them; and its derivative with respect to each of the three values (m, 3)."""
    a0, a1, a2 = a.T
    u, d = a0 - a2, 2 * a1 - a0 - a2
    inside = (d > 0) & (np.abs(u) <= 2 * d)
    d = np.where(inside, d, 1.0)
    r, r2 = u / (4 * d), u * u / (8 * d * d)
    highest = np.argmax(a, axis=1)
    top = np.where(inside, a1 + u * r / 2, a[np.arange(len(a)), highest])
    weight = np.where(inside[:, None], np.stack([r + r2, 1 - 2 * r2, r2 - r], axis=1), np.eye(3)[highest])
    return top, weight


def _abs_at(model: CaseModel, motion: Motion, which: tuple[np.ndarray, ...], s: np.ndarray) -> np.ndarray:
    """|f| of the peaks ``which`` = (quantity, joint, segment) index arrays (m,) at their normalised times s (m, 3)."""
    q, j, seg = (np.repeat(i, s.shape[1]) for i in which)
    f, _ = quantities(samples_at(model, motion.without_gradient(), seg, s.ravel()))
    return np.abs(f[q, j, np.arange(q.size)]).reshape(s.shape)


def peak_nodes(
    model: CaseModel,
    motion: Motion,
    grid: np.ndarray,
    floor: np.ndarray | None = None,
    peaks: np.ndarray | None = None,
) -> PeakNodes:
    """The nodes of every peak, or of the peaks ``peaks`` (flat indices into (5, nj, nseg), ascending), from samples on
    a grid of their segments: refined twice between grid nodes, then the three points STEP apart about the vertex.
    With ``floor`` (5, nj), only the peaks whose grid value reaches it are refined (the others are read at their grid
    node)."""
    shape = (NQ, model.num_joints, motion.num_segments)
    index = np.arange(np.prod(shape)) if peaks is None else peaks
    if index.size == 0:
        return PeakNodes(shape, index, np.zeros(0), index, np.zeros((0, 3)))
    q, j, seg = np.unravel_index(index, shape)
    segments = np.unique(seg)
    g_grid, _ = quantities(samples_at(model, motion.without_gradient(), *every_segment(segments, grid)))
    a = np.abs(g_grid).reshape(NQ, shape[1], len(segments), len(grid))[q, j, np.searchsorted(segments, seg)]
    k_max = np.argmax(a, axis=1)  # (p,) each peak's largest grid node
    top = a[np.arange(index.size), k_max]
    refined = np.flatnonzero(top >= (0.0 if floor is None else floor[q, j]))  # positions in index
    if refined.size == 0:
        return PeakNodes(shape, index, grid[k_max], refined, np.zeros((0, 3)))
    k = np.clip(k_max[refined], 1, len(grid) - 2)
    y = [a[refined, k + o] for o in (-1, 0, 1)]
    s1 = parabola_vertex(grid[k - 1], grid[k], grid[k + 1], *y)
    # Second pass: the parabola through s1 -+ a quarter of the local grid spacing. Its vertex is within a
    # STEP or so of the peak (rounded to a lattice of STEP, one step off a quarter of the time: the peak then
    # jumped by 4e-7 as x moved, on which SNOPT stalled 1e-6 past a bound). The top of the parabola through
    # it -+ STEP is within 1e-11 of a smooth peak, and smooth in x.
    delta = 0.25 * np.diff(grid)[k - 1]
    s3 = np.stack([np.clip(s1 - delta, 0, 1), s1, np.clip(s1 + delta, 0, 1)], -1)  # (m, 3)
    s2 = parabola_vertex(*s3.T, *_abs_at(model, motion, (q[refined], j[refined], seg[refined]), s3).T)
    # Snapped to a fixed lattice, the points are piecewise constant in x: the gradient of the top is the
    # exact gradient of the function the solver sees.
    centre = np.clip(np.round(s2 * LATTICE) / LATTICE, STEP, 1 - STEP)
    return PeakNodes(shape, index, grid[k_max], refined, centre[:, None] + np.array([-STEP, 0.0, STEP]))


def segment_peaks(model: CaseModel, motion: Motion, grid: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """Signed value at the peak of |f| of each quantity, joint and segment (5, nj, nseg), and its gradient
    if the motion has them."""
    where = peak_nodes(model, motion, grid)
    peak, d_peak = where.peaks(samples_at(model, motion, *where.points()))
    return peak.reshape(where.shape), None if d_peak is None else d_peak.reshape(-1, *where.shape)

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

from drake_cell.model import CaseModel
from drake_cell.motion import Motion, every_segment, samples_at
from drake_cell.quadrature import parabola_vertex
from drake_cell.samples import Samples, dense

QUANTITIES = ("joint speed", "joint acceleration", "joint jerk", "motor torque", "motor power")
NQ = len(QUANTITIES)
STEP = 1 / 4096  # the peak: the top of the parabola through the refined vertex -+ STEP (of a segment)
LATTICE = 2**20  # refined points are multiples of 1 / LATTICE of a segment


def quantities(sm: Samples) -> tuple[np.ndarray, np.ndarray | None]:
    """(5, nj, n) speed, acceleration, jerk, motor torque, motor power; and (nvar, 5, nj, n) if sampled so."""
    f = np.stack([sm.q[1], sm.q[2], sm.q[3], sm.motor.torque, sm.motor.power])
    if sm.d_q is None:
        return f, None
    return f, np.stack([sm.d_q[1], sm.d_q[2], sm.d_q[3], sm.motor.d_torque, sm.motor.d_power], axis=1)


@dc.dataclass(frozen=True)
class PeakNodes:
    """Where each peak (quantity, joint, segment) is read: its largest grid node, and for each refined peak three
    points STEP apart about its refined vertex (the peak is then the top of the parabola through them)."""

    on_grid: np.ndarray  # (5, nj, nseg) normalised times of the largest grid value
    which: tuple[np.ndarray, np.ndarray, np.ndarray]  # (m,) quantity, joint and segment of each refined peak
    near: np.ndarray  # (m, 3) normalised times STEP apart, on the lattice

    def points(self) -> tuple[np.ndarray, np.ndarray]:
        """The points (segment, s) to sample: every peak's grid node, then the three of each refined peak."""
        nseg = self.on_grid.shape[-1]
        seg = np.broadcast_to(np.arange(nseg), self.on_grid.shape).ravel()
        return np.concatenate([seg, np.repeat(self.which[2], 3)]), np.concatenate(
            [self.on_grid.ravel(), self.near.ravel()]
        )

    def peaks(self, sm: Samples) -> tuple[np.ndarray, np.ndarray | None]:
        """Signed value at the peak of |f| (5, nj, nseg), and its gradient if sampled so, from samples at points().

        Where the grid node is higher than the refined top (a peak at a segment end), it is kept.
        """
        shape = self.on_grid.shape
        f, df = quantities(sm)
        q, j, _ = (i.ravel() for i in np.indices(shape))
        k = np.arange(q.size)
        peak = f[q, j, k].reshape(shape)
        d_peak = None if df is None else df[:, q, j, k].reshape(-1, *shape)
        q, j, sg = self.which
        cols = (k.size + np.arange(3 * q.size)).reshape(-1, 3)  # each refined peak's three samples
        y = f[q[:, None], j[:, None], cols]
        top, weight = _parabola_top(np.abs(y))
        higher = top > np.abs(peak[q, j, sg])
        q, j, sg, y, top, weight, cols = (v[higher] for v in (q, j, sg, y, top, weight, cols))
        side = np.sign(y[:, 1])
        peak[q, j, sg] = side * top
        if d_peak is not None:  # d|y_i| = sign(y_i) dy_i
            d_peak[:, q, j, sg] = side * np.einsum(
                "mi,vmi->vm", weight * np.sign(y), df[:, q[:, None], j[:, None], cols]
            )
        if d_peak is not None and sm.slots is not None:  # slots per segment: the first grid nodes are segments 0, 1, ..
            d_peak = dense(d_peak, sm.slots.at(np.arange(shape[-1])))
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
    model: CaseModel, motion: Motion, grid: np.ndarray, grid_samples: Samples, floor: np.ndarray | None = None
) -> PeakNodes:
    """The nodes of the peaks from samples on a grid of every segment: refined twice between grid nodes, then the
    three points STEP apart about the vertex. With ``floor`` (5, nj), only the peaks whose grid value reaches it are
    refined (the others are read at their grid node)."""
    nseg = motion.num_segments
    g_grid, _ = quantities(grid_samples)
    a_grid = np.abs(g_grid).reshape(NQ, g_grid.shape[1], nseg, len(grid))
    k_max = np.argmax(a_grid, axis=-1)
    top = np.take_along_axis(a_grid, k_max[..., None], -1)[..., 0]
    which = np.nonzero(top >= (0.0 if floor is None else floor[:, :, None]))
    if which[0].size == 0:
        return PeakNodes(on_grid=grid[k_max], which=which, near=np.zeros((0, 3)))
    k = np.clip(k_max[which], 1, len(grid) - 2)
    a = a_grid[which]  # (m, grid)
    y = [np.take_along_axis(a, (k + o)[:, None], -1)[:, 0] for o in (-1, 0, 1)]
    s1 = parabola_vertex(grid[k - 1], grid[k], grid[k + 1], *y)
    # Second pass: the parabola through s1 -+ a quarter of the local grid spacing. Its vertex is within a
    # STEP or so of the peak (rounded to a lattice of STEP, one step off a quarter of the time: the peak then
    # jumped by 4e-7 as x moved, on which SNOPT stalled 1e-6 past a bound). The top of the parabola through
    # it -+ STEP is within 1e-11 of a smooth peak, and smooth in x.
    delta = 0.25 * np.diff(grid)[k - 1]
    s3 = np.stack([np.clip(s1 - delta, 0, 1), s1, np.clip(s1 + delta, 0, 1)], -1)  # (m, 3)
    s2 = parabola_vertex(*s3.T, *_abs_at(model, motion, which, s3).T)
    # Snapped to a fixed lattice, the points are piecewise constant in x: the gradient of the top is the
    # exact gradient of the function the solver sees.
    centre = np.clip(np.round(s2 * LATTICE) / LATTICE, STEP, 1 - STEP)
    return PeakNodes(on_grid=grid[k_max], which=which, near=centre[:, None] + np.array([-STEP, 0.0, STEP]))


def segment_peaks(model: CaseModel, motion: Motion, grid: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """Signed value at the peak of |f| of each quantity, joint and segment (5, nj, nseg), and its gradient
    if the motion has them."""
    nseg = motion.num_segments
    where = peak_nodes(model, motion, grid, samples_at(model, motion.without_gradient(), *every_segment(nseg, grid)))
    return where.peaks(samples_at(model, motion, *where.points()))

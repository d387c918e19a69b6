"""Peaks of the bounded quantities in each segment: on a grid of nodes, then refined between them.

The bounded quantities (Eq. 22) are |speed|, |acceleration|, |jerk| of every
joint and |motor torque|, |motor power| of every motor. The largest grid value of
each quantity, joint and segment is refined twice to the vertex of the parabola
through its neighbours and evaluated there exactly; where a grid node is higher
(a peak at a segment end) the node is kept. The gradient is taken at the chosen
node, which is held fixed (on a fine lattice) as x varies.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from drake_cell.quadrature import parabola_vertex

if TYPE_CHECKING:
    from drake_cell.evaluate import Evaluator, Samples

QUANTITIES = ("joint speed", "joint acceleration", "joint jerk", "motor torque", "motor power")
NQ = len(QUANTITIES)
LATTICE = 4096  # refined nodes are multiples of 1 / LATTICE of a segment


def quantities(sm: Samples) -> tuple[np.ndarray, np.ndarray | None]:
    """(5, 3, n) speed, acceleration, jerk, motor torque, motor power; and (nvar, 5, 3, n) if sampled so."""
    f = np.stack([sm.q[1], sm.q[2], sm.q[3], sm.motor.torque, sm.motor.power])
    if sm.d_q is None:
        return f, None
    return f, np.stack([sm.d_q[1], sm.d_q[2], sm.d_q[3], sm.motor.d_torque, sm.motor.d_power], axis=1)


def _own(f: np.ndarray, nseg: int, per: int) -> np.ndarray:
    """From samples (5, 3, nseg * 15 * per, ...) at the nodes of every (quantity, joint), pick each one's own."""
    f = f.reshape(NQ, 3, nseg, NQ * 3, per, *f.shape[3:])
    m = (3 * np.arange(NQ)[:, None] + np.arange(3)[None, :])[:, :, None]
    return f[np.arange(NQ)[:, None, None], np.arange(3)[None, :, None], np.arange(nseg)[None, None, :], m]


def segment_peaks(
    ev: Evaluator, x: np.ndarray, grid: np.ndarray, grid_samples: Samples, with_gradient: bool, strict: bool = True
) -> tuple[np.ndarray, np.ndarray | None]:
    """Signed value at the peak of |f| of each quantity, joint and segment (5, 3, nseg), and its gradient."""
    nseg = ev.num_via - 1
    g_grid, dg_grid = quantities(grid_samples)
    a_grid = np.abs(g_grid).reshape(NQ, 3, nseg, len(grid))
    k_max = np.argmax(a_grid, axis=-1)
    k = np.clip(k_max, 1, len(grid) - 2)
    y = [np.take_along_axis(a_grid, (k + o)[..., None], -1)[..., 0] for o in (-1, 0, 1)]
    s1 = parabola_vertex(grid[k - 1], grid[k], grid[k + 1], *y)
    # Second pass: the parabola through s1 -+ a quarter of the local grid spacing.
    delta = 0.25 * np.diff(grid)[k - 1]
    s3 = np.stack([np.clip(s1 - delta, 0, 1), s1, np.clip(s1 + delta, 0, 1)], -1)  # (5, 3, nseg, 3)
    nodes3 = s3.reshape(NQ * 3, nseg, 3).transpose(1, 0, 2).reshape(nseg, -1)
    f3 = np.abs(_own(quantities(ev.samples(x, nodes3, strict=strict))[0], nseg, 3))
    # Snapped to a fixed lattice, the node is piecewise constant in x: the gradient at the node is
    # then the exact gradient of the function the solver sees, at a cost below 1e-7 of the peak.
    s_ref = np.round(parabola_vertex(*np.moveaxis(s3, -1, 0), *np.moveaxis(f3, -1, 0)) * LATTICE) / LATTICE
    sm = ev.samples(x, s_ref.reshape(NQ * 3, nseg).T, with_gradient=with_gradient, strict=strict)
    f, df = quantities(sm)
    peak = _own(f, nseg, 1)[..., 0]
    at_grid = np.take_along_axis(g_grid.reshape(NQ, 3, nseg, -1), k_max[..., None], -1)[..., 0]
    use_grid = np.abs(at_grid) > np.abs(peak)
    peak = np.where(use_grid, at_grid, peak)
    if not with_gradient:
        return peak, None
    d_peak = np.moveaxis(_own(np.moveaxis(df, 0, -1), nseg, 1)[..., 0, :], -1, 0)  # (nvar, 5, 3, nseg)
    d_grid = np.take_along_axis(dg_grid.reshape(-1, NQ, 3, nseg, len(grid)), k_max[None, ..., None], -1)[..., 0]
    return peak, np.where(use_grid[None], d_grid, d_peak)

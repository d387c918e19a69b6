"""Quadrature of Eq. 5 on the smooth pieces of each segment.

The motor power is smooth inside a spline segment except where a joint's
velocity changes sign (the Coulomb term F_c sign(qd) jumps) and, without
regeneration, where a motor's power changes sign (max(P, 0) has a kink). Each
segment is split at those instants, and every piece gets its own Gauss-Legendre
rule, so that the quadrature converges spectrally on every piece.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache

import numpy as np

from drake_cell.spline434 import derivative_basis

ROOT_GRID = 64  # sign changes of a velocity polynomial are looked for on this many intervals per segment
ROOT_TOLERANCE = 1e-14  # Newton steps (in units of a segment) until a velocity root moves less than this
NEWTON_ITERATIONS = 60  # at most (bisection where Newton leaves its bracket)
NEWTON_DONE = 1e-7  # a Newton step (in units of a segment) this short leaves the root to rounding
GUARD = 0.1  # fraction of a bracket between the secant's root and each guard point (sign_change_roots)


def gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    """n Gauss-Legendre nodes and weights on [0, 1]."""
    x, w = np.polynomial.legendre.leggauss(n)
    return (x + 1) / 2, w / 2


def parabola_vertex(s0, s1, s2, y0, y1, y2) -> np.ndarray:
    """Abscissa of the maximum of the parabola through three points, clamped to them (s1 if convex)."""
    num = (s1 - s0) ** 2 * (y1 - y2) - (s1 - s2) ** 2 * (y1 - y0)
    den = (s1 - s0) * (y1 - y2) - (s1 - s2) * (y1 - y0)
    ok = np.abs(den) > 1e-300
    vertex = np.where(ok, s1 - 0.5 * num / np.where(ok, den, 1.0), s1)
    concave = (y0 - y1) * (s2 - s1) + (y2 - y1) * (s1 - s0) < 0
    return np.clip(np.where(concave, vertex, s1), np.minimum(s0, s2), np.maximum(s0, s2))


def velocity_roots(coeffs: np.ndarray, rest: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Instants (segment, s in (0, 1), joint) where a joint's velocity changes sign.

    ``coeffs`` (nseg, nc <= 5, nj) are the normalised spline coefficients (a velocity of degree at most
    3); ``rest`` (nseg, nj) the velocity, in these units, at or below which a joint counts as
    at rest. Sign changes are bracketed on a uniform grid; the velocity is monotone between its
    extremes (the roots of the acceleration, a quadratic), so a dip through zero between two grid
    points, however narrow, is an extreme of the other sign than both: its two roots are bracketed
    between the extreme and each point. From the secant, two Newton steps kept in the bracket reach
    rounding at a simple root; near a tangency Newton goes on, bisecting where it leaves the bracket.
    """
    nseg, nc, nj = coeffs.shape
    grid, bases = _root_grid(nc)
    both = coeffs.transpose(0, 2, 1) @ bases  # (nseg, nj, 2 grid): the velocity, then v'' (the third derivative)
    v, curve = both[..., : grid.size], np.abs(both[..., grid.size :])
    v = np.where(np.abs(v) > rest[:, :, None], v, 0.0)
    left, right = v[..., :-1], v[..., 1:]
    # A sign change between grid points, or through a zero on one (the roots of a symmetric timing
    # often fall on the grid): bracket [k, k + 1], or [k - 1, k + 1] about the zero at k.
    seg, joint, k = np.nonzero(left * right < 0)
    brackets = [(seg, joint, grid[k], grid[k + 1], left[seg, joint, k], right[seg, joint, k])]
    zero, zero_at = v[..., 1:-1] == 0, None
    if zero.any():
        zs, zj, zk = np.nonzero(zero & (v[..., :-2] * v[..., 2:] < 0))
        brackets.append((zs, zj, grid[zk], grid[zk + 2], v[zs, zj, zk], v[zs, zj, zk + 2]))
        zero_at = seg.size + np.arange(zs.size)
    # A dip through zero between two grid points of one sign: the velocity is within max|v''| h^2 / 8 of its
    # chord there (v'' of a quartic is linear: its largest magnitude is at an end), so the nearer of the two
    # is that near zero; only then are its extremes needed (rarely).
    near = np.minimum(np.abs(left), np.abs(right)) * (8 * ROOT_GRID**2) <= np.maximum(curve[..., :-1], curve[..., 1:])
    if np.any(near & (left * right > 0)):
        brackets += _dip_brackets(coeffs, rest, v, grid)
    seg, joint, lo, hi, v_lo, v_hi = (np.concatenate(parts) for parts in zip(*brackets, strict=True))
    s = lo - v_lo * (hi - lo) / (v_hi - v_lo)
    if zero_at is not None:  # from the grid point itself: the root is within the rest band's width of it
        s[zero_at] = 0.5 * (lo[zero_at] + hi[zero_at])
    c = coeffs[seg, 1:, joint] * np.arange(1, nc)  # the velocity's coefficients
    noise = 8 * np.finfo(float).eps * np.abs(c).sum(axis=1)  # rounding of the velocity on [0, 1]
    for _ in range(2):  # from the secant, two Newton steps kept in the bracket: a simple root to rounding
        f, slope = _value_and_slope(c, s)
        step = np.clip(s - f / np.where(slope == 0, np.inf, slope), lo, hi) - s
        s = s + step
    # Newton converges quadratically: after a step below NEWTON_DONE the root is within ~NEWTON_DONE^2, and where
    # |f| was rounding before the step its sign said nothing: the root is found. Near a tangency (two roots of a
    # shallow dip) or a triple root it is slow: on, bisecting where it leaves the bracket, until |f| is rounding
    # or s moves less than ROOT_TOLERANCE.
    todo = np.nonzero(((np.abs(step) > NEWTON_DONE) & (np.abs(f) > noise)) | (s == lo) | (s == hi))[0]
    for _ in range(NEWTON_ITERATIONS):
        if todo.size == 0:
            break
        f, slope = _value_and_slope(c[todo], s[todo])
        moves = np.abs(f) > noise[todo]
        todo, f, slope = todo[moves], f[moves], slope[moves]
        if todo.size == 0:
            break
        x, right = s[todo], np.sign(f) == np.sign(v_lo[todo])  # the root lies right of x
        lo[todo], hi[todo] = np.where(right, x, lo[todo]), np.where(right, hi[todo], x)
        newton = x - np.divide(f, slope, out=np.full_like(f, np.inf), where=slope != 0)
        s[todo] = np.where((newton > lo[todo]) & (newton < hi[todo]), newton, 0.5 * (lo[todo] + hi[todo]))
        todo = todo[np.abs(s[todo] - x) > ROOT_TOLERANCE]
    return seg, s, joint


def _dip_brackets(coeffs: np.ndarray, rest: np.ndarray, v: np.ndarray, grid: np.ndarray) -> list[tuple]:
    """Brackets (segment, joint, a, b, v(a), v(b)) of the two roots of every dip through zero between two
    grid points: an extreme of the velocity of the other sign than the grid values around it."""
    nc = coeffs.shape[1]
    ext = velocity_extremes(coeffs)
    es, ej, ew = np.nonzero(ext < 1)
    e = ext[es, ej, ew]
    ke = np.minimum((e * ROOT_GRID).astype(int), ROOT_GRID - 1)  # the grid interval of each extreme
    ve = _value_and_slope(coeffs[es, 1:, ej] * np.arange(1, nc), e)[0]
    ve = np.where(np.abs(ve) > rest[es, ej], ve, 0.0)
    left, right = v[es, ej, ke], v[es, ej, ke + 1]
    dip = (ve * left < 0) & (ve * right < 0)
    es, ej, ke, e, ve, left, right = (a[dip] for a in (es, ej, ke, e, ve, left, right))
    return [(es, ej, grid[ke], e, left, ve), (es, ej, e, grid[ke + 1], ve, right)]


@lru_cache(maxsize=8)
def _root_grid(nc: int) -> tuple[np.ndarray, np.ndarray]:
    """The grid, and the bases (nc, 2 grid) of the velocity and of its second derivative on it."""
    grid = np.linspace(0.0, 1.0, ROOT_GRID + 1)
    return grid, np.concatenate([derivative_basis(grid, 1, nc), derivative_basis(grid, 3, nc)], axis=1)


def velocity_extremes(coeffs: np.ndarray) -> np.ndarray:
    """The normalised times (nseg, nj, 2) of each velocity's extremes in (0, 1), the roots of its acceleration
    (``coeffs`` (nseg, nc <= 5, nj) as in velocity_roots); 1.0 where there is none."""
    nseg, nc, nj = coeffs.shape
    d2 = coeffs.transpose(0, 2, 1)[..., 2:] * (np.arange(2, nc) * np.arange(1, nc - 1))
    return _unit_roots(d2.reshape(nseg * nj, nc - 2)).reshape(nseg, nj, 2)


def _unit_roots(c: np.ndarray) -> np.ndarray:
    """The real roots in (0, 1) of each row's polynomial sum_k c[:, k] s^k (degree <= 2), as (rows, 2);
    1.0 where there is none (a zero-length interval at the end of [0, 1])."""
    a0, a1, a2 = (c[:, k] if k < c.shape[1] else np.zeros(len(c)) for k in range(3))
    disc = a1 * a1 - 4 * a2 * a0
    q = -0.5 * (a1 + np.where(a1 < 0, -1.0, 1.0) * np.sqrt(np.maximum(disc, 0.0)))  # no cancellation
    r = np.stack(
        [np.divide(q, a2, out=np.ones_like(q), where=a2 != 0), np.divide(a0, q, out=np.ones_like(q), where=q != 0)]
    )
    return np.where((disc >= 0) & (r > 0) & (r < 1), r, 1.0).T


def _value_and_slope(c: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """sum_k c[m, k] s[m]^k and its derivative in s, row by row (Horner's rule)."""
    f, slope = c[:, -1], np.zeros(len(c))
    for k in range(c.shape[1] - 2, -1, -1):
        slope = slope * s + f
        f = f * s + c[:, k]
    return f, slope


def piece_ends(nseg: int, seg: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The points (seg, s) with both ends of every segment added, ordered segment by segment."""
    all_seg = np.concatenate([np.arange(nseg), np.arange(nseg), seg])
    all_s = np.concatenate([np.zeros(nseg), np.ones(nseg), s])
    order = np.lexsort((all_s, all_seg))
    return all_seg[order], all_s[order]


def pieces(nseg: int, seg: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The pieces (segment, start, end) of [0, 1] in every segment, cut at the points (seg, s)."""
    cut_seg, cut_s = piece_ends(nseg, seg, s)
    keep = cut_seg[:-1] == cut_seg[1:]
    return cut_seg[:-1][keep], cut_s[:-1][keep], cut_s[1:][keep]


def nodes_on_pieces(
    seg: np.ndarray, a: np.ndarray, b: np.ndarray, nodes: np.ndarray, weights: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gauss-Legendre points (segment, s) and weights (in units of the segment) on every piece."""
    length = b - a
    s = (a[:, None] + length[:, None] * nodes[None, :]).ravel()
    w = (length[:, None] * weights[None, :]).ravel()
    return np.repeat(seg, len(nodes)), s, w


def _brackets(seg: np.ndarray, s: np.ndarray, f: np.ndarray, evaluate) -> tuple[np.ndarray, ...]:
    """Brackets (row, segment, a, b, f(a), f(b)) of the sign changes of each row of f between points.

    Besides the sign changes between consecutive points, every row that turns back towards
    zero at a point (a local minimum of |f|) is evaluated at the vertex of the parabola through
    that point and its neighbours: a narrow dip through zero there gives two brackets. (Asking
    the parabola itself whether it crosses zero misses shallow dips, and E would jump by the
    quadrature error of an uncut kink, about 1e-7 of E, wherever its answer changes.)
    """
    same = seg[:-1] == seg[1:]
    row, k = np.nonzero((f[:, :-1] * f[:, 1:] < 0) & same[None, :])
    out = [(row, seg[k], s[k], s[k + 1], f[row, k], f[row, k + 1])]
    g = f * np.sign(f)  # |f|, with the sign of each point's own side
    inner = same[:-1] & same[1:] & (s[1:-1] > s[:-2]) & (s[2:] > s[1:-1])  # zero-length pieces repeat points
    y0, y1, y2 = g[:, :-2], g[:, 1:-1], g[:, 2:]
    side = np.sign(f[:, 1:-1])
    turn = inner & (y1 <= y0) & (y1 <= y2) & (side * np.sign(f[:, :-2]) > 0) & (side * np.sign(f[:, 2:]) > 0)
    r, k = np.nonzero(turn)
    if k.size:
        pts = (s[k], s[k + 1], s[k + 2])
        vals = (y0[r, k], y1[r, k], y2[r, k])
        vertex = parabola_vertex(*pts, *(-v for v in vals))  # the minimum of |f|'s parabola
        fv = evaluate(seg[k + 1], vertex)[r, np.arange(k.size)]
        crossed = fv * f[r, k + 1] < 0
        r, k, vertex, fv = r[crossed], k[crossed], vertex[crossed], fv[crossed]
        left = np.where(vertex > s[k + 1], k + 1, k)  # the points just before and after the vertex
        right = left + 1
        out.append((r, seg[k + 1], s[left], vertex, f[r, left], fv))
        out.append((r, seg[k + 1], vertex, s[right], fv, f[r, right]))
    return tuple(np.concatenate(parts) for parts in zip(*out, strict=True))


def sign_change_roots(
    seg: np.ndarray,
    s: np.ndarray,
    f: np.ndarray,
    evaluate: Callable[[np.ndarray, np.ndarray], np.ndarray],
    iterations: int = 40,
    tolerance: float = 1e-9,
    width: float = 1e-12,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roots (segment, s, row) where a row of f (nj, n), sampled at (seg, s), changes sign.

    ``evaluate(seg, s)`` returns f (nj, m) at new points. Every bracket is narrowed at once,
    each until |f| <= ``tolerance`` at a point or the bracket is ``width`` wide, by regula
    falsi with guards: f is evaluated in one call at the secant's root c, at c -+ GUARD of
    the bracket and at its midpoint, and the bracket becomes the interval between them
    that holds the sign change. Near a simple root the secant's error is far below the
    guards' distance: the bracket shrinks by about 1 / (2 GUARD) and the next secant is
    exact to rounding (two or three calls); elsewhere it at least halves.
    """
    row, rs, a, b, fa, fb = _brackets(seg, s, f, evaluate)
    root = 0.5 * (a + b)
    todo = np.arange(rs.size)
    for _ in range(iterations):
        if todo.size == 0:
            break
        m = todo.size
        k = np.arange(m)
        A, B, FA, FB = a[todo], b[todo], fa[todo], fb[todo]
        C = (A * FB - B * FA) / (FB - FA)
        eps = GUARD * (B - A)
        pts = np.sort(np.stack([0.5 * (A + B), np.maximum(C - eps, A), C, np.minimum(C + eps, B)]), axis=0)
        F = evaluate(np.tile(rs[todo], 4), pts.ravel())[np.tile(row[todo], 4), np.arange(4 * m)].reshape(4, m)
        best = np.argmin(np.abs(F), axis=0)
        root[todo] = pts[best, k]
        xs, fs = np.concatenate([A[None], pts, B[None]]), np.concatenate([FA[None], F, FB[None]])
        i = np.argmax(fs[:-1] * fs[1:] < 0, axis=0)  # the first interval with the sign change
        a[todo], b[todo], fa[todo], fb[todo] = xs[i, k], xs[i + 1, k], fs[i, k], fs[i + 1, k]
        done = (np.abs(F[best, k]) <= tolerance) | (b[todo] - a[todo] <= width)
        todo = todo[~done]
    return rs, root, row

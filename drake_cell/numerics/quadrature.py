"""Quadrature of Eq. 5 on the smooth pieces of each segment.

The motor power is smooth inside a spline segment except where a joint's
velocity changes sign (the Coulomb term F_c sign(qd) jumps) and, without
regeneration, where a motor's power changes sign (max(P, 0) has a kink). Each
segment is split at those instants, and every piece gets its own Gauss-Legendre
rule, so that the quadrature converges spectrally on every piece.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from drake_cell.numerics.polynomial_roots import sign_change_roots_rows, unit_roots_rows

_ORDERS = np.arange(16.0)  # k, the factor of d/ds s^k (polynomials of up to 16 coefficients)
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

    ``coeffs`` (nseg, nc, nj) are the normalised coefficients of a piecewise polynomial of any degree (the
    434's quartics and cubics, the free form's quintics); ``rest`` (nseg, nj), or (nseg, 1) for all joints, the
    velocity, in these units, at or below which a joint counts as at rest. Between the segment's ends and the
    velocity's extremes (the real roots of its acceleration) the velocity is monotone: every sign change between
    them is exactly one root, however narrow its dip, polished to rounding (drake_cell.numerics.polynomial_roots).
    """
    nseg, nc, nj = coeffs.shape
    velocity = (coeffs.transpose(0, 2, 1)[..., 1:] * _ORDERS[1:nc]).reshape(nseg * nj, nc - 1)  # a row per joint
    row, s = sign_change_roots_rows(velocity, np.broadcast_to(rest, (nseg, nj)).ravel())
    seg, joint = np.divmod(row, nj)
    return seg, s, joint


def velocity_extremes(coeffs: np.ndarray) -> np.ndarray:
    """The normalised times (nseg, nj, nc - 3) of each velocity's extremes in (0, 1), the real roots of its
    acceleration, sorted (``coeffs`` (nseg, nc, nj) as in velocity_roots); 1.0 where there are fewer."""
    nseg, nc, nj = coeffs.shape
    d2 = coeffs.transpose(0, 2, 1)[..., 2:] * (np.arange(2, nc) * np.arange(1, nc - 1))
    return unit_roots(d2.reshape(nseg * nj, nc - 2)).reshape(nseg, nj, nc - 3)


def unit_roots(c: np.ndarray) -> np.ndarray:
    """The real roots in (0, 1) of each row's polynomial sum_k c[:, k] s^k, sorted, as (rows, degree); 1.0
    where there are fewer (zero-length intervals at the end of [0, 1])."""
    return unit_roots_rows(c)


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

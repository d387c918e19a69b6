"""The '434' spline of Cook and Ho (paper Section 3, ref. 27) through N via-points.

Segment i runs over its own normalised time s = (t - t_i) / T_i in [0, 1] and
holds q(s) = sum_k a_ik s^k: the first and last segments are quartic, the
interior ones cubic (N = 2, one segment with rest at both ends, is the
quintic). Position, velocity and acceleration are continuous at every interior
via-point, velocity and acceleration are zero at both ends. The coefficients of
all joints come from one linear solve, A(T) a = b(q_via).

Every entry of A is c * T_i^(-d) (d the derivative order of its condition), so
dA/dT_i = -d / T_i * A on segment i's entries: this gives the exact gradient of
the coefficients with respect to the durations.
"""

from __future__ import annotations

import dataclasses as dc
from functools import cached_property, lru_cache

import numpy as np

from drake_cell.numerics.piecewise import PiecewiseSpline, derivative_basis


def segment_degrees(num_via: int) -> np.ndarray:
    """Degree of each segment: 4, 3, ..., 3, 4 (5 for a single segment)."""
    if num_via < 2:
        raise ValueError(f"a 434 spline needs at least 2 via-points, got {num_via}")
    if num_via == 2:
        return np.array([5])
    deg = np.full(num_via - 1, 3)
    deg[[0, -1]] = 4
    return deg


@dc.dataclass(frozen=True)
class _Pattern:
    """The fixed sparsity of A for N via-points: A[row, col] = base * T[seg]^(-order)."""

    num_coeffs: int
    rows: np.ndarray
    cols: np.ndarray
    base: np.ndarray
    seg: np.ndarray
    order: np.ndarray
    rhs_via: np.ndarray  # via-point index whose position is the row's right side, or -1

    @cached_property
    def has_rhs(self) -> np.ndarray:
        """The rows whose right side is a via-point's position."""
        return self.rhs_via >= 0

    @cached_property
    def scatter(self) -> np.ndarray:
        """(nseg * n, entries): sums each entry's term into its (segment, row) of dA/dT a (n rows)."""
        n = len(self.rhs_via)
        out = np.zeros(((self.seg.max() + 1) * n, self.seg.size))
        np.add.at(out, (self.seg * n + self.rows, np.arange(self.seg.size)), 1.0)
        return out


@lru_cache(maxsize=16)
def _pattern(num_via: int) -> _Pattern:
    deg = segment_degrees(num_via)
    nseg = num_via - 1
    nc = int(deg.max()) + 1
    rows, cols, base, seg, order, rhs = [], [], [], [], [], []
    row = 0

    def condition(i: int, s: float, d: int, sign: float = 1.0) -> None:
        coeffs = derivative_basis(np.array([s]), d, nc)[:, 0]
        for k in range(nc):
            if coeffs[k] != 0.0:
                rows.append(row)
                cols.append(i * nc + k)
                base.append(sign * coeffs[k])
                seg.append(i)
                order.append(d)

    def end_row(via: int) -> None:
        nonlocal row
        rhs.append(via)
        row += 1

    for d in range(3):  # rest at the start: q = q_0, qd = qdd = 0
        condition(0, 0.0, d)
        end_row(0 if d == 0 else -1)
    for v in range(1, nseg):  # interior via-point v between segments v-1 and v
        condition(v - 1, 1.0, 0)
        end_row(v)
        condition(v, 0.0, 0)
        end_row(v)
        for d in (1, 2):
            condition(v - 1, 1.0, d)
            condition(v, 0.0, d, -1.0)
            end_row(-1)
    for d in range(3):  # rest at the end
        condition(nseg - 1, 1.0, d)
        end_row(nseg if d == 0 else -1)
    for i in range(nseg):  # unused higher coefficients are zero
        for k in range(deg[i] + 1, nc):
            rows.append(row)
            cols.append(i * nc + k)
            base.append(1.0)
            seg.append(i)
            order.append(0)
            end_row(-1)
    assert row == nseg * nc
    return _Pattern(nc, *(np.array(x) for x in (rows, cols, base, seg, order, rhs)))


def fit_434(
    via_q: np.ndarray,
    durations: np.ndarray,
    d_via_q: np.ndarray | None = None,
    with_gradient: bool = False,
) -> PiecewiseSpline:
    """Solves the 434 spline through via_q (N x nj) for durations T (N-1,).

    With ``with_gradient``, also returns d a / d x and d T / dx for x = (T_1..T_{N-1}, extra...),
    where ``d_via_q`` (nvar, N, nj), if given, is the derivative of the via-points
    with respect to x (its first N-1 variables are the durations).
    """
    via_q = np.asarray(via_q, dtype=float)
    T = np.asarray(durations, dtype=float)
    num_via, nj = via_q.shape
    if T.shape != (num_via - 1,):
        raise ValueError(f"expected {num_via - 1} segment durations, got {T.shape}")
    p = _pattern(num_via)
    nseg, n = num_via - 1, (num_via - 1) * p.num_coeffs
    values = p.base * (T[:, None] ** -np.arange(3.0))[p.seg, p.order]  # T_i^-d, d = 0, 1, 2
    A = np.zeros((n, n))
    A[p.rows, p.cols] = values
    b = np.zeros((n, nj))
    b[p.has_rhs] = via_q[p.rhs_via[p.has_rhs]]
    a = np.linalg.solve(A, b)
    shape = (nseg, p.num_coeffs, nj)
    if not with_gradient:
        return PiecewiseSpline(T, a.reshape(shape))
    # The derivatives of A a = b: A da/dx = db/dx - dA/dx a, all of x's variables in one solve.
    nvar = nseg if d_via_q is None else d_via_q.shape[0]
    rhs = np.zeros((nvar, n, nj))
    # -dA/dT_i a: entries of segment i scale as T_i^-d, so dA/dT_i = -d / T_i * A.
    rhs[:nseg] = (p.scatter @ ((p.order / T[p.seg] * values)[:, None] * a[p.cols])).reshape(nseg, n, nj)
    if d_via_q is not None:
        rhs[:, p.has_rhs] += d_via_q[:, p.rhs_via[p.has_rhs]]
    da = np.linalg.solve(A, rhs.transpose(1, 0, 2).reshape(n, nvar * nj))
    da = da.reshape(n, nvar, nj).transpose(1, 0, 2)
    # Segment i's duration is x_i.
    return PiecewiseSpline(T, a.reshape(shape), da.reshape((nvar, *shape)), np.eye(nvar, nseg))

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
from functools import lru_cache
from math import factorial

import numpy as np
from pydrake.polynomial import Polynomial
from pydrake.trajectories import PiecewisePolynomial


def segment_degrees(num_via: int) -> np.ndarray:
    """Degree of each segment: 4, 3, ..., 3, 4 (5 for a single segment)."""
    if num_via < 2:
        raise ValueError(f"a 434 spline needs at least 2 via-points, got {num_via}")
    if num_via == 2:
        return np.array([5])
    deg = np.full(num_via - 1, 3)
    deg[[0, -1]] = 4
    return deg


def derivative_basis(s: np.ndarray, order: int, num_coeffs: int) -> np.ndarray:
    """D[k, n] = d^order/ds^order of s^k at s[n] (shape num_coeffs x len(s))."""
    s = np.asarray(s, dtype=float)
    coef, power = _falling_factorials(order, num_coeffs)
    return coef[:, None] * s[None, :] ** power[:, None]


def derivative_bases(s: np.ndarray, num_coeffs: int, orders: int = 4) -> np.ndarray:
    """derivative_basis for the orders 0 .. orders - 1 at once: (orders, num_coeffs, len(s))."""
    coef, power = _all_falling_factorials(orders, num_coeffs)
    return coef[:, :, None] * np.asarray(s, dtype=float)[None, None, :] ** power[:, :, None]


@lru_cache(maxsize=16)
def _all_falling_factorials(orders: int, num_coeffs: int) -> tuple[np.ndarray, np.ndarray]:
    tables = [_falling_factorials(d, num_coeffs) for d in range(orders)]
    return np.stack([c for c, _ in tables]), np.stack([p for _, p in tables])


@lru_cache(maxsize=64)
def _falling_factorials(order: int, num_coeffs: int) -> tuple[np.ndarray, np.ndarray]:
    """k! / (k - order)! (0 for k < order) and the power k - order (clamped at 0), for k < num_coeffs."""
    k = np.arange(num_coeffs)
    coef = np.array([factorial(i) / factorial(i - order) if i >= order else 0.0 for i in k])
    return coef, np.maximum(k - order, 0).astype(float)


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


@dc.dataclass(frozen=True)
class Spline434:
    """Normalised coefficients a[i, k, j] of the spline and its segment durations T[i]."""

    durations: np.ndarray  # (nseg,)
    coeffs: np.ndarray  # (nseg, num_coeffs, num_joints)
    d_coeffs: np.ndarray | None = None  # (nvar, nseg, num_coeffs, num_joints), if asked for

    @property
    def breaks(self) -> np.ndarray:
        return np.concatenate([[0.0], np.cumsum(self.durations)])

    def sample(self, s: np.ndarray, order: int) -> np.ndarray:
        """d^order q / dt^order at the normalised times s (K,) of every segment: (nseg, K, nj)."""
        D = derivative_basis(s, order, self.coeffs.shape[1])
        return np.einsum("ikj,kn->inj", self.coeffs, D) / self.durations[:, None, None] ** order

    def to_piecewise_polynomial(self) -> PiecewisePolynomial:
        """The spline as a Drake PiecewisePolynomial in absolute time (local time t - t_i)."""
        nseg, nc, nj = self.coeffs.shape
        scale = self.durations[:, None] ** -np.arange(nc)[None, :]  # a_k s^k = (a_k / T^k) tau^k
        polys = []
        for i in range(nseg):
            c = self.coeffs[i] * scale[i][:, None]
            polys.append(np.array([[Polynomial(c[:, j])] for j in range(nj)]))
        return PiecewisePolynomial(polys, self.breaks.tolist())


def fit_434(
    via_q: np.ndarray,
    durations: np.ndarray,
    d_via_q: np.ndarray | None = None,
    with_gradient: bool = False,
) -> Spline434:
    """Solves the 434 spline through via_q (N x nj) for durations T (N-1,).

    With ``with_gradient``, also returns d a / d x for x = (T_1..T_{N-1}, extra...),
    where ``d_via_q`` (nvar, N, nj), if given, is the derivative of the via-points
    with respect to x (its first N-1 variables are the durations).
    """
    via_q = np.asarray(via_q, dtype=float)
    T = np.asarray(durations, dtype=float)
    num_via, nj = via_q.shape
    if T.shape != (num_via - 1,):
        raise ValueError(f"expected {num_via - 1} segment durations, got {T.shape}")
    p = _pattern(num_via)
    n = (num_via - 1) * p.num_coeffs
    values = p.base * T[p.seg] ** (-p.order.astype(float))
    A = np.zeros((n, n))
    A[p.rows, p.cols] = values
    b = np.zeros((n, nj))
    has_rhs = p.rhs_via >= 0
    b[has_rhs] = via_q[p.rhs_via[has_rhs]]
    lu = np.linalg.solve if not with_gradient else None
    if not with_gradient:
        a = lu(A, b)
        return Spline434(T, a.reshape(num_via - 1, p.num_coeffs, nj))
    # One factorisation for the coefficients and all their derivatives.
    nvar = (num_via - 1) if d_via_q is None else d_via_q.shape[0]
    a = np.linalg.solve(A, b)
    rhs = np.zeros((nvar, n, nj))
    # -dA/dT_i a: entries of segment i scale as T_i^-d, so dA/dT_i = -d / T_i * A.
    contrib = (p.order / T[p.seg] * values)[:, None] * a[p.cols]
    np.add.at(rhs, (p.seg, p.rows), contrib)
    if d_via_q is not None:
        rhs[:, has_rhs] += d_via_q[:, p.rhs_via[has_rhs]]
    da = np.linalg.solve(A, rhs.transpose(1, 0, 2).reshape(n, nvar * nj))
    da = da.reshape(n, nvar, nj).transpose(1, 0, 2)
    shape = (num_via - 1, p.num_coeffs, nj)
    return Spline434(T, a.reshape(shape), da.reshape((nvar, *shape)))


def locate(breaks: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Segment index and normalised time s of absolute times t (clamped to the spline's span)."""
    t = np.clip(np.asarray(t, dtype=float), breaks[0], breaks[-1])
    seg = np.clip(np.searchsorted(breaks, t, side="right") - 1, 0, len(breaks) - 2)
    return seg, (t - breaks[seg]) / (breaks[seg + 1] - breaks[seg])


def evaluate_at(spline: Spline434, t: np.ndarray, order: int) -> np.ndarray:
    """d^order q / dt^order at absolute times t: (len(t), nj)."""
    seg, s = locate(spline.breaks, t)
    basis = derivative_basis(s, order, spline.coeffs.shape[1])  # (nc, n)
    return np.einsum("kn,nkj->nj", basis, spline.coeffs[seg]) / spline.durations[seg, None] ** order

"""The free-form trajectory family (beyond the paper): a clamped quintic B-spline per joint on uniform knots.

K control points P_0..P_{K-1} (K x nj) on the clamped knot vector 0 (6 times), 1, ..., n - 1, n (6 times) in
units of T / n over [0, T], with n = K - 5 knot intervals (Drake's ``KnotVectorType.kClampedUniform``). On
each knot interval the spline is a quintic in the interval's normalised time s, exactly a linear map of six
control points: its coefficients are M_i P_{i..i+5}, with M_i from the Cox-de Boor recursion in exact
rational arithmetic. The knots are uniform, so M_i does not depend on T: the normalised coefficients are
linear in the control points alone, and T enters only through the intervals' durations T / n. Equal first
(last) three control points give zero velocity and acceleration at the start (end).
"""

from __future__ import annotations

import dataclasses as dc
from fractions import Fraction
from functools import lru_cache

import numpy as np
from pydrake.math import BsplineBasis, KnotVectorType
from pydrake.trajectories import BsplineTrajectory

from drake_cell.errors import DrakeCellError
from drake_cell.numerics.piecewise import PiecewiseSpline, derivative_basis
from drake_cell.numerics.samples import Slots

DEGREE = 5
ORDER = DEGREE + 1  # Drake's order: degree + 1
REST_POINTS = 3  # control points held equal at each end: position, zero velocity, zero acceleration
TRAJECTORIES = ("434", "bspline")  # the trajectory families: the paper's 434 spline, the free-form B-spline
DEFAULT_CONTROL_POINTS = 60  # per joint: the convergence study in the README (energies at T = 3 s by K)


def control_points_for(trajectory: str) -> int | None:
    """K of a trajectory family: None for the 434, DEFAULT_CONTROL_POINTS for the B-spline."""
    if trajectory not in TRAJECTORIES:
        raise DrakeCellError(f"trajectory '{trajectory}': expected one of {', '.join(TRAJECTORIES)}")
    return None if trajectory == "434" else DEFAULT_CONTROL_POINTS


def checked_control_points(K) -> int:
    """K as an int; DrakeCellError unless it is a whole number of at least 6 (3 held at each end)."""
    if isinstance(K, bool) or not isinstance(K, (int, np.integer)) or K < 2 * REST_POINTS:
        raise DrakeCellError(
            f"B-spline control points: expected a whole number of at least {2 * REST_POINTS}, got {K!r}"
        )
    return int(K)


def num_intervals(K: int) -> int:
    """n = K - 5 knot intervals of K control points."""
    return checked_control_points(K) - DEGREE


@lru_cache(maxsize=8)
def interval_matrices(K: int) -> np.ndarray:
    """M (n, 6, 6): on knot interval i, q(s) = sum_k s^k sum_r M[i, k, r] P[i + r] (exact, then rounded)."""
    n = num_intervals(K)
    knots = [0] * DEGREE + list(range(n + 1)) + [n] * DEGREE  # integer units of T / n
    out = np.zeros((n, ORDER, ORDER))
    for i in range(n):
        m = i + DEGREE  # knots[m] = i <= u < i + 1 = knots[m + 1]
        # Cox-de Boor on polynomials in s = u - i (coefficient lists, lowest power first).
        N = {m: [Fraction(1)]}
        for p in range(1, DEGREE + 1):
            new = {}
            for j in range(m - p, m + 1):
                poly = [Fraction(0)] * (p + 1)
                for jj, lo, hi, rising in ((j, j, j + p, True), (j + 1, j + 1, j + p + 1, False)):
                    if jj not in N or knots[hi] == knots[lo]:
                        continue
                    # rising: (u - knots[j]) / (knots[j+p] - knots[j]); falling: (knots[j+p+1] - u) / (...)
                    a = Fraction(i - knots[lo] if rising else knots[hi] - i, knots[hi] - knots[lo])
                    b = Fraction(1 if rising else -1, knots[hi] - knots[lo])
                    for k, c in enumerate(N[jj]):
                        poly[k] += a * c
                        poly[k + 1] += b * c
                new[j] = poly
            N = new
        for r in range(ORDER):
            out[i, :, r] = [float(c) for c in N[i + r]]
    out.flags.writeable = False
    return out


@dc.dataclass(frozen=True)
class BsplinePieces(PiecewiseSpline):
    """A B-spline on its knot intervals: a PiecewiseSpline whose coefficients on interval i are M_i times the six
    control points P_{i..i+5}, the same map for every joint (with gradients, the slots are the timing variables,
    on which the coefficients do not depend, then the six control points' nj coordinates)."""

    intervals: np.ndarray | None = None  # M (n, 6, 6), with the gradients

    def at_points(self, basis: np.ndarray, seg: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """PiecewiseSpline.at_points from the interval matrices: d q_j / d P[i + r, j'] = (basis @ M_i)[r] where
        j = j', zero in the timing variables; through the durations, -d / T_seg q^(d) dT_seg/dx."""
        values = self.values_at(basis, seg)
        if self.d_durations is None:
            return values, None
        assert self.intervals is not None and self.slots is not None  # set with the gradients (to_piecewise)
        n, orders, _ = basis.shape
        nj = self.coeffs.shape[2]
        local = (basis @ self.intervals[seg]).transpose(1, 2, 0)  # (orders, 6, n)
        out = np.zeros((orders, self.slots.var_index.shape[0], nj, n))
        j = np.arange(nj)
        out[:, -ORDER * nj :].reshape(orders, ORDER, nj, nj, n)[:, :, j, j, :] = local[:, :, None, :]
        rows = self._duration_rows  # the timing variables
        d_T = self.d_durations[rows][:, seg]
        out[:, rows] -= (np.arange(orders)[:, None, None] / self.durations[seg] * values)[:, None] * d_T[None, :, None]
        return values, out


def to_piecewise(P: np.ndarray, T: float, d_T: np.ndarray | None = None) -> PiecewiseSpline:
    """The B-spline of control points P (K, nj) over [0, T] as a PiecewiseSpline on its knot intervals.

    With ``d_T`` (nv,), dT/dx of the first nv entries of a decision vector x whose next K * nj entries are
    P.ravel(), the spline carries d coeffs / dx (constant in P, zero in T: its interval matrices, BsplinePieces)
    and d durations / dx = d_T / n, in slots (drake_cell.numerics.samples.Slots): an interval depends on the nv first
    variables and its six control points."""
    K, nj = P.shape
    M = interval_matrices(K)
    n = len(M)
    windows = P[np.arange(n)[:, None] + np.arange(ORDER)[None, :]]  # (n, 6, nj)
    coeffs = M @ windows
    durations = np.full(n, T / n)
    if d_T is None:
        return PiecewiseSpline(durations, coeffs)
    nv = len(d_T)
    d_durations = np.zeros((nv + ORDER * nj, n))
    d_durations[:nv] = d_T[:, None] / n
    point = np.arange(n)[None, :, None] + np.arange(ORDER)[:, None, None]  # (6, n, 1): control point i + r
    var = (nv + nj * point + np.arange(nj)[None, None, :]).transpose(0, 2, 1).reshape(ORDER * nj, n)
    var_index = np.concatenate([np.repeat(np.arange(nv)[:, None], n, axis=1), var])
    return BsplinePieces(durations, coeffs, None, d_durations, Slots(var_index, nv + K * nj), M)


def basis_matrix(K: int, u: np.ndarray, order: int = 0) -> np.ndarray:
    """B (len(u), K): d^order q / du^order at normalised times u = t / T in [0, 1] is B @ P."""
    M = interval_matrices(K)
    n = len(M)
    U = np.clip(np.asarray(u, dtype=float), 0.0, 1.0) * n
    i = np.minimum(U.astype(int), n - 1)
    local = np.einsum("kp,pkr->pr", derivative_basis(U - i, order, ORDER), M[i]) * float(n) ** order
    B = np.zeros((len(U), K))
    np.put_along_axis(B, i[:, None] + np.arange(ORDER)[None, :], local, axis=1)
    return B


def to_drake(P: np.ndarray, T: float) -> BsplineTrajectory:
    """The B-spline as Drake's BsplineTrajectory (nj x 1) over [0, T]."""
    basis = BsplineBasis(ORDER, len(P), KnotVectorType.kClampedUniform, 0.0, float(T))
    return BsplineTrajectory(basis, [p[:, None] for p in np.asarray(P, dtype=float)])


def from_drake(traj: BsplineTrajectory) -> tuple[np.ndarray, float]:
    """Control points (K, nj) and T of a BsplineTrajectory of this family; DrakeCellError otherwise."""
    basis = traj.basis()
    K, T = traj.num_control_points(), traj.end_time()
    if basis.order() != ORDER or traj.start_time() != 0.0 or traj.cols() != 1 or K < 2 * REST_POINTS:
        raise DrakeCellError(
            f"free-form trajectory: expected a quintic B-spline column over [0, T], got order {basis.order()} "
            f"over [{traj.start_time():g}, {T:g}] with {K} control points"
        )
    if list(basis.knots()) != BsplineBasis(ORDER, K, KnotVectorType.kClampedUniform, 0.0, T).knots():
        raise DrakeCellError("free-form trajectory: expected clamped uniform knots over [0, T]")
    return np.array([np.asarray(p)[:, 0] for p in traj.control_points()]), T

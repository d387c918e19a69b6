"""The robot's motion as the pipeline sees it: one polynomial per segment, in normalised time.

Segment i runs over its own normalised time s = (t - t_i) / T_i in [0, 1] and holds
q(s) = sum_k a_ik s^k. Both trajectory families have this form: the 434 spline (its
segments run between via-points) and the free-form B-spline (its segments are the
knot intervals). With gradients, the coefficients' and the durations' derivatives
with respect to the decision vector x ride along.
"""

from __future__ import annotations

import dataclasses as dc
from functools import cached_property, lru_cache
from math import factorial

import numpy as np
from pydrake.polynomial import Polynomial
from pydrake.trajectories import PiecewisePolynomial

from drake_cell.numerics.samples import Slots


def derivative_basis(s: np.ndarray, order: int, num_coeffs: int) -> np.ndarray:
    """D[k, n] = d^order/ds^order of s^k at s[n] (shape num_coeffs x len(s))."""
    s = np.asarray(s, dtype=float)
    coef, power = _falling_factorials(order, num_coeffs)
    return coef[:, None] * s[None, :] ** power[:, None]


def derivative_bases(s: np.ndarray, num_coeffs: int, orders: int = 4) -> np.ndarray:
    """derivative_basis for the orders 0 .. orders - 1 at once: (orders, num_coeffs, len(s)) (the powers of s by
    repeated products)."""
    coef, power = _all_falling_factorials(orders, num_coeffs)
    s = np.asarray(s, dtype=float)
    powers = np.empty((num_coeffs, s.size))
    powers[0] = 1.0
    for k in range(1, num_coeffs):
        np.multiply(powers[k - 1], s, out=powers[k])
    return coef[:, :, None] * powers[power]


@lru_cache(maxsize=16)
def _all_falling_factorials(orders: int, num_coeffs: int) -> tuple[np.ndarray, np.ndarray]:
    tables = [_falling_factorials(d, num_coeffs) for d in range(orders)]
    return np.stack([c for c, _ in tables]), np.stack([p for _, p in tables]).astype(int)


@lru_cache(maxsize=64)
def _falling_factorials(order: int, num_coeffs: int) -> tuple[np.ndarray, np.ndarray]:
    """k! / (k - order)! (0 for k < order) and the power k - order (clamped at 0), for k < num_coeffs."""
    k = np.arange(num_coeffs)
    coef = np.array([factorial(i) / factorial(i - order) if i >= order else 0.0 for i in k])
    return coef, np.maximum(k - order, 0).astype(float)


@dc.dataclass(frozen=True)
class PiecewiseSpline:
    """Normalised coefficients a[i, k, j] of the robot's motion and its segment durations T[i]; with gradients,
    d a / dx and d T / dx."""

    durations: np.ndarray  # (nseg,)
    coeffs: np.ndarray  # (nseg, num_coeffs, num_joints)
    # (nvar, nseg, num_coeffs, num_joints) with the gradients (a BsplinePieces holds its interval matrices instead)
    d_coeffs: np.ndarray | None = None
    d_durations: np.ndarray | None = None  # (nvar, nseg), if asked for: the spline has gradients
    slots: Slots | None = None  # per segment, when the gradients' first axis holds slots, not the variables

    @property
    def num_vars(self) -> int:
        """The length of the decision vector the gradients are taken with respect to."""
        if self.slots is None:
            assert self.d_durations is not None  # read only of a spline with gradients
            return self.d_durations.shape[0]
        return self.slots.num_vars

    def values_at(self, basis: np.ndarray, seg: np.ndarray) -> np.ndarray:
        """basis[n] @ coeffs[seg[n]], (orders, nj, n), of bases (n, orders, num_coeffs) at points of the segments
        ``seg`` (batched matmuls beat einsum here)."""
        return np.ascontiguousarray((basis @ self.coeffs[seg]).transpose(1, 2, 0))

    def at_points(self, basis: np.ndarray, seg: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """values_at, and with gradients its derivative (orders, nvar, nj, n), where the bases' order-d rows hold the
        factor T_seg^-d (d/dt = (1/T) d/ds): through the coefficients and the durations in one product per point,
        [basis, d basis] @ [[da/dx], [-a/T dT/dx]] (d/dx T^-d = -d/T T^-d dT/dx)."""
        values = self.values_at(basis, seg)
        if self.d_durations is None:
            return values, None
        n, orders, _ = basis.shape
        both = np.concatenate([basis, basis * np.arange(orders)[None, :, None]], axis=2)
        d = (both @ self._point_gradient_coefficients[seg]).transpose(1, 2, 0)  # (orders, nvar * nj, n)
        return values, np.ascontiguousarray(d).reshape(orders, -1, self.coeffs.shape[2], n)

    @cached_property
    def _point_gradient_coefficients(self) -> np.ndarray:
        """Per segment, the coefficients of at_points' gradients over [basis, d basis], (nseg, 2 nc, nvar nj)."""
        assert self.d_coeffs is not None and self.d_durations is not None  # at_points reads it with gradients only
        nvar, nseg, nc, nj = self.d_coeffs.shape
        through_T = -(self.coeffs / self.durations[:, None, None])[:, :, None, :] * self.d_durations.T[:, None, :, None]
        by_coeffs = self.d_coeffs.transpose(1, 2, 0, 3)  # (nseg, nc, nvar, nj)
        return np.concatenate([by_coeffs, through_T], axis=1).reshape(nseg, 2 * nc, nvar * nj)

    @cached_property
    def _duration_rows(self) -> slice:
        """The leading range of the variables (slots) that holds every one on which a duration depends."""
        used = np.flatnonzero(np.any(self.d_durations != 0, axis=1))
        return slice(0, 0 if used.size == 0 else int(used[-1]) + 1)

    @property
    def breaks(self) -> np.ndarray:
        return np.concatenate([[0.0], np.cumsum(self.durations)])

    def sample(self, s: np.ndarray, order: int) -> np.ndarray:
        """d^order q / dt^order at the normalised times s (K,) of every segment: (nseg, K, nj)."""
        D = derivative_basis(s, order, self.coeffs.shape[1])
        return np.einsum("ikj,kn->inj", self.coeffs, D) / self.durations[:, None, None] ** order

    def dense_d_durations(self) -> np.ndarray:
        """d T / dx over the variables (nvar, nseg), slots or not."""
        assert self.d_durations is not None  # read only of a spline with gradients
        if self.slots is None:
            return self.d_durations
        out = np.zeros((self.slots.num_vars, len(self.durations)))
        np.add.at(out, (self.slots.var_index, np.arange(len(self.durations))), self.d_durations)
        return out

    def duration_gradient(self, seg: np.ndarray, values: np.ndarray) -> np.ndarray:
        """d/dx of sum_n T_seg[n] values[:, n] through the durations, values (m, n) at points of the segments
        ``seg`` held fixed: (num_vars, m). Summed segment by segment first: a duration is one per segment."""
        assert self.d_durations is not None  # read only of a spline with gradients
        m, nseg = values.shape[0], len(self.durations)
        bins = (np.arange(m)[:, None] * nseg + seg[None, :]).ravel()
        per_segment = np.bincount(bins, weights=values.ravel(), minlength=m * nseg).reshape(m, nseg)
        if self.slots is None:
            return self.d_durations @ per_segment.T
        rows = self._duration_rows
        d_T = self.d_durations[rows]  # (r, nseg)
        out = np.zeros((self.slots.num_vars, m))
        np.add.at(out, self.slots.var_index[rows].ravel(), (d_T[:, :, None] * per_segment.T[None]).reshape(-1, m))
        return out

    def to_piecewise_polynomial(self) -> PiecewisePolynomial:
        """The spline as a Drake PiecewisePolynomial in absolute time (local time t - t_i)."""
        nseg, nc, nj = self.coeffs.shape
        scale = self.durations[:, None] ** -np.arange(nc)[None, :]  # a_k s^k = (a_k / T^k) tau^k
        polys = []
        for i in range(nseg):
            c = self.coeffs[i] * scale[i][:, None]
            polys.append(np.array([[Polynomial(c[:, j])] for j in range(nj)]))
        return PiecewisePolynomial(polys, self.breaks.tolist())


def locate(breaks: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Segment index and normalised time s of absolute times t (clamped to the spline's span)."""
    t = np.clip(np.asarray(t, dtype=float), breaks[0], breaks[-1])
    seg = np.clip(np.searchsorted(breaks, t, side="right") - 1, 0, len(breaks) - 2)
    return seg, (t - breaks[seg]) / (breaks[seg + 1] - breaks[seg])

"""The samples the pipeline passes between its stages: joint motion, and motor quantities, at points.

A point is (segment index, normalised time s in [0, 1] of that segment). Every array's last axis runs
over the points; the gradients (``d_*``, None unless the motion carries them) have the decision vector's
variables first, or, for a motion whose every point depends on a few variables (the free form's B-spline),
slots that ``Slots`` maps to the variables point by point.
"""

from __future__ import annotations

import dataclasses as dc
from functools import cached_property

import numpy as np


@dc.dataclass(frozen=True)
class Slots:
    """The decision variable of each slot of a gradient's first axis, at each point (or segment)."""

    var_index: np.ndarray  # (num_slots, n)
    num_vars: int

    def at(self, idx) -> Slots:
        """The slots at the points (or segments) ``idx`` along the last axis."""
        return Slots(self.var_index[:, idx], self.num_vars)


def dense(d: np.ndarray, slots: Slots | None) -> np.ndarray:
    """A gradient (slots, ..., m) at m points as (num_vars, ..., m) over the variables (d itself without slots)."""
    if slots is None:
        return d
    m = d.shape[-1]
    out = np.zeros((slots.num_vars, m, *d.shape[1:-1]))
    out[slots.var_index, np.arange(m)] = np.moveaxis(d, -1, 1)  # distinct variables per point
    return np.moveaxis(out, 1, -1)


def weighted_sum(d: np.ndarray, w: np.ndarray, slots: Slots | None) -> np.ndarray:
    """sum_n d[..., n] w[n] of a gradient (slots, ..., n), over the variables: (num_vars, ...)."""
    if slots is None:
        return d @ w
    rest = d.shape[1:-1]
    if d.shape[-1] == 0:
        return np.zeros((slots.num_vars, *rest))
    # Consecutive points with the same slots (those of one segment) are summed first.
    vi = slots.var_index
    starts = np.flatnonzero(np.concatenate([[True], np.any(vi[:, 1:] != vi[:, :-1], axis=0)]))
    runs = np.add.reduceat(d * w, starts, axis=-1)  # (slots, ..., runs)
    flat = np.moveaxis(runs, -1, 1).reshape(d.shape[0] * starts.size, -1)  # (slots x runs, prod(rest))
    cols = flat.shape[1]
    idx = (vi[:, starts].ravel()[:, None] * cols + np.arange(cols)[None, :]).ravel()  # (variable, column) bins
    out = np.bincount(idx, weights=flat.ravel(), minlength=slots.num_vars * cols)
    return out.reshape(slots.num_vars, *rest)


@dc.dataclass(frozen=True)
class JointSamples:
    """Joint motion (orders 0..3: position, velocity, acceleration, jerk) at n points (segment, normalised time)."""

    seg: np.ndarray  # (n,) segment index
    s: np.ndarray  # (n,) normalised time in the segment
    q: np.ndarray  # (4, nj, n)
    d_q: np.ndarray | None  # (4, nvar, nj, n) when the motion has gradients
    slots: Slots | None = None  # when d_q's variables are slots


@dc.dataclass(frozen=True)
class MotorSamples:
    """Motor torque (N m), current (A), voltage (V) and electric power (W) per motor: (3, n) each; with gradients,
    the power's (nvar, 3, n), and the torque's formed where it is read (d_torque: the energy reads only the power's
    at its nodes, the peaks the torque's at theirs)."""

    torque: np.ndarray
    current: np.ndarray
    voltage: np.ndarray
    power: np.ndarray
    d_power: np.ndarray | None = None  # (nvar, 3, n) when gradients were asked for
    d_link_torque: np.ndarray | None = None  # (nvar, 3, n): of the joint torque from the dynamics
    d_speed: np.ndarray | None = None  # (nvar, 3, n): of the joint speed
    torque_factors: tuple[np.ndarray, np.ndarray] | None = None  # (n, f_v n) per motor: Eq. 1's tau_j / n + f_v n qd

    @cached_property
    def d_torque(self) -> np.ndarray | None:
        """The motor torque's gradient (nvar, 3, n) (Eq. 1; the Coulomb term's is 0 wherever it exists)."""
        if self.d_link_torque is None:
            return None
        assert self.torque_factors is not None and self.d_speed is not None  # set with d_link_torque
        gear, slope = self.torque_factors
        return self.d_link_torque / gear + slope * self.d_speed

    def take(self, idx) -> MotorSamples:
        """The samples at positions ``idx`` (a slice or an index array) of the n points."""
        return MotorSamples(
            self.torque[..., idx], self.current[..., idx], self.voltage[..., idx], self.power[..., idx],
            _last(self.d_power, idx), _last(self.d_link_torque, idx), _last(self.d_speed, idx), self.torque_factors,
        )  # fmt: skip


@dc.dataclass(frozen=True)
class Samples:
    """Joint motion (orders 0..3) and motor quantities at n points (segment, normalised time)."""

    seg: np.ndarray  # (n,) segment index
    s: np.ndarray  # (n,) normalised time in the segment
    q: np.ndarray  # (4, 3, n): position, velocity, acceleration, jerk
    motor: MotorSamples
    d_q: np.ndarray | None = None  # (4, nvar, 3, n)
    slots: Slots | None = None  # when the gradients' variables are slots

    @property
    def num_vars(self) -> int:
        """The length of the decision vector the gradients are taken with respect to."""
        if self.slots is None:
            assert self.d_q is not None  # read only of samples with gradients
            return self.d_q.shape[1]
        return self.slots.num_vars

    def take(self, idx) -> Samples:
        """The samples at positions ``idx`` (a slice or an index array) of the n points."""
        slots = None if self.slots is None else self.slots.at(idx)
        return Samples(self.seg[idx], self.s[idx], self.q[..., idx], self.motor.take(idx), _last(self.d_q, idx), slots)


def _last(a: np.ndarray | None, idx) -> np.ndarray | None:
    """``a`` indexed by ``idx`` along its last axis (None passes through)."""
    return None if a is None else a[..., idx]

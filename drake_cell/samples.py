"""The samples the pipeline passes between its stages: joint motion, and motor quantities, at points.

A point is (segment index, normalised time s in [0, 1] of that segment). Every array's last axis runs
over the points; the gradients (``d_*``, None unless the motion carries them) have the timing vector's
variables first.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np


@dc.dataclass(frozen=True)
class JointSamples:
    """Joint motion (orders 0..3: position, velocity, acceleration, jerk) at n points (segment, normalised time)."""

    seg: np.ndarray  # (n,) segment index
    s: np.ndarray  # (n,) normalised time in the segment
    q: np.ndarray  # (4, nj, n)
    d_q: np.ndarray | None  # (4, nvar, nj, n) when the motion has gradients


@dc.dataclass(frozen=True)
class MotorSamples:
    """Motor torque (N m), current (A), voltage (V) and electric power (W) per motor: (3, n) each."""

    torque: np.ndarray
    current: np.ndarray
    voltage: np.ndarray
    power: np.ndarray
    d_torque: np.ndarray | None = None  # (nvar, 3, n) when gradients were asked for
    d_power: np.ndarray | None = None


@dc.dataclass(frozen=True)
class Samples:
    """Joint motion (orders 0..3) and motor quantities at n points (segment, normalised time)."""

    seg: np.ndarray  # (n,) segment index
    s: np.ndarray  # (n,) normalised time in the segment
    q: np.ndarray  # (4, 3, n): position, velocity, acceleration, jerk
    motor: MotorSamples
    d_q: np.ndarray | None = None  # (4, nvar, 3, n)

    def take(self, idx) -> Samples:
        """The samples at positions ``idx`` (a slice or an index array) of the n points."""
        m = self.motor
        motor = MotorSamples(
            m.torque[..., idx], m.current[..., idx], m.voltage[..., idx], m.power[..., idx],
            _last(m.d_torque, idx), _last(m.d_power, idx),
        )  # fmt: skip
        return Samples(self.seg[idx], self.s[idx], self.q[..., idx], motor, _last(self.d_q, idx))


def _last(a: np.ndarray | None, idx) -> np.ndarray | None:
    """``a`` indexed by ``idx`` along its last axis (None passes through)."""
    return None if a is None else a[..., idx]

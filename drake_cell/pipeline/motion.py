"""Motion: a decision vector to the robot's 434 spline (or free-form B-spline) and the table's double-S, and
joint samples of them.

:func:`fit_motion` is the one place that decides whether gradients are carried: a motion fitted
with ``gradient=True`` holds the derivatives of its spline coefficients with respect to the decision
vector x, and every later stage (samples, energy, peaks, ranges) returns gradients exactly when its
motion has them.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from drake_cell.cell.case_model import CaseModel
from drake_cell.cell.drives import drive_samples
from drake_cell.numerics.piecewise import PiecewiseSpline, derivative_bases
from drake_cell.numerics.samples import JointSamples, Samples
from drake_cell.trajectories import bspline
from drake_cell.trajectories.double_s import DoubleS
from drake_cell.trajectories.spline434 import fit_434


@dc.dataclass(frozen=True)
class Motion:
    """The robot's spline (with d coeffs / dx when fitted with gradients) and the table's motion of one x."""

    x: np.ndarray
    spline: PiecewiseSpline
    table: DoubleS | None

    @property
    def has_gradient(self) -> bool:
        return self.spline.d_durations is not None

    @property
    def num_segments(self) -> int:
        return len(self.spline.durations)

    @property
    def num_vars(self) -> int:
        """The length of the decision vector the gradients are taken with respect to."""
        return self.spline.num_vars

    def without_gradient(self) -> Motion:
        """The same motion without its gradients (for searches whose result holds no derivative)."""
        if not self.has_gradient:
            return self
        return Motion(self.x, dc.replace(self.spline, d_coeffs=None, d_durations=None, slots=None), self.table)


def fit_motion(model: CaseModel, x: np.ndarray, gradient: bool = False, clamp: bool = False) -> Motion:
    """The motion of decision vector x: joint targets by the via plan, the 434 spline through them (Eq. 22's
    trajectory), the table's double-S (Eqs. 19-20). ``clamp``: the solver's mode, IK clamped at the edge
    of the reach instead of raising (the solver constrains the reach). With the free-form family, the
    B-spline of the control points that follow the timing vector in x (its via-points are constraints)."""
    x = np.asarray(x, dtype=float)
    if model.control_points is not None:
        nv, nseg, nj = model.num_vars, model.num_segments, model.num_joints
        d_T = np.concatenate([np.ones(nseg), np.zeros(nv - nseg)]) if gradient else None  # T = sum T_i
        spline = bspline.to_piecewise(x[nv:].reshape(-1, nj), float(np.sum(x[:nseg])), d_T)
        return Motion(x, spline, model.plan.table_motion(x[:nv]))
    q_via, d_q_via = model.joint_targets(x, gradient, clamp)
    spline = fit_434(q_via, x[: model.num_segments], d_q_via, with_gradient=gradient)
    return Motion(x, spline, model.plan.table_motion(x))


def every_segment(segments: int | np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points (segment, s) of normalised times s ((K,) shared, or (nseg, K)), segment by segment, on every one of
    ``segments`` segments, or on the segments ``segments`` (an index array)."""
    seg = np.arange(segments) if np.ndim(segments) == 0 else np.asarray(segments)  # pyright: ignore[reportCallIssue, reportArgumentType]  # a count where 0-d
    s = np.asarray(s, dtype=float)
    per = s.shape[-1]
    return np.repeat(seg, per), np.broadcast_to(s, (seg.size, per)).ravel()


def joint_samples(motion: Motion, seg: np.ndarray, s: np.ndarray) -> JointSamples:
    """Position, velocity, acceleration and jerk of every joint at the points (seg[n], s[n])."""
    sp = motion.spline
    nc = sp.coeffs.shape[1]
    T = sp.durations[seg]
    # (n, 4, nc): d^d/dt^d of s^k, as d/dt = (1/T) d/ds
    scale = np.empty((T.size, 4))  # T^-d, by products
    scale[:, 0] = 1.0
    np.divide(1.0, T, out=scale[:, 1])
    np.multiply(scale[:, 1], scale[:, 1], out=scale[:, 2])
    np.multiply(scale[:, 2], scale[:, 1], out=scale[:, 3])
    basis = derivative_bases(s, nc).transpose(2, 0, 1) * scale[:, :, None]
    flat, d_q = sp.at_points(basis, seg)  # (4, nj, n), (4, nvar, nj, n)
    if d_q is None:
        return JointSamples(seg, s, flat, None)
    return JointSamples(seg, s, flat, d_q, None if sp.slots is None else sp.slots.at(seg))


def absolute_times(motion: Motion, seg: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """The times t = t_i + s T_i of the points (seg, s), and dt/dx (nvar, n) if the motion has gradients
    (t_i = sum of the durations before segment i)."""
    sp = motion.spline
    T = sp.durations
    t = sp.breaks[seg] + s * T[seg]
    if not motion.has_gradient:
        return t, None
    d_T = sp.dense_d_durations()  # (nvar, nseg)
    d_breaks = np.concatenate([np.zeros((len(d_T), 1)), np.cumsum(d_T, axis=1)], axis=1)
    return t, d_breaks[:, seg] + s * d_T[:, seg]


def samples_at(model: CaseModel, motion: Motion, seg: np.ndarray, s: np.ndarray) -> Samples:
    """Joint motion and motor quantities (Eqs. 1-4) at the points (seg[n], s[n]), with gradients iff the motion
    has them."""
    return drive_samples(model.drive, model.dynamics, joint_samples(motion, seg, s))

"""Joint ranges: each joint's lowest and highest position in each segment, exact, with gradients."""

from __future__ import annotations

import numpy as np

from drake_cell.cell.case_model import CaseModel
from drake_cell.numerics.samples import dense
from drake_cell.pipeline.energy import velocity_sign_changes
from drake_cell.pipeline.motion import Motion, every_segment, joint_samples


def position_extremes(model: CaseModel, motion: Motion) -> tuple[np.ndarray, np.ndarray | None]:
    """Lowest and highest position of each joint in each segment (2, nj, nseg), and d/dx (nvar, 2, nj, nseg)
    if the motion has gradients.

    Exact: a joint's extremes are at the segment's ends or where its velocity changes sign; there
    qd = 0, so the extreme moves with x as q does at that fixed instant (the envelope theorem).
    """
    nseg, nj = motion.num_segments, motion.spline.coeffs.shape[-1]
    root_seg, root_s, root_joint = velocity_sign_changes(model, motion.spline)
    ends_seg, ends_s = every_segment(nseg, np.array([0.0, 1.0]))
    sm = joint_samples(motion, np.concatenate([ends_seg, root_seg]), np.concatenate([ends_s, root_s]))
    # Candidates (joint, segment, value, index of the sample): both ends for every joint, and the roots.
    m_ends, m = ends_seg.size, root_seg.size
    c_joint = np.concatenate([np.repeat(np.arange(nj), m_ends), root_joint])
    c_seg = np.concatenate([np.tile(ends_seg, nj), root_seg])
    c_idx = np.concatenate([np.tile(np.arange(m_ends), nj), m_ends + np.arange(m)])
    c_val = sm.q[0][c_joint, c_idx]
    group = c_joint * nseg + c_seg
    ext = np.empty((2, nj * nseg))
    pick = np.empty((2, nj * nseg), dtype=int)
    for side, sign in ((0, 1.0), (1, -1.0)):  # lowest: smallest value first; highest: largest first
        order = np.lexsort((sign * c_val, group))
        first = order[np.r_[True, group[order][1:] != group[order][:-1]]]
        ext[side, group[first]], pick[side, group[first]] = c_val[first], first
    ext = ext.reshape(2, nj, nseg)
    if not motion.has_gradient:
        return ext, None
    assert sm.d_q is not None  # sampled with the motion's gradients
    d = sm.d_q[0][:, c_joint[pick], c_idx[pick]].reshape(-1, 2 * nj * nseg)  # (nvar, 2 x nj nseg)
    d = dense(d, None if sm.slots is None else sm.slots.at(c_idx[pick].ravel()))
    return ext, d.reshape(-1, 2, nj, nseg)


def joint_range(model: CaseModel, motion: Motion) -> np.ndarray:
    """Lowest and highest position of each joint over the cycle (2, nj)."""
    ext, _ = position_extremes(model, motion)
    return np.stack([ext[0].min(axis=-1), ext[1].max(axis=-1)])


def position_excess(model: CaseModel, motion: Motion) -> tuple[np.ndarray, np.ndarray | None]:
    """How far each joint's lowest / highest position in each segment lies beyond the URDF's limits,
    relative to the joint's range (2, 3, nseg; <= 0 within), and d/dx (nvar, 2, nj, nseg)."""
    lower, upper = model.position_limits
    span = (upper - lower)[:, None]
    ext, d_ext = position_extremes(model, motion)
    excess = np.stack([(lower[:, None] - ext[0]) / span, (ext[1] - upper[:, None]) / span])
    if d_ext is None:
        return excess, None
    return excess, np.stack([-d_ext[:, 0], d_ext[:, 1]], axis=1) / span[None, None]


def via_position_excess(
    model: CaseModel, x: np.ndarray, gradient: bool = False
) -> tuple[np.ndarray, np.ndarray | None]:
    """How far each via-point's joint target lies beyond the URDF's limits, relative to the joint's range
    (2, N, nj: below the lower, above the upper; <= 0 within), and d/dx (nvar, 2, N, nj): the IK's branch
    within the limits where the via-points move with the timing (the synchronized via timing)."""
    lower, upper = model.position_limits
    span = upper - lower
    q, d_q = model.joint_targets(x, gradient, clamp=True)
    excess = np.stack([(lower - q) / span, (q - upper) / span])
    if d_q is None:
        return excess, None
    return excess, np.stack([-d_q, d_q], axis=1) / span

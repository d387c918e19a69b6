"""Tangencies: a joint velocity that touches zero without crossing it, kept on its side during a solve.

Where a velocity dips through zero, a pair of Coulomb cuts appears, and the energy of the dip grows as the
square root of its depth: E has an infinite slope there, on which SNOPT's steps stall. Kept on its side (the
velocity's lowest value in the window between its neighbouring extremes, a smooth constraint), the tangency
becomes a bound that SNOPT moves along. The free form's first SNOPT run is also watched for its iterates
returning to such a velocity (TangencyWatch), which SNOPT takes long to call a stall.
"""

from __future__ import annotations

import numpy as np

from drake_cell.cell.case_model import CaseModel
from drake_cell.numerics.quadrature import velocity_extremes
from drake_cell.numerics.samples import dense
from drake_cell.pipeline.motion import Motion, every_segment, fit_motion, joint_samples

TANGENT_BELOW = 1e-5  # a velocity extremum this near zero (relative to the joint's peak speed) touches it
# A kept tangency's velocity stays this far (relative to the speed bound) on its side: beyond SNOPT's tolerance and
# the rest speed, below which a dip is no reversal (E jumps by 2e-6 J where a dip's depth crosses it).
TANGENT_MARGIN = 1e-7
INTERIOR = 1e-6  # an extremum this near a segment's end (normalised time) is the end's, not the segment's
# The free form's first SNOPT run is watched every this many evaluations; a new tangency touched at
# TANGENCY_WATCH_CHECKS of the checks ends the run, and it goes on with the velocity kept on its side, as after a
# stall (T = 3 s, K = 60, the redundant cell's first run returned to the quill's tangency in bursts, its line
# searches, from its 19th evaluation to its stall at the 155th). Only the first run: a later one touches
# tangencies on its way that it then leaves (with every run watched, the robot alone's solve kept five stretches,
# one after another, and ran out of restarts).
TANGENCY_WATCH_EVERY = 5
TANGENCY_WATCH_CHECKS = 4
TANGENCY_WATCH_RUNS = 1

Tangencies = tuple[np.ndarray, ...]  # (segment, joint, window start, window end, side), one entry a tangency


class TangencyTouchedError(Exception):
    """Raised from the program's functions to end a solver run whose iterates sit on a velocity touching zero."""


class TangencyWatch:
    """How many of a run's checks touched each new tangency (segment, joint), and the point where the run ended
    because one was touched at TANGENCY_WATCH_CHECKS of them."""

    def __init__(self):
        self.touched: dict[tuple[int, int], int] = {}  # checks at which each was touched
        self.x: np.ndarray | None = None

    def check(self, x: np.ndarray, found: Tangencies | None) -> None:
        """Counts the tangencies ``found`` at x (KeptTangencies.find, not exact); raises TangencyTouchedError
        where one has now been touched at TANGENCY_WATCH_CHECKS checks, keeping x."""
        touched = set() if found is None else set(zip(found[0].tolist(), found[1].tolist(), strict=True))
        for t in touched:
            self.touched[t] = self.touched.get(t, 0) + 1
        if max(self.touched.values(), default=0) >= TANGENCY_WATCH_CHECKS:
            self.x = x.copy()
            raise TangencyTouchedError


class KeptTangencies:
    """The tangencies a solve keeps on their side, for one case model: found at a point, their constraint
    values (<= 0 on their side) with gradients, dropped as the solve ends."""

    def __init__(self, model: CaseModel):
        self.model = model
        self.free_form = model.control_points is not None
        self.kept: Tangencies | None = None

    def __len__(self) -> int:
        return 0 if self.kept is None else len(self.kept[0])

    def add(self, new: Tangencies) -> None:
        self.kept = new if self.kept is None else tuple(np.concatenate(p) for p in zip(self.kept, new, strict=True))

    def clear(self) -> None:
        self.kept = None

    def find(self, x: np.ndarray, peak_speed: np.ndarray | None = None) -> Tangencies | None:
        """The new tangencies of x (not kept already), with the free form's stretches (_stretches), or None. A
        velocity touches zero within TANGENT_BELOW of its joint's ``peak_speed`` (rad/s or m/s, per joint; the
        exact peaks), or, where None (the watch's cheap check), of the peak of its velocity's extremes and the
        segments' ends (exact for a polynomial)."""
        motion = fit_motion(self.model, x, clamp=True)
        ext = velocity_extremes(motion.spline.coeffs)  # (nseg, nj, ne), sorted, 1.0 where there are fewer
        seg, joint, which = np.nonzero((ext > INTERIOR) & (ext < 1 - INTERIOR))
        s0 = ext[seg, joint, which]
        k = np.arange(seg.size)
        js = joint_samples(motion, seg, s0)
        qd, jerk = js.q[1][joint, k], js.q[3][joint, k]
        # The window between the neighbouring extremes (or the segment's ends).
        bounded = np.concatenate([np.zeros((*ext.shape[:2], 1)), ext, np.ones((*ext.shape[:2], 1))], axis=-1)
        a, b = bounded[seg, joint, which], bounded[seg, joint, which + 2]
        side = np.sign(jerk)  # +1: a minimum of qd, kept >= 0
        if peak_speed is None:
            peak_speed = np.abs(joint_samples(motion, *every_segment(len(ext), np.array([0.0]))).q[1]).max(axis=1)
            assert peak_speed is not None  # typed Any, so pyright keeps the declared ndarray | None
            np.maximum.at(peak_speed, joint, np.abs(qd))
        near = TANGENT_BELOW * peak_speed[joint]
        ends = joint_samples(motion, np.concatenate([seg, seg]), np.concatenate([a, b])).q[1]
        ends = side * ends[np.tile(joint, 2), np.arange(2 * k.size)].reshape(2, -1)
        # A tangency: the extremum touches zero, the window's ends are clearly on its side (not the start of
        # the cycle, at rest, where a velocity leaves zero one way or the other). The free form's knot intervals
        # are short: where its velocity hugs zero, their ends are near zero too; on its side is enough, away
        # from the cycle's ends.
        if self.free_form:
            away = np.all(ends > -near, axis=0) & (seg > 0) & (seg < len(ext) - 1)
        else:
            away = np.all(ends > near, axis=0)
        touch = (np.abs(qd) <= near) & (side != 0) & away
        if self.kept is not None:  # not kept already
            for k_seg, k_joint, k_a, k_b, _ in zip(*self.kept, strict=True):
                touch &= ~((seg == k_seg) & (joint == k_joint) & (s0 > k_a) & (s0 < k_b))
        if not np.any(touch):
            return None
        new = tuple(v[touch] for v in (seg, joint, a, b, side))
        if self.free_form:
            before = () if self.kept is None else zip(self.kept[0], self.kept[1], strict=True)
            new = _stretches(motion, ext, new, TANGENT_BELOW * peak_speed, set(before))
        return new

    def excess(self, motion: Motion) -> tuple[np.ndarray, np.ndarray | None]:
        """-side qd / speed bound at the lowest point of side qd in each kept tangency's window (<= 0: on its
        side), and its gradient (the point is an extremum or a window's end: the gradient there is exact)."""
        assert self.kept is not None
        seg, joint, a, b, side = self.kept
        k = np.arange(seg.size)
        ext = velocity_extremes(motion.spline.coeffs)[seg, joint]  # (K, ne)
        cand = np.column_stack([a, b, np.where((ext > a[:, None]) & (ext < b[:, None]), ext, a[:, None])])
        n = cand.shape[1]
        qd = joint_samples(motion.without_gradient(), np.repeat(seg, n), cand.ravel()).q[1]
        low = cand[k, np.argmin(side[:, None] * qd[np.repeat(joint, n), np.arange(n * k.size)].reshape(-1, n), axis=1)]
        js = joint_samples(motion, seg, low)
        scale = -side / self.model.limits.speed[joint]
        return scale * js.q[1][joint, k], None if js.d_q is None else scale * dense(js.d_q[1][:, joint, k], js.slots)


def _stretches(
    motion: Motion, ext: np.ndarray, new: Tangencies, near: np.ndarray, taken: set[tuple[int, int]]
) -> Tangencies:
    """The free form's new tangencies, each with every knot interval around it on which its joint's velocity
    stays on its side (within ``near``, per joint) kept whole, up to the intervals at the cycle's ends (at rest
    there) and to those (segment, joint) ``taken`` already (a new tangency in the stretch of another is kept by
    it).

    Where the velocity hugs zero over a stretch (the quill descending as slowly as the cycle allows, its Coulomb
    friction carrying part of its weight), a tangency kept in one interval moves on to the next one, a round
    each (K = 60, T = 3 s, the robot alone: four rounds, 577 evaluations, 15.7999 J); with the stretch kept,
    one round (326 evaluations, 15.7958 J)."""
    nseg, nj = ext.shape[:2]
    points = np.concatenate([np.zeros((nseg, nj, 1)), ext, np.ones((nseg, nj, 1))], axis=-1)  # ends, extremes
    n = points.shape[-1]
    qd = joint_samples(motion.without_gradient(), np.repeat(np.arange(nseg), nj * n), points.ravel()).q[1]
    qd = qd[np.tile(np.repeat(np.arange(nj), n), nseg), np.arange(nseg * nj * n)].reshape(nseg, nj, n)
    kept, whole = [], set()
    for seg, joint, a, b, side in zip(*new, strict=True):
        if (seg, joint) in whole:  # in the stretch of another of the new tangencies
            continue
        kept.append((seg, joint, a, b, side))
        on_side = np.all(side * qd[:, joint] > -near[joint], axis=1)
        taken.add((seg, joint))
        for step in (-1, 1):
            k = seg + step
            while 0 < k < nseg - 1 and on_side[k] and (k, joint) not in taken:
                kept.append((k, joint, 0.0, 1.0, side))
                taken.add((k, joint))
                whole.add((k, joint))
                k += step
    return tuple(np.array(c) for c in zip(*kept, strict=True))

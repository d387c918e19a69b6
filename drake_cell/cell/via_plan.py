"""Via plan: where the robot aims at each via-point, given the timing and the via timing.

The via-points are given in the table frame T. The table carries them along its rail
axis; the robot reaches each one at the world position it has when the robot is due
there: with the ``paper`` via timing the pick half (the first N/2) with the table at its
start and the place half at its end; with ``synchronized`` each via-point where the table
is at that via-point's time (Eqs. 19-20). Inverse kinematics on one branch (kinematics.IKBranch) gives the
joint targets. Every quantity comes with its gradient with respect to the timing vector when asked.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from drake_cell.cell.kinematics import IKBranch, ScaraKinematics, SerialKinematics, nearest_turn
from drake_cell.trajectories.double_s import DoubleS


@dc.dataclass(frozen=True)
class ViaPlan:
    """The task and the geometry that place it: the via-points' world positions p_WV0 (N, 3) with the table
    at its start, which of them ride on the table (the workpiece frame's) and which stay (the robot base
    frame's), the rail's axis in the world, the table's stroke H, how many via-points the paper's via timing
    reaches with the table at its start, the robot's kinematics, the IK branch, and the via timing.

    The timing vector x holds the segment durations T_1..T_{N-1}, then t_a unless the table stands still.
    """

    p_WV0: np.ndarray
    on_table: np.ndarray  # (N,) bool
    axis_W: np.ndarray
    stroke_m: float
    at_table_start: int
    kinematics: ScaraKinematics | SerialKinematics
    revolute: np.ndarray  # (nj,) bool: the joints whose angles are unwrapped along the via-points
    via_timing: str
    table_moves: bool
    branch: IKBranch | None = None  # set by CaseModel.build, from reference_positions
    # The last targets' IK solutions (p_W, q), nearer starts on the branch for the next (a memo: the targets
    # are the branch's, followed from its reference or from these, the same either way).
    _warm: dict = dc.field(default_factory=dict, compare=False, repr=False)

    @property
    def num_via(self) -> int:
        return len(self.p_WV0)

    @property
    def num_vars(self) -> int:
        return self.num_via - 1 + (1 if self.table_moves else 0)

    @property
    def targets_move(self) -> bool:
        """Whether the joint targets depend on the timing (the synchronized redundant cell)."""
        return self.table_moves and self.via_timing == "synchronized"

    def reference_positions(self) -> np.ndarray:
        """The via-points' world positions (N, 3) the IK branches are found at, whatever the via timing: the
        paper's (the first ones with the table at its start, the rest at its end), or with the table at rest."""
        q4 = np.where(np.arange(self.num_via) < self.at_table_start, 0.0, self.stroke_m) if self.table_moves else 0.0
        return self.p_WV0 + (q4 * self.on_table)[:, None] * self.axis_W

    def table_motion(self, x: np.ndarray) -> DoubleS | None:
        """The table's double-S motion over the cycle (None when it stands still)."""
        if not self.table_moves:
            return None
        return DoubleS(self.stroke_m, float(np.sum(x[: self.num_via - 1])), float(x[-1]))

    def table_positions(self, x: np.ndarray, gradient: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """q4 at which each via-point is reached (N,), and d q4 / dx (nvar, N)."""
        N = self.num_via
        d = np.zeros((self.num_vars, N))
        table = self.table_motion(x)
        if table is None:
            return np.zeros(N), d
        if self.via_timing == "paper":  # the first ones with the table at its start, the rest at its end
            return np.where(np.arange(N) < self.at_table_start, 0.0, self.stroke_m), d
        t_via = np.concatenate([[0.0], np.cumsum(x[: N - 1])])
        q4 = table.evaluate(t_via)
        if gradient:
            d_t, d_T, d_ta = table.position_partials(t_via)
            # t_k = sum_{i<k} T_i; the cycle time T = sum_i T_i
            d[: N - 1] = d_t[None, :] * (np.arange(N - 1)[:, None] < np.arange(N)[None, :]) + d_T[None, :]
            d[N - 1] = d_ta
        return q4, d

    def world_positions(self, x: np.ndarray, gradient: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """p_WV of each via-point when the robot reaches it (N, 3), and d p_WV / dx (nvar, N, 3)."""
        q4, d_q4 = self.table_positions(x, gradient)
        moved = self.on_table[:, None] * self.axis_W  # (N, 3): a via-point on the table moves with it
        return self.p_WV0 + q4[:, None] * moved, d_q4[:, :, None] * moved

    def joint_targets(
        self, x: np.ndarray, gradient: bool = False, clamp: bool = False
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """The via-points in joint space (N, num_joints), and d q / dx (nvar, N, num_joints) if asked.

        Raises DrakeCellError on a via-point out of reach; with ``clamp`` (inside the solver, which
        constrains the reach) the IK is clamped at the edge of the workspace instead."""
        p_W, d_p_W = self.world_positions(x, gradient)
        q = self.inverse(p_W, clamp)
        if not gradient:
            return q, None
        if not self.targets_move:
            return q, np.zeros((self.num_vars, *q.shape))
        dq_dp = self.kinematics.inverse_jacobian(q)  # (N, nj, 3)
        return q, np.einsum("nij,vnj->vni", dq_dp, d_p_W)

    def inverse(self, p_W: np.ndarray, clamp: bool = False) -> np.ndarray:
        """The branch's joint positions (N, nj) with the tool at the via-points' world positions p_W (N, 3):
        a SCARA's analytic IK on the branch's elbow, each angle the whole turn nearest to the branch's; any
        other arm's followed from the branch's reference postures (or the last solution, where it is nearer)."""
        k = self.kinematics
        assert self.branch is not None  # set by CaseModel.build
        if isinstance(k, ScaraKinematics):
            q = k.inverse(p_W, self.branch.elbow_sign, "via-point", clamp)
            return nearest_turn(q, self.branch.q, self.revolute)
        p0, q0 = self.branch.p_W, self.branch.q
        if "p_W" in self._warm:
            nearer = np.linalg.norm(p_W - self._warm["p_W"], axis=1) < np.linalg.norm(p_W - p0, axis=1)
            p0, q0 = np.where(nearer[:, None], self._warm["p_W"], p0), np.where(nearer[:, None], self._warm["q"], q0)
        q = k.inverse(p_W, (p0, q0), "via-point", clamp)
        self._warm.update(p_W=np.array(p_W), q=q.copy())
        return q

    def reach_excess(self, x: np.ndarray, gradient: bool = False) -> tuple[np.ndarray, np.ndarray | None]:
        """How far (m) each via-point lies outside the robot's reach when it is due (<= 0: reachable),
        and its gradient (nvar, N)."""
        p_W, d_p = self.world_positions(x, gradient)
        excess, d_excess = self.kinematics.reach_excess(p_W)
        if not gradient:
            return excess, None
        return excess, np.einsum("nj,vnj->vn", d_excess, d_p)

"""Energy: the cell's electric energy per cycle (Eq. 5 for the robot, Eq. 18/21 for the table), exact gradients.

The robot's energy is Gauss-Legendre quadrature on the smooth pieces of every spline segment, cut where
a joint's velocity changes sign (the Coulomb term jumps) and, without regeneration, where a motor's power
does (max(P, 0) has a kink). The gradient holds the moving cuts (Leibniz's rule): where qd_j = 0, P_j
jumps by the Coulomb term, and the cut moves with x. The table's energy is the closed form of Eq. 21.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from drake_cell.model import CaseModel
from drake_cell.motion import Motion, every_segment, samples_at
from drake_cell.quadrature import nodes_on_pieces, piece_ends, pieces, sign_change_roots, velocity_roots
from drake_cell.samples import Samples
from drake_cell.spline434 import Spline434
from drake_cell.table_motion import table_energy


@dc.dataclass(frozen=True)
class CellEnergy:
    """Energy per motor (nj,) and of the table (J), with their gradients (nvar, nj) and (nvar,) when asked;
    and the samples at the extra points that the same pass over the dynamics computed."""

    per_motor: np.ndarray
    table: float
    d_per_motor: np.ndarray | None
    d_table: np.ndarray | None
    extra: Samples

    @property
    def total(self) -> float:
        return float(self.per_motor.sum() + self.table)

    @property
    def d_total(self) -> np.ndarray | None:
        return None if self.d_per_motor is None else self.d_per_motor.sum(axis=1) + self.d_table


def velocity_pieces(model: CaseModel, sp: Spline434):
    """The instants (segment, s, joint) where a velocity changes sign, and the quadrature points
    (segment, s, weight) of the pieces they cut the segments into."""
    nseg = len(sp.durations)
    rest = model.drive.rest_speed * np.broadcast_to(sp.durations[:, None], sp.coeffs.shape[::2])  # d q / ds = T qd
    roots = velocity_roots(sp.coeffs, rest)
    return roots, nodes_on_pieces(*pieces(nseg, roots[0], roots[1]), model.piece_nodes, model.piece_weights)


def cell_energy(model: CaseModel, motion: Motion, extra: np.ndarray | None = None) -> CellEnergy:
    """E_robot per motor (Eq. 5, regenerative or not) and E_table (Eq. 21) of a motion, with gradients iff the
    motion has them; and the samples at the normalised times ``extra`` ((K,) or (nseg, K)) of every segment."""
    E_m, dE_m, extra_samples = _robot_energy(model, motion, np.zeros(0) if extra is None else extra)
    tab = table_energy_of(model, motion.x)
    d_tab = None
    if motion.has_gradient:
        d_tab = np.zeros(model.num_vars)
        if model.plan.table_moves:
            d_tab[: model.num_segments] = tab[1]
            d_tab[-1] = tab[2]
    return CellEnergy(E_m, float(tab[0]), dE_m, d_tab, extra_samples)


def table_energy_of(model: CaseModel, x: np.ndarray) -> np.ndarray:
    """[E, dE/dT, dE/dt_a] of the table by the corrected (or printed) Eq. 21; zeros when it stands still."""
    if not model.plan.table_moves:
        return np.zeros(3)
    T = float(np.sum(x[: model.num_segments]))
    printed = model.case.table_formula == "printed"
    return table_energy(model.linear_unit, model.plan.stroke_m, T, float(x[-1]), printed)


def _robot_energy(model: CaseModel, motion: Motion, grid: np.ndarray):
    sp = motion.spline
    nseg = motion.num_segments
    (root_seg, root_s, root_joint), (seg, s, w) = velocity_pieces(model, sp)
    burns = not model.case.regenerative
    if burns:  # cut where a motor's power changes sign too, then sample the final pieces
        values = motion.without_gradient()

        def power_at(rs, ms):
            return samples_at(model, values, rs, ms).motor.power

        # The search sees the nodes and the pieces' ends (segment ends, velocity roots): a sign
        # change between a segment's last node and its end is a root too.
        probe_seg, probe_s = piece_ends(nseg, np.concatenate([seg, root_seg]), np.concatenate([s, root_s]))
        more_seg, more_s, _ = sign_change_roots(probe_seg, probe_s, power_at(probe_seg, probe_s), power_at)
        cut_seg, cut_s = np.concatenate([root_seg, more_seg]), np.concatenate([root_s, more_s])
        seg, s, w = nodes_on_pieces(*pieces(nseg, cut_seg, cut_s), model.piece_nodes, model.piece_weights)
    # One pass over the dynamics: the quadrature nodes, the velocity roots, the grid.
    grid_seg, grid_s = every_segment(nseg, grid)
    n, m = seg.size, root_seg.size
    every = samples_at(model, motion, np.concatenate([seg, root_seg, grid_seg]), np.concatenate([s, root_s, grid_s]))
    extra = every.take(slice(n + m, None))

    def drawn(p):  # the power a drive draws from the supply, and its slope in p
        if not burns:
            return p, np.ones_like(p)
        return np.maximum(p, 0.0), (p > 0).astype(float)

    P, slope_P = drawn(every.motor.power[:, :n])
    wT = w * sp.durations[seg]
    E = P @ wT
    if not motion.has_gradient:
        return E, None, extra
    at = every.take(slice(n, n + m))
    dE = (every.motor.d_power[..., :n] * slope_P) @ wT  # (nvar, nj)
    np.add.at(dE, (seg,), (P * w).T)  # d/dT_i of the factor T_i
    if m:  # the cuts at qd_j = 0 move, and P_j jumps there (exact sign)
        k = np.arange(m)
        slope = at.q[2][root_joint, k] * sp.durations[root_seg]  # d qd / ds at the root
        ds_dx = -at.d_q[1][:, root_joint, k] / slope  # (nvar, m)
        tau_c = at.motor.torque[root_joint, k]  # sign(0) = 0: the torque without the Coulomb term
        d = model.drive
        R, kt, Fc = (v[root_joint, 0] for v in (d.resistance, d.torque_constant, d.coulomb))
        before = -np.sign(slope)  # sign(qd) just before the root; qd = 0 there, so P = R I^2
        jump = drawn(R * ((tau_c + Fc * before) / kt) ** 2)[0] - drawn(R * ((tau_c - Fc * before) / kt) ** 2)[0]
        np.add.at(dE.T, (root_joint,), (sp.durations[root_seg] * jump * ds_dx).T)
    return E, dE, extra

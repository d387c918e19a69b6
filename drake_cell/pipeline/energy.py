"""Energy: the cell's electric energy per cycle (Eq. 5 for the robot, Eq. 18/21 for the table), exact gradients.

The robot's energy is Gauss-Legendre quadrature on the smooth pieces of every spline segment, cut where
a joint's velocity changes sign (the Coulomb term jumps) and, without regeneration, where a motor's power
does (max(P, 0) has a kink). The gradient holds the moving cuts (Leibniz's rule): where qd_j = 0, P_j
jumps by the Coulomb term, and the cut moves with x. The table's energy is the closed form of Eq. 21.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from drake_cell.cell.case_model import CaseModel
from drake_cell.numerics.piecewise import PiecewiseSpline, locate
from drake_cell.numerics.quadrature import nodes_on_pieces, piece_ends, pieces, sign_change_roots, velocity_roots
from drake_cell.numerics.samples import Samples, dense, weighted_sum
from drake_cell.pipeline.motion import Motion, absolute_times, samples_at
from drake_cell.trajectories.double_s import table_energy, table_power_partials

_NO_POINTS = (np.zeros(0, dtype=int), np.zeros(0))  # (segment, s) of no extra point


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


def velocity_sign_changes(model: CaseModel, sp: PiecewiseSpline) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The instants (segment, s, joint) where a joint's velocity changes sign (beyond the rest speed)."""
    return velocity_roots(sp.coeffs, model.drive.rest_speed * sp.durations[:, None])  # d q / ds = T qd


def velocity_pieces(model: CaseModel, sp: PiecewiseSpline):
    """The instants (segment, s, joint) where a velocity changes sign, and the quadrature points
    (segment, s, weight) of the pieces they cut the segments into."""
    seg, s, joint = velocity_sign_changes(model, sp)
    return (seg, s, joint), nodes_on_pieces(*pieces(len(sp.durations), seg, s), model.piece_nodes, model.piece_weights)


def cell_energy(model: CaseModel, motion: Motion, extra: tuple[np.ndarray, np.ndarray] | None = None) -> CellEnergy:
    """E_robot per motor (Eq. 5) and E_table (Eq. 21) of a motion, with gradients iff the motion has them; and the
    samples at the points ``extra`` (segment, normalised time).

    On a shared DC bus the table's power is integrated with the robot's, E = the integral of max(sum_j P_j +
    P_table, 0): the parts are then each drive's power while the bus draws from the supply (their sum is E;
    only the sum's gradient is the energy's, the parts' hold no term for the cuts where the bus turns)."""
    E_m, dE_m, bus_table, extra_samples = _robot_energy(model, motion, *(_NO_POINTS if extra is None else extra))
    if bus_table is not None:
        return CellEnergy(E_m, bus_table[0], dE_m, bus_table[1], extra_samples)
    tab = table_energy_of(model, motion.x)
    d_tab = None
    if motion.has_gradient:
        d_tab = np.zeros(motion.num_vars)  # T = the sum of the first num_segments variables, t_a the next
        if model.plan.table_moves:
            d_tab[: model.num_segments] = tab[1]
            d_tab[model.num_segments] = tab[2]
    return CellEnergy(E_m, float(tab[0]), dE_m, d_tab, extra_samples)


def table_power_at(
    model: CaseModel, motion: Motion, seg: np.ndarray, s: np.ndarray
) -> tuple[np.ndarray, np.ndarray | None]:
    """The table's power (Eq. 7) at the points (seg, s), and its gradient (nvar, n) if the motion has them."""
    assert motion.table is not None  # read of a moving table only
    t, dt = absolute_times(motion, seg, s)
    P, dP = table_power_partials(model.linear_unit, motion.table, t)
    if dt is None:
        return P, None
    d = dP[0] * dt  # through t = t_i + s T_i
    d[: model.num_segments] += dP[1]  # T = sum of the durations
    d[model.num_segments] += dP[2]  # t_a
    return P, d


def _table_phase_cuts(motion: Motion) -> tuple[np.ndarray, np.ndarray]:
    """Where the table's acceleration phase ends and its deceleration begins, as points (segment, s)."""
    table = motion.table
    assert table is not None  # read of a moving table only
    return locate(motion.spline.breaks, np.array([table.accel_time, table.duration - table.accel_time]))


def table_energy_of(model: CaseModel, x: np.ndarray) -> np.ndarray:
    """[E, dE/dT, dE/dt_a] of the table by the corrected (or printed) Eq. 21; zeros when it stands still."""
    if not model.plan.table_moves:
        return np.zeros(3)
    T = float(x[: model.num_segments].sum())
    printed = model.case.table_formula == "printed"
    return table_energy(model.linear_unit, model.plan.stroke_m, T, float(x[model.num_segments]), printed)


def _robot_energy(model: CaseModel, motion: Motion, extra_seg: np.ndarray, extra_s: np.ndarray):
    """Per-motor energies and gradients, the table's share on a shared bus ((E, dE) or None), the samples at the
    extra points."""
    sp = motion.spline
    nseg = motion.num_segments
    (root_seg, root_s, root_joint), (seg, s, w) = velocity_pieces(model, sp)
    drives = model.case.drives
    bus = drives == "shared-bus" and motion.table is not None  # the table's power on the robot's bus
    on_bus = drives == "shared-bus"
    if drives != "regenerative":  # cut where a drive's (or the bus's) power changes sign too
        values = motion.without_gradient()

        def power_at(rs, ms):
            P = samples_at(model, values, rs, ms).motor.power
            if not on_bus:
                return P
            return P.sum(axis=0, keepdims=True) + (table_power_at(model, values, rs, ms)[0] if bus else 0.0)

        cut_seg, cut_s = root_seg, root_s
        if bus:  # the table's power is smooth within its phases only
            phase_seg, phase_s = _table_phase_cuts(motion)
            cut_seg, cut_s = np.concatenate([cut_seg, phase_seg]), np.concatenate([cut_s, phase_s])
            seg, s, w = nodes_on_pieces(*pieces(nseg, cut_seg, cut_s), model.piece_nodes, model.piece_weights)
        # The search sees the nodes and the pieces' ends (segment ends, velocity roots): a sign
        # change between a segment's last node and its end is a root too.
        probe_seg, probe_s = piece_ends(nseg, np.concatenate([seg, cut_seg]), np.concatenate([s, cut_s]))
        more_seg, more_s, _ = sign_change_roots(probe_seg, probe_s, power_at(probe_seg, probe_s), power_at)
        cut_seg, cut_s = np.concatenate([cut_seg, more_seg]), np.concatenate([cut_s, more_s])
        seg, s, w = nodes_on_pieces(*pieces(nseg, cut_seg, cut_s), model.piece_nodes, model.piece_weights)
    # One pass over the dynamics: the quadrature nodes, the velocity roots, the extra points.
    n, m = seg.size, root_seg.size
    every = samples_at(model, motion, np.concatenate([seg, root_seg, extra_seg]), np.concatenate([s, root_s, extra_s]))
    extra = every.take(slice(n + m, None))
    P = every.motor.power[:, :n]
    if bus:
        P_tab, d_tab = table_power_at(model, motion, np.concatenate([seg, root_seg]), np.concatenate([s, root_s]))
    if drives == "regenerative":
        drawn = 1.0  # every drive's power counts, drawn or fed back
    elif on_bus:  # every drive's share while the bus draws from the supply
        drawn = np.broadcast_to((P.sum(axis=0) + (P_tab[:n] if bus else 0.0)) > 0, P.shape).astype(float)
    else:
        drawn = (P > 0).astype(float)
    wT = w * sp.durations[seg]
    E = (P * drawn) @ wT
    table_part = None if not bus else (float((P_tab[:n] * drawn[0]) @ wT), None)  # pyright: ignore[reportIndexIssue]  # drawn: an array on the bus
    if not motion.has_gradient:
        return E, None, table_part, extra
    at, nodes = every.take(slice(n, n + m)), every.take(slice(0, n))
    assert nodes.motor.d_power is not None  # the motion has gradients
    # regenerative: drawn is 1.0, and the gradient (variables x motors x nodes) is not copied to multiply by it
    d_drawn = nodes.motor.d_power if drives == "regenerative" else nodes.motor.d_power * drawn
    dE = weighted_sum(d_drawn, wT, nodes.slots)  # (nvar, nj)
    dE += sp.duration_gradient(seg, P * drawn * w)  # d/dx of the factor T_seg
    if bus:
        assert d_tab is not None and table_part is not None and isinstance(drawn, np.ndarray)  # set on the bus
        dE_tab = (d_tab[:, :n] * drawn[0]) @ wT
        dE_tab += sp.duration_gradient(seg, (P_tab[:n] * drawn[0] * w)[None])[:, 0]
        table_part = (table_part[0], dE_tab)
    if m:  # the cuts at qd_j = 0 move, and P_j jumps there (exact sign)
        k = np.arange(m)
        slope = at.q[2][root_joint, k] * sp.durations[root_seg]  # d qd / ds at the root
        assert at.d_q is not None  # the motion has gradients
        ds_dx = dense(-at.d_q[1][:, root_joint, k] / slope, at.slots)  # (nvar, m)
        tau_c = at.motor.torque[root_joint, k]  # sign(0) = 0: the torque without the Coulomb term
        d = model.drive
        R, kt, Fc = (v[root_joint, 0] for v in (d.resistance, d.torque_constant, d.coulomb))
        before = -np.sign(slope)  # sign(qd) just before the root; qd = 0 there, so P_j = R I^2
        P_before, P_after = R * ((tau_c + Fc * before) / kt) ** 2, R * ((tau_c - Fc * before) / kt) ** 2
        if drives == "regenerative":
            jump = P_before - P_after
        elif on_bus:  # the bus's power jumps by joint j's jump; what it draws is its positive part
            rest = at.motor.power.sum(axis=0) - at.motor.power[root_joint, k] + (P_tab[n:] if bus else 0.0)
            jump = np.maximum(rest + P_before, 0.0) - np.maximum(rest + P_after, 0.0)
        else:
            jump = np.maximum(P_before, 0.0) - np.maximum(P_after, 0.0)
        np.add.at(dE.T, (root_joint,), (sp.durations[root_seg] * jump * ds_dx).T)
    return E, dE, table_part, extra

"""Timing -> motion -> energy: what each motor of the cell does and what the cell draws.

A timing x = (T_1..T_{N-1}, t_a) (no t_a for the robot alone) gives the table's
double-S motion (Eqs. 19-20), the robot's via-points in joint space (IK at the
table's position, by the via timing), the 434 spline through them, the link
torques from the plant, the motor torque, current, voltage and power (Eqs. 1-4),
and the energy: the robot's by Gauss-Legendre quadrature of Eq. 5 on every
segment, the table's by the closed form of Eq. 18/21. Every quantity can carry
its exact gradient with respect to x, for the optimiser.
"""

from __future__ import annotations

import dataclasses as dc
from functools import cached_property

import numpy as np

from drake_cell.cell import Cell
from drake_cell.drives import DriveModel, MotorSamples, motor_samples
from drake_cell.errors import UserError
from drake_cell.kinematics import ik_jacobian_inverse, inverse_kinematics, reach_excess
from drake_cell.peaks import segment_peaks
from drake_cell.quadrature import (
    gauss_legendre,
    nodes_on_pieces,
    piece_ends,
    pieces,
    sign_change_roots,
    velocity_roots,
)
from drake_cell.spline434 import Spline434, derivative_bases, evaluate_at, fit_434
from drake_cell.table_motion import DoubleS, LinearUnitModel, check_accel_time, table_energy

VIA_TIMINGS = ("paper", "synchronized")
# Exactly re-evaluated violations up to this (relative to each bound, or to a joint's range) count as within.
FEASIBILITY_TOLERANCE = 1e-6
TABLE_FORMULAS = ("corrected", "printed")


@dc.dataclass(frozen=True)
class Case:
    """Which study: robot alone or redundant cell, drives, via timing, and the table's formula."""

    robot_only: bool = False
    regenerative: bool = True
    via_timing: str = "paper"
    table_formula: str = "corrected"
    position_limits: bool = False  # the URDF's joint position limits as constraints (not in the paper's Eq. 22)

    def __post_init__(self):
        if self.via_timing not in VIA_TIMINGS:
            raise UserError(f"via timing '{self.via_timing}': expected one of {', '.join(VIA_TIMINGS)}")
        if self.table_formula not in TABLE_FORMULAS:
            raise UserError(f"table formula '{self.table_formula}': expected one of {', '.join(TABLE_FORMULAS)}")

    @property
    def label(self) -> str:
        return f"{'robot_only' if self.robot_only else 'redundant'}, {'regen' if self.regenerative else 'non_regen'}"


@dc.dataclass(frozen=True)
class Peaks:
    """Largest absolute values over the cycle, per SCARA joint (3,): motor side and joint side."""

    motor_torque_Nm: np.ndarray
    motor_power_W: np.ndarray
    speed: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray


@dc.dataclass(frozen=True)
class Evaluation:
    """The energy and the peaks of one timing."""

    case: Case
    segment_times_s: np.ndarray
    accel_time_s: float | None
    energy_per_motor_J: np.ndarray
    energy_table_J: float
    peaks: Peaks
    limits: Peaks
    via_q: np.ndarray
    joint_range: np.ndarray  # (2, 3) lowest and highest position of each joint over the cycle
    position_limits: np.ndarray  # (2, 3) the URDF's lower and upper limits (not a constraint of Eq. 22)

    @property
    def cycle_time_s(self) -> float:
        return float(np.sum(self.segment_times_s))

    @property
    def energy_robot_J(self) -> float:
        return float(np.sum(self.energy_per_motor_J))

    @property
    def energy_total_J(self) -> float:
        return self.energy_robot_J + self.energy_table_J

    def to_json_dict(self) -> dict:
        return {
            "cycle_time_s": self.cycle_time_s,
            "segment_times_s": self.segment_times_s.tolist(),
            "accel_time_s": self.accel_time_s,
            "case": dc.asdict(self.case),
            "energy_J": {
                "total": self.energy_total_J,
                "robot": self.energy_robot_J,
                "linear_unit": self.energy_table_J,
                "per_motor": self.energy_per_motor_J.tolist(),
            },
            "peak": _peaks_json(self.peaks),
            "limit": _peaks_json(self.limits),
            "joint_range": {"min": self.joint_range[0].tolist(), "max": self.joint_range[1].tolist()},
            "joint_position_limit": {
                "lower": self.position_limits[0].tolist(),
                "upper": self.position_limits[1].tolist(),
            },
        }

    @property
    def outside_position_limits(self) -> np.ndarray:
        """How far (rad, rad, m) each joint goes beyond its URDF limits over the cycle (0 where within,
        to FEASIBILITY_TOLERANCE of the joint's range)."""
        below = self.position_limits[0] - self.joint_range[0]
        above = self.joint_range[1] - self.position_limits[1]
        excess = np.maximum(below, above)
        span = self.position_limits[1] - self.position_limits[0]
        return np.where(excess > FEASIBILITY_TOLERANCE * span, excess, 0.0)


def _peaks_json(p: Peaks) -> dict:
    return {
        "motor_torque_Nm": p.motor_torque_Nm.tolist(),
        "motor_power_W": p.motor_power_W.tolist(),
        "joint_speed": p.speed.tolist(),
        "joint_acceleration": p.acceleration.tolist(),
        "joint_jerk": p.jerk.tolist(),
    }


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
        motor = MotorSamples(*(_last(getattr(self.motor, f.name), idx) for f in dc.fields(MotorSamples)))
        return Samples(self.seg[idx], self.s[idx], self.q[..., idx], motor, _last(self.d_q, idx))


def _last(a: np.ndarray | None, idx) -> np.ndarray | None:
    """``a`` indexed by ``idx`` along its last axis (None passes through)."""
    return None if a is None else a[..., idx]


class Evaluator:
    """Evaluates timings of one cell and case; the hot path of the optimiser."""

    def __init__(
        self, cell: Cell, case: Case, nodes_per_segment: int | None = None, nodes_per_piece: int | None = None
    ):
        self.cell, self.case = cell, case
        cfg = cell.config
        self.drive = DriveModel.from_cell(cell)
        lu = cfg.linear_unit
        self.linear_unit = LinearUnitModel(
            mass=cell.table_mass_kg,
            viscous=lu.viscous_friction_Ns_per_m,
            coulomb=lu.coulomb_friction_N,
            resistance=lu.resistance_ohm,
            force_constant=lu.force_constant_N_per_A,
            back_emf=lu.back_emf_Vs_per_m,
        )
        self.stroke = lu.stroke_m
        self.p_T = np.asarray(cfg.task.via_points_m, dtype=float)  # via-points in the table frame
        self.num_via = len(self.p_T)
        self.axis_W = np.asarray(cell.table_joint.translation_axis(), dtype=float)
        K = nodes_per_segment or cfg.numerics.solver_nodes_per_segment
        self.nodes = gauss_legendre(K)[0]
        self.piece_nodes, self.piece_weights = gauss_legendre(
            nodes_per_piece or cfg.numerics.quadrature_nodes_per_piece
        )
        self.num_vars = self.num_via - 1 + (0 if case.robot_only else 1)
        self._last_spline: tuple[tuple, Spline434] | None = None  # every sample of one timing shares it
        self._last_peaks: tuple[bytes, Peaks] | None = None
        self.fixed_via_q = None
        if case.robot_only or case.via_timing == "paper":  # the via-points do not move with the timing
            self.fixed_via_q = self.via_joint_positions(np.ones(self.num_vars))[0]
        lim = cfg.joint_limits
        self.limits = Peaks(
            motor_torque_Nm=self.drive.peak_torque[:, 0],
            motor_power_W=self.drive.peak_power[:, 0],
            speed=np.array([j.max_speed for j in lim]),
            acceleration=np.array([j.max_acceleration for j in lim]),
            jerk=np.array([j.max_jerk for j in lim]),
        )

    # ---- the timing ---------------------------------------------------------------
    def check_timing(self, segment_times, accel_time=None) -> np.ndarray:
        """The decision vector x of a timing; UserError on a wrong count or a non-physical value."""
        T = np.asarray(segment_times, dtype=float).ravel()
        if T.size != self.num_via - 1:
            raise UserError(
                f"segment times: expected {self.num_via - 1} values (N - 1 for {self.num_via} via-points), got {T.size}"
            )
        if not np.all(np.isfinite(T)) or np.any(T <= 0):
            raise UserError(f"segment times: expected positive values in s, got {T.tolist()}")
        if self.case.robot_only:
            return T
        if accel_time is None:
            accel_time = T.sum() / 3
        check_accel_time(float(T.sum()), float(accel_time))
        return np.append(T, accel_time)

    def table_motion(self, x: np.ndarray) -> DoubleS | None:
        """The table's double-S motion over the cycle (None for the robot alone)."""
        if self.case.robot_only:
            return None
        return DoubleS(self.stroke, float(np.sum(x[: self.num_via - 1])), float(x[-1]))

    def via_table_positions(self, x: np.ndarray, with_gradient: bool = False):
        """q4 at which each via-point is reached, by the via timing; and d q4 / dx (nvar, N)."""
        N = self.num_via
        d = np.zeros((self.num_vars, N))
        table = self.table_motion(x)
        if table is None:
            return np.zeros(N), d
        if self.case.via_timing == "paper":  # pick half at the start, place half at the end
            return np.where(np.arange(N) < N / 2, 0.0, self.stroke), d
        t_via = np.concatenate([[0.0], np.cumsum(x[: N - 1])])
        q4 = table.evaluate(t_via)
        if with_gradient:
            d_t, d_T, d_ta = table.position_partials(t_via)
            # t_k = sum_{i<k} T_i; the cycle time T = sum_i T_i
            d[: N - 1] = d_t[None, :] * (np.arange(N - 1)[:, None] < np.arange(N)[None, :]) + d_T[None, :]
            d[N - 1] = d_ta
        return q4, d

    def via_world_positions(self, x: np.ndarray, with_gradient: bool = False):
        """p_W of each via-point when the robot reaches it (N, 3), and d p_W / dx (nvar, N, 3)."""
        q4, d_q4 = self.via_table_positions(x, with_gradient)
        return self.p_T + q4[:, None] * self.axis_W, d_q4[:, :, None] * self.axis_W

    def via_joint_positions(self, x: np.ndarray, with_gradient: bool = False, strict: bool = True):
        """The via-points in joint space (N, 3) and their gradient (nvar, N, 3)."""
        if self.fixed_via_q is not None:  # they do not depend on the timing
            return self.fixed_via_q, np.zeros((self.num_vars, *self.fixed_via_q.shape)) if with_gradient else None
        p_W, d_p_W = self.via_world_positions(x, with_gradient)
        q = inverse_kinematics(p_W, self.cell.link_lengths, self.cell.config.task.elbow_sign, "via-point", strict)
        if not with_gradient:
            return q, None
        dq_dp = ik_jacobian_inverse(q, self.cell.link_lengths)  # (N, 3, 3)
        return q, np.einsum("nij,vnj->vni", dq_dp, d_p_W)

    def spline(self, x: np.ndarray, with_gradient: bool = False, strict: bool = True) -> Spline434:
        """The 434 spline of timing x (and the gradient of its coefficients); the last one is kept."""
        key = (np.asarray(x, dtype=float).tobytes(), strict)
        last = self._last_spline
        if last is not None and last[0] == key and (last[1].d_coeffs is not None or not with_gradient):
            return last[1]
        sp = self._fit_spline(x, with_gradient, strict)
        self._last_spline = (key, sp)
        return sp

    def _fit_spline(self, x: np.ndarray, with_gradient: bool, strict: bool) -> Spline434:
        q_via, d_q_via = self.via_joint_positions(x, with_gradient, strict)
        T = x[: self.num_via - 1]
        return fit_434(q_via, T, d_q_via if with_gradient else None, with_gradient=with_gradient)

    # ---- samples ------------------------------------------------------------------
    def samples(self, x: np.ndarray, s: np.ndarray, with_gradient: bool = False, strict: bool = True) -> Samples:
        """Joint motion and motor quantities at normalised times s ((K,) or (nseg, K)) of every segment.

        ``strict=False`` is the optimiser's mode: IK clamped at the edge of the reach instead of raising.
        The samples are ordered segment by segment.
        """
        return self.samples_at(x, *self.every_segment(s), with_gradient, strict)

    def every_segment(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points (segment, s) of normalised times s ((K,) shared, or (nseg, K)), segment by segment."""
        nseg = self.num_via - 1
        s = np.asarray(s, dtype=float)
        per = s.shape[-1]
        return np.repeat(np.arange(nseg), per), np.broadcast_to(s, (nseg, per)).ravel()

    def samples_at(
        self,
        x: np.ndarray,
        seg: np.ndarray,
        s: np.ndarray,
        with_gradient: bool = False,
        strict: bool = True,
        spline: Spline434 | None = None,
    ) -> Samples:
        """Joint motion and motor quantities at points (seg[n], s[n]): segment index and normalised time."""
        sp = spline or self.spline(x, with_gradient, strict)
        n, (nc, nj) = s.size, sp.coeffs.shape[1:]
        T = sp.durations[seg]
        orders = np.arange(4.0)
        # (n, 4, nc): d^d/dt^d of s^k, as d/dt = (1/T) d/ds; batched matmuls beat einsum here
        basis = derivative_bases(s, nc).transpose(2, 0, 1) * (T[:, None] ** -orders)[:, :, None]
        by_point = basis @ sp.coeffs[seg]  # (n, 4, nj)
        flat = np.ascontiguousarray(by_point.transpose(1, 2, 0))  # (4, nj, n)
        dyn = self.cell.dynamics
        tau = dyn.tau(flat[0], flat[1], flat[2])
        if not with_gradient:
            return Samples(seg, s, flat, motor_samples(self.drive, tau, flat[1]))
        nvar = self.num_vars
        d_by_point = (basis @ sp.d_coeffs[:, seg].transpose(1, 2, 0, 3).reshape(n, nc, nvar * nj)).reshape(
            n, 4, nvar, nj
        )
        d_by_point[np.arange(n), :, seg, :] -= orders[None, :, None] / T[:, None, None] * by_point  # T_seg^-d in d/dt^d
        d_flat = np.ascontiguousarray(d_by_point.transpose(1, 2, 3, 0))  # (4, nvar, nj, n)
        J = dyn.jacobians(flat[0], flat[1], flat[2])  # (3 wrt, 3 tau, 3 var, n)
        # d_tau[v, t] = sum over (wrt w, var j) of J[w, t, j] d_flat[w, v, j], as one batched matmul
        d_tau = (
            J.transpose(3, 1, 0, 2).reshape(n, nj, 3 * nj) @ d_flat[:3].transpose(3, 0, 2, 1).reshape(n, 3 * nj, nvar)
        ).transpose(2, 1, 0)
        motor = motor_samples(self.drive, tau, flat[1], d_tau, d_flat[1])
        return Samples(seg, s, flat, motor, d_flat)

    # ---- energy -------------------------------------------------------------------
    def velocity_pieces(self, sp: Spline434):
        """The instants (segment, s, joint) where a velocity changes sign, and the quadrature points
        (segment, s, weight) of the pieces they cut the segments into."""
        nseg = self.num_via - 1
        rest = self.drive.rest_speed * np.broadcast_to(sp.durations[:, None], (nseg, 3))  # d q / ds = T qd
        roots = velocity_roots(sp.coeffs, rest)
        return roots, nodes_on_pieces(*pieces(nseg, roots[0], roots[1]), self.piece_nodes, self.piece_weights)

    def robot_energy(self, x: np.ndarray, with_gradient: bool = False, strict: bool = True):
        """Per-motor energy (3,) by Eq. 5, regenerative or not; and its exact gradient (nvar, 3).

        Gauss-Legendre on the smooth pieces of every segment, cut where a joint's velocity
        or, without regeneration, a motor's power changes sign; the exact sign() and max().
        The gradient holds the moving cuts (Leibniz): where qd_j = 0, P_j jumps by the
        Coulomb term, and the cut moves with x.
        """
        E, dE, _ = self._robot_energy(x, with_gradient, strict, np.zeros(0))
        return E, dE

    def _robot_energy(self, x: np.ndarray, with_gradient: bool, strict: bool, grid: np.ndarray):
        """robot_energy, and the samples at ``grid`` ((K,) or (nseg, K), as samples()) from the same pass."""
        sp = self.spline(x, with_gradient, strict)
        nseg = self.num_via - 1
        (root_seg, root_s, root_joint), (seg, s, w) = self.velocity_pieces(sp)
        cut_seg, cut_s = root_seg, root_s
        burns = not self.case.regenerative
        if burns:  # cut where a motor's power changes sign too, then sample the final pieces

            def power_at(rs, ms):
                return self.samples_at(x, rs, ms, strict=strict, spline=sp).motor.power

            # The search sees the nodes and the pieces' ends (segment ends, velocity roots): a sign
            # change between a segment's last node and its end is a root too.
            probe_seg, probe_s = piece_ends(nseg, np.concatenate([seg, root_seg]), np.concatenate([s, root_s]))
            more_seg, more_s, _ = sign_change_roots(probe_seg, probe_s, power_at(probe_seg, probe_s), power_at)
            cut_seg, cut_s = np.concatenate([cut_seg, more_seg]), np.concatenate([cut_s, more_s])
            seg, s, w = nodes_on_pieces(*pieces(nseg, cut_seg, cut_s), self.piece_nodes, self.piece_weights)
        # One pass over the dynamics: the quadrature nodes, the velocity roots, the grid.
        grid_seg, grid_s = self.every_segment(grid)
        n, m = seg.size, root_seg.size
        every = self.samples_at(
            x, np.concatenate([seg, root_seg, grid_seg]), np.concatenate([s, root_s, grid_s]), with_gradient, strict, sp
        )
        sm, at = every.take(slice(0, n)), every.take(slice(n, n + m))

        def drawn(p):  # the power a drive draws from the supply, and its slope in p
            if not burns:
                return p, np.ones_like(p)
            return np.maximum(p, 0.0), (p > 0).astype(float)

        P, slope_P = drawn(sm.motor.power)
        wT = w * sp.durations[seg]
        E = P @ wT
        if not with_gradient:
            return E, None, every.take(slice(n + m, None))
        dE = (sm.motor.d_power * slope_P) @ wT  # (nvar, 3)
        np.add.at(dE, (seg,), (P * w).T)  # d/dT_i of the factor T_i
        if m:  # the cuts at qd_j = 0 move, and P_j jumps there (exact sign)
            k = np.arange(m)
            slope = at.q[2][root_joint, k] * sp.durations[root_seg]  # d qd / ds at the root
            ds_dx = -at.d_q[1][:, root_joint, k] / slope  # (nvar, m)
            tau_c = at.motor.torque[root_joint, k]  # sign(0) = 0: the torque without the Coulomb term
            d = self.drive
            R, kt, Fc = (v[root_joint, 0] for v in (d.resistance, d.torque_constant, d.coulomb))
            before = -np.sign(slope)  # sign(qd) just before the root; qd = 0 there, so P = R I^2
            jump = drawn(R * ((tau_c + Fc * before) / kt) ** 2)[0] - drawn(R * ((tau_c - Fc * before) / kt) ** 2)[0]
            np.add.at(dE.T, (root_joint,), (sp.durations[root_seg] * jump * ds_dx).T)
        return E, dE, every.take(slice(n + m, None))

    def reach_excess(self, x: np.ndarray, with_gradient: bool = False):
        """How far (m) each via-point lies outside the robot's reach when it is due (<= 0: reachable)."""
        p_W, d_p = self.via_world_positions(x, with_gradient)
        excess = reach_excess(p_W, self.cell.link_lengths)
        if not with_gradient:
            return excess, None
        r = np.hypot(p_W[:, 0], p_W[:, 1])
        dr = (p_W[:, 0] * d_p[:, :, 0] + p_W[:, 1] * d_p[:, :, 1]) / np.maximum(r, 1e-12)
        beyond = r >= np.max(self.cell.link_lengths)  # the outer bound is the nearer one, else the inner
        return excess, np.where(beyond, dr, -dr)

    def table_energy(self, x: np.ndarray) -> np.ndarray:
        """[E, dE/dT, dE/dt_a] of the table by the corrected (or printed) Eq. 21; zeros for the robot alone."""
        if self.case.robot_only:
            return np.zeros(3)
        T = float(np.sum(x[: self.num_via - 1]))
        return table_energy(self.linear_unit, self.stroke, T, float(x[-1]), self.case.table_formula == "printed")

    def energy(self, x: np.ndarray, with_gradient: bool = False, strict: bool = True):
        """Total energy E_robot + E_table (J) of the cost of Eq. 22, and its gradient (nvar,)."""
        E, g, _ = self.energy_and_samples(x, np.zeros(0), with_gradient, strict)
        return E, g

    def energy_and_samples(self, x: np.ndarray, s: np.ndarray, with_gradient: bool = True, strict: bool = True):
        """energy(), and samples(x, s) with the same gradients, from one pass over the dynamics."""
        E_m, dE_m, sm = self._robot_energy(x, with_gradient, strict, s)
        tab = self.table_energy(x)
        E = float(E_m.sum() + tab[0])
        if not with_gradient:
            return E, None, sm
        g = dE_m.sum(axis=1)
        if not self.case.robot_only:
            g[: self.num_via - 1] += tab[1]
            g[-1] += tab[2]
        return E, g, sm

    # ---- reporting ----------------------------------------------------------------
    @cached_property
    def check_nodes(self) -> np.ndarray:
        """A uniform grid of each segment, ends included, for the reported peaks (4x the quadrature nodes)."""
        return np.linspace(0.0, 1.0, 4 * len(self.nodes) + 1)

    def peaks(self, x: np.ndarray) -> Peaks:
        """Peak absolute values over the cycle with the exact model: on the check grid, refined between nodes.

        The last one is kept: a solve checks its answer's peaks, then reports them."""
        key = np.asarray(x, dtype=float).tobytes()
        if self._last_peaks is not None and self._last_peaks[0] == key:
            return self._last_peaks[1]
        grid = self.samples(x, self.check_nodes)
        peak, _ = segment_peaks(self, x, self.check_nodes, grid, with_gradient=False)
        top = np.abs(peak).max(axis=-1)  # (5, 3)
        out = Peaks(motor_torque_Nm=top[3], motor_power_W=top[4], speed=top[0], acceleration=top[1], jerk=top[2])
        self._last_peaks = (key, out)
        return out

    def evaluate(self, segment_times, accel_time: float | None = None) -> Evaluation:
        """Energy per motor and of the table, peaks and limits of one timing (exact sign and max)."""
        x = self.check_timing(segment_times, accel_time)
        E_m, _ = self.robot_energy(x)
        q_via, _ = self.via_joint_positions(x)
        return Evaluation(
            case=self.case,
            segment_times_s=x[: self.num_via - 1].copy(),
            accel_time_s=None if self.case.robot_only else float(x[-1]),
            energy_per_motor_J=E_m,
            energy_table_J=float(self.table_energy(x)[0]),
            peaks=self.peaks(x),
            limits=self.limits,
            via_q=q_via,
            joint_range=self.joint_range(x),
            position_limits=self.cell.position_limits,
        )

    def joint_range(self, x: np.ndarray) -> np.ndarray:
        """Lowest and highest position of each joint over the cycle (2, 3)."""
        ext, _ = self.position_extremes(x)
        return np.stack([ext[0].min(axis=-1), ext[1].max(axis=-1)])

    def position_extremes(self, x: np.ndarray, with_gradient: bool = False, strict: bool = True):
        """Lowest and highest position of each joint in each segment (2, 3, nseg), and d/dx (nvar, 2, 3, nseg).

        Exact: a joint's extremes are at the segment's ends or where its velocity changes sign; there
        qd = 0, so the extreme moves with x as q does at that fixed instant (the envelope theorem).
        """
        sp = self.spline(x, with_gradient, strict)
        nseg = self.num_via - 1
        (root_seg, root_s, root_joint), _ = self.velocity_pieces(sp)
        ends_seg, ends_s = self.every_segment(np.array([0.0, 1.0]))
        sm = self.samples_at(
            x, np.concatenate([ends_seg, root_seg]), np.concatenate([ends_s, root_s]), with_gradient, strict, sp
        )
        # Candidates (joint, segment, value, index of the sample): both ends for every joint, and the roots.
        m_ends, m = ends_seg.size, root_seg.size
        c_joint = np.concatenate([np.repeat(np.arange(3), m_ends), root_joint])
        c_seg = np.concatenate([np.tile(ends_seg, 3), root_seg])
        c_idx = np.concatenate([np.tile(np.arange(m_ends), 3), m_ends + np.arange(m)])
        c_val = sm.q[0][c_joint, c_idx]
        group = c_joint * nseg + c_seg
        ext = np.empty((2, 3 * nseg))
        pick = np.empty((2, 3 * nseg), dtype=int)
        for side, sign in ((0, 1.0), (1, -1.0)):  # lowest: smallest value first; highest: largest first
            order = np.lexsort((sign * c_val, group))
            first = order[np.r_[True, group[order][1:] != group[order][:-1]]]
            ext[side, group[first]], pick[side, group[first]] = c_val[first], first
        ext = ext.reshape(2, 3, nseg)
        if not with_gradient:
            return ext, None
        d = sm.d_q[0][:, c_joint[pick], c_idx[pick]]  # (nvar, 2, 3 nseg)
        return ext, d.reshape(-1, 2, 3, nseg)

    def profiles(self, x: np.ndarray, t: np.ndarray) -> dict[str, np.ndarray]:
        """Time series at absolute times t for plots and animation: q (n, 3), qd, qdd, qddd, motor, q4."""
        sp = self.spline(x)
        q = np.stack([evaluate_at(sp, t, d) for d in range(4)])  # (4, n, 3)
        tau = self.cell.dynamics.tau(q[0].T, q[1].T, q[2].T)
        motor = motor_samples(self.drive, tau, q[1].T)
        table = self.table_motion(x)
        q4 = np.zeros((3, len(t))) if table is None else np.stack([table.evaluate(t, d) for d in range(3)])
        return {
            "t": np.asarray(t, dtype=float),
            "q": q[0],
            "qd": q[1],
            "qdd": q[2],
            "qddd": q[3],
            "motor_torque": motor.torque.T,
            "motor_current": motor.current.T,
            "motor_voltage": motor.voltage.T,
            "motor_power": motor.power.T,
            "q4": q4[0],
            "q4d": q4[1],
            "q4dd": q4[2],
        }

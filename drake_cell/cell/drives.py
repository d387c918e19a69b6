"""The robot's drives, one a joint: motor torque, current, voltage and power (Eqs. 1-4), vectorised over samples.

Motor side (docs/design.md): tau_m = tau_joint / n + f_v n qd + F_c sign(qd), where
tau_joint comes from the plant's inverse dynamics (which already holds the
reflected rotor inertia n^2 J_m); I = tau_m / k_t (Eq. 2); V = R I + k_b n qd
(Eq. 3, no inductance); P = V I (Eq. 4).
"""

from __future__ import annotations

import dataclasses as dc
from functools import cached_property

import numpy as np

from drake_cell.cell.plant import Cell, RobotDynamics
from drake_cell.numerics.samples import JointSamples, MotorSamples, Samples


@dc.dataclass(frozen=True)
class DriveModel:
    """Per-motor numbers as column vectors (3, 1), so that they broadcast over samples (3, n)."""

    gear_ratio: np.ndarray
    viscous: np.ndarray
    coulomb: np.ndarray
    resistance: np.ndarray
    torque_constant: np.ndarray
    back_emf: np.ndarray
    peak_torque: np.ndarray
    peak_power: np.ndarray
    rest_speed: float  # |qd| at or below this counts as at rest: no Coulomb friction (rounding noise)

    @cached_property
    def friction_slope(self) -> np.ndarray:
        """f_v n: the motor torque's viscous term per joint speed (Eq. 1)."""
        return self.viscous * self.gear_ratio

    @cached_property
    def emf_slope(self) -> np.ndarray:
        """k_b n: the back-EMF per joint speed (Eq. 3)."""
        return self.back_emf * self.gear_ratio

    @classmethod
    def from_cell(cls, cell: Cell) -> DriveModel:
        ms = cell.config.motors

        def col(name: str) -> np.ndarray:
            return np.array([getattr(m, name) for m in ms], dtype=float)[:, None]

        return cls(
            gear_ratio=cell.gear_ratio[:, None],
            viscous=col("viscous_friction_Nms_per_rad"),
            coulomb=col("coulomb_friction_Nm"),
            resistance=col("resistance_ohm"),
            torque_constant=col("torque_constant_Nm_per_A"),
            back_emf=col("back_emf_Vs_per_rad"),
            peak_torque=col("peak_torque_Nm"),
            peak_power=col("peak_power_W"),
            rest_speed=cell.config.numerics.rest_speed,
        )


def rest_sign(qd: np.ndarray, rest_speed: float) -> np.ndarray:
    """sign(qd), 0 where |qd| <= rest_speed (a joint at rest, up to rounding)."""
    return np.where(np.abs(qd) > rest_speed, np.sign(qd), 0.0)


def motor_samples(
    drive: DriveModel,
    tau_joint: np.ndarray,
    qd: np.ndarray,
    d_tau_joint: np.ndarray | None = None,
    d_qd: np.ndarray | None = None,
) -> MotorSamples:
    """Eqs. 1-4 on all samples; with the derivatives of tau_joint and qd, also those of power and torque.

    d sign(qd) / dx is 0 wherever it exists: its jumps are handled where the energy is integrated. The power's
    gradient is taken straight from those of tau_joint and qd (dP = (2 R I + e) dI + k_b n I dqd, with dI = (dtau_j / n
    + f_v n dqd) / k_t): two products over the gradient's (variables x motors x samples) instead of seven.
    """
    n, slope = drive.gear_ratio, drive.friction_slope
    torque = tau_joint / n + slope * qd + drive.coulomb * rest_sign(qd, drive.rest_speed)
    current = torque / drive.torque_constant
    emf = drive.emf_slope * qd
    voltage = drive.resistance * current + emf
    power = voltage * current
    if d_tau_joint is None:
        return MotorSamples(torque, current, voltage, power)
    assert d_qd is not None  # given with d_tau_joint
    per_current = (2 * drive.resistance * current + emf) / drive.torque_constant  # dP / dI / k_t
    d_power = (per_current / n) * d_tau_joint
    d_power += (per_current * slope + drive.emf_slope * current) * d_qd
    return MotorSamples(torque, current, voltage, power, d_power, d_tau_joint, d_qd, (n, slope))


def drive_samples(drive: DriveModel, dynamics: RobotDynamics, js: JointSamples) -> Samples:
    """Link torques from the plant's compiled inverse dynamics (Eq. 1), then Eqs. 1-4 per motor, at the joint
    samples; with their gradients when the samples have them (chain rule through the dynamics' Jacobians)."""
    flat = js.q
    if js.d_q is None:
        return Samples(js.seg, js.s, flat, motor_samples(drive, dynamics.tau(flat[0], flat[1], flat[2]), flat[1]))
    d_flat = js.d_q
    tau, J = dynamics.tau_and_jacobians(flat[0], flat[1], flat[2])  # J: (3 wrt q, v, a; nj tau; nj var; n)
    # d_tau[v, t] = sum over (wrt w, var j) of J[w, t, j] d_flat[w, v, j], point by point (einsum's own loop beat
    # a batched matmul after transposes by 1.7 to 2.3 times, 60 to 560 points)
    d_tau = np.einsum("wtjn,wvjn->vtn", J, d_flat[:3])
    motor = motor_samples(drive, tau, flat[1], d_tau, d_flat[1])
    return Samples(js.seg, js.s, flat, motor, d_flat, js.slots)

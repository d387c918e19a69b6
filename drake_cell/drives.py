"""The SCARA's drives: motor torque, current, voltage and power (Eqs. 1-4), vectorised over samples.

Motor side (DESIGN.md): tau_m = tau_joint / n + f_v n qd + F_c sign(qd), where
tau_joint comes from the plant's inverse dynamics (which already holds the
reflected rotor inertia n^2 J_m); I = tau_m / k_t (Eq. 2); V = R I + k_b n qd
(Eq. 3, no inductance); P = V I (Eq. 4).
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from drake_cell.cell import Cell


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


@dc.dataclass(frozen=True)
class MotorSamples:
    """Motor torque (N m), current (A), voltage (V) and electric power (W) per motor: (3, n) each."""

    torque: np.ndarray
    current: np.ndarray
    voltage: np.ndarray
    power: np.ndarray
    d_torque: np.ndarray | None = None  # (nvar, 3, n) when gradients were asked for
    d_power: np.ndarray | None = None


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
    """Eqs. 1-4 on all samples; with the derivatives of tau_joint and qd, also those of torque and power.

    d sign(qd) / dx is 0 wherever it exists: its jumps are handled where the energy is integrated.
    """
    n = drive.gear_ratio
    torque = tau_joint / n + drive.viscous * n * qd + drive.coulomb * rest_sign(qd, drive.rest_speed)
    current = torque / drive.torque_constant
    emf = drive.back_emf * n * qd
    voltage = drive.resistance * current + emf
    power = voltage * current
    if d_tau_joint is None:
        return MotorSamples(torque, current, voltage, power)
    d_torque = d_tau_joint / n + drive.viscous * n * d_qd
    d_current = d_torque / drive.torque_constant
    d_power = (2 * drive.resistance * current + emf) * d_current + drive.back_emf * n * current * d_qd
    return MotorSamples(torque, current, voltage, power, d_torque, d_power)

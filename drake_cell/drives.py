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


def motor_samples(
    drive: DriveModel,
    tau_joint: np.ndarray,
    qd: np.ndarray,
    d_tau_joint: np.ndarray | None = None,
    d_qd: np.ndarray | None = None,
    sign_smoothing: float = 0.0,
) -> MotorSamples:
    """Eqs. 1-4 on all samples. With ``sign_smoothing`` > 0, sign(qd) ~ tanh(qd / sign_smoothing)."""
    n = drive.gear_ratio
    if sign_smoothing > 0:
        sgn = np.tanh(qd / sign_smoothing)
        dsgn = (1 - sgn**2) / sign_smoothing
    else:
        sgn, dsgn = np.sign(qd), 0.0
    torque = tau_joint / n + drive.viscous * n * qd + drive.coulomb * sgn
    current = torque / drive.torque_constant
    emf = drive.back_emf * n * qd
    voltage = drive.resistance * current + emf
    power = voltage * current
    if d_tau_joint is None:
        return MotorSamples(torque, current, voltage, power)
    d_torque = d_tau_joint / n + (drive.viscous * n + drive.coulomb * dsgn) * d_qd
    d_current = d_torque / drive.torque_constant
    d_power = (2 * drive.resistance * current + emf) * d_current + drive.back_emf * n * current * d_qd
    return MotorSamples(torque, current, voltage, power, d_torque, d_power)


def smooth_positive_part(p: np.ndarray, width: float) -> tuple[np.ndarray, np.ndarray]:
    """max(p, 0) ~ (p + sqrt(p^2 + w^2)) / 2 and its derivative (solver only; exact for |p| >> w)."""
    root = np.sqrt(p * p + width * width)
    return 0.5 * (p + root), 0.5 * (1 + p / root)

"""The linear unit: the symmetric double-S motion (Eqs. 19-20) and its energy (Eqs. 18, 21).

Velocity (Eq. 19, with the deceleration phase measured from T - t_a so that the
table stops exactly at H at time T):
    qd = v0/2 (1 - cos(pi t / t_a))              t in [0, t_a)
    qd = v0                                      t in [t_a, T - t_a)
    qd = v0/2 (1 + cos(pi (t - T + t_a) / t_a))  t in [T - t_a, T]
with v0 = H / (T - t_a) (Eq. 20).
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np
from pydrake.trajectories import Trajectory


@dc.dataclass(frozen=True)
class DoubleS:
    """Symmetric double-S rest-to-rest motion of stroke H (m) in time T (s), acceleration time t_a (s)."""

    stroke: float
    duration: float
    accel_time: float

    @property
    def cruise_speed(self) -> float:
        """v0 = H / (T - t_a), Eq. 20."""
        return self.stroke / (self.duration - self.accel_time)

    def _phase1(self, u: np.ndarray, order: int) -> np.ndarray:
        """Derivative `order` of the acceleration phase at time u in [0, t_a]."""
        v0, ta = self.cruise_speed, self.accel_time
        w = np.pi / ta
        if order == 0:
            return v0 / 2 * (u - np.sin(w * u) / w)
        if order == 1:
            return v0 / 2 * (1 - np.cos(w * u))
        if order == 2:
            return v0 / 2 * w * np.sin(w * u)
        return v0 / 2 * w**2 * np.cos(w * u)

    def evaluate(self, t: np.ndarray | float, order: int = 0) -> np.ndarray:
        """Position (order 0), velocity, acceleration or jerk (order 3) at times t, clamped to [0, T]."""
        T, ta, H, v0 = self.duration, self.accel_time, self.stroke, self.cruise_speed
        t = np.clip(np.asarray(t, dtype=float), 0.0, T)
        u = T - t  # time to go: the deceleration phase mirrors the acceleration phase
        accel = self._phase1(np.minimum(t, ta), order)
        decel = ((-1) ** (order + 1)) * self._phase1(np.minimum(u, ta), order)
        if order == 0:
            decel = H + decel
            cruise = v0 * (t - ta / 2)
        else:
            cruise = np.full_like(t, v0 if order == 1 else 0.0)
        return np.where(t < ta, accel, np.where(t > T - ta, decel, cruise))

    def position_partials(self, t: np.ndarray) -> np.ndarray:
        """d q4(t) / d(t, T, t_a) at times t: (3, len(t)), for via-points that follow the table."""
        T, ta, v0 = self.duration, self.accel_time, self.cruise_speed
        t = np.asarray(t, dtype=float)
        w = np.pi / ta
        dv0_dT, dv0_dta = -v0 / (T - ta), v0 / (T - ta)

        def phase1(u):  # value/v0, d/du, d/dta at fixed v0 of the acceleration phase
            shape = (u - np.sin(w * u) / w) / 2
            d_ta = (-np.sin(w * u) / np.pi + u / ta * np.cos(w * u)) / 2
            return shape, v0 * (1 - np.cos(w * u)) / 2, v0 * d_ta

        s1, d1_u, d1_ta = phase1(np.minimum(t, ta))
        u = np.maximum(T - t, 0.0)
        s3, d3_u, d3_ta = phase1(np.minimum(u, ta))
        acc = np.stack([d1_u, s1 * dv0_dT, s1 * dv0_dta + d1_ta])
        cruise = np.stack([np.full_like(t, v0), (t - ta / 2) * dv0_dT, (t - ta / 2) * dv0_dta - v0 / 2])
        # q = H - v0 s3(T - t): d/dt = +d3_u, d/dT = -d3_u - s3 dv0/dT, d/dta = -(s3 dv0/dta + d3_ta)
        dec = np.stack([d3_u, -d3_u - s3 * dv0_dT, -(s3 * dv0_dta + d3_ta)])
        return np.where(t < ta, acc, np.where(t > T - ta, dec, cruise))


@dc.dataclass(frozen=True)
class LinearUnitModel:
    """The numbers of Eq. 6-7: moving mass m, friction f_v, F_c, resistance R, k_t, k_b."""

    mass: float
    viscous: float
    coulomb: float
    resistance: float
    force_constant: float
    back_emf: float


def table_energy(lu: LinearUnitModel, H: float, T: float, ta: float, printed: bool = False) -> np.ndarray:
    """Energy (J) of the double-S motion and its gradient: [E, dE/dT, dE/dt_a].

    Corrected Eq. 21 (derived from Eq. 6-7 integrated over [0, T]):
      E = (R f_v^2 / k_t^2 + k_b f_v / k_t) (T - 5 t_a / 4) v0^2 + (2 R f_v / k_t^2 + k_b / k_t) F_c H
          + R F_c^2 T / k_t^2 + (R pi^2 / t_a) (m v0 / (2 k_t))^2.
    With ``printed``, the paper's Eq. 21 as printed (f_v for f_v^2, F_c for F_c^2, no pi^2).
    """
    # numpy scalars: an extreme preset (k_t = 1e-300) gives inf, reported as not finite, not a ZeroDivisionError
    m, fv, Fc, R, kt, kb = map(
        np.float64, (lu.mass, lu.viscous, lu.coulomb, lu.resistance, lu.force_constant, lu.back_emf)
    )
    v0 = H / (T - ta)
    dv0_dT, dv0_dta = -v0 / (T - ta), v0 / (T - ta)
    fv_term = (R / kt**2 * fv + kb / kt) * fv if not printed else fv * (R / kt**2 + kb / kt)
    fc_T = R / kt**2 * (Fc**2 if not printed else Fc)
    acc_c = R * (np.pi**2 if not printed else 1.0) * (m / (2 * kt)) ** 2
    const = (2 * R / kt**2 * fv + kb / kt) * Fc * H
    E = fv_term * (T - 1.25 * ta) * v0**2 + const + fc_T * T + acc_c * v0**2 / ta
    dE_dT = fv_term * (v0**2 + (T - 1.25 * ta) * 2 * v0 * dv0_dT) + fc_T + acc_c * 2 * v0 * dv0_dT / ta
    dE_dta = fv_term * (-1.25 * v0**2 + (T - 1.25 * ta) * 2 * v0 * dv0_dta) + acc_c * (
        2 * v0 * dv0_dta / ta - v0**2 / ta**2
    )
    return np.array([E, dE_dT, dE_dta])


def table_power(lu: LinearUnitModel, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """Instantaneous electric power (W) of the linear unit, Eq. 7 (with f_v^2, F_c^2): V I."""
    force = lu.mass * qdd + lu.viscous * qd + lu.coulomb * np.sign(qd)
    current = force / lu.force_constant
    return (lu.resistance * current + lu.back_emf * qd) * current


class DoubleSTrajectory(Trajectory):
    """The table's double-S motion q4(t) as a Drake Trajectory (1 x 1), with exact derivatives up to jerk."""

    def __init__(self, motion: DoubleS):
        Trajectory.__init__(self)
        self.motion = motion

    def do_rows(self) -> int:
        return 1

    def do_cols(self) -> int:
        return 1

    def do_start_time(self) -> float:
        return 0.0

    def do_end_time(self) -> float:
        return self.motion.duration

    def do_value(self, t: float) -> np.ndarray:
        return np.array([[float(self.motion.evaluate(t, 0))]])

    def do_has_derivative(self) -> bool:
        return True

    def DoEvalDerivative(self, t: float, order: int) -> np.ndarray:
        if order > 3:
            raise ValueError(f"the double-S motion has derivatives up to order 3 (jerk), not {order}")
        return np.array([[float(self.motion.evaluate(t, order))]])

    def DoClone(self) -> DoubleSTrajectory:
        return DoubleSTrajectory(self.motion)


def table_power_partials(lu: LinearUnitModel, m: DoubleS, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The linear unit's electric power P(t) (Eq. 7) of the double-S motion at times t, and its partial
    derivatives (3, n) with respect to (t, T, t_a) at fixed stroke; for a shared DC bus, whose energy
    integrates the table's power together with the robot's."""
    T, ta, v0 = m.duration, m.accel_time, m.cruise_speed
    t = np.asarray(t, dtype=float)
    w = np.pi / ta
    dv0 = np.array([0.0, -v0 / (T - ta), v0 / (T - ta)])  # d v0 / d(t, T, t_a)
    # Acceleration phase at u = t, deceleration phase mirrored at u = T - t; du/d(t, T, t_a) per phase.
    decel = t > T - ta
    u = np.where(t < ta, t, np.where(decel, T - t, 0.0))
    du = np.where(decel, np.array([[-1.0], [1.0], [0.0]]), np.array([[1.0], [0.0], [0.0]]))
    mirror = np.where(decel, -1.0, 1.0)  # the acceleration's sign
    ramp = (t < ta) | decel
    sin, cos = np.sin(w * u), np.cos(w * u)
    g = (1 - cos) / 2
    v = np.where(ramp, v0 * g, v0)
    a = np.where(ramp, mirror * v0 * w * sin / 2, 0.0)
    dw = np.array([0.0, 0.0, -w / ta])[:, None]
    # v = v0 g(w u): dv = dv0 g + v0 sin(w u) / 2 (w du + u dw); a = mirror v0 w sin(w u) / 2
    dv = np.where(ramp, dv0[:, None] * g + v0 * sin / 2 * (w * du + u * dw), dv0[:, None])
    da = np.where(
        ramp,
        mirror * (dv0[:, None] * w * sin / 2 + v0 / 2 * (dw * sin + w * cos * (w * du + u * dw))),
        0.0,
    )
    current = (lu.mass * a + lu.viscous * v + lu.coulomb * np.sign(v)) / lu.force_constant
    power = (lu.resistance * current + lu.back_emf * v) * current
    d_current = (lu.mass * da + lu.viscous * dv) / lu.force_constant
    d_power = (2 * lu.resistance * current + lu.back_emf * v) * d_current + lu.back_emf * current * dv
    return power, d_power

"""The linear unit: the double-S motion (Eqs. 19-20, deceleration measured from T - t_a) and its
energy (corrected Eq. 21) against a numerical integral of the instantaneous power derived here."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import minimize_scalar

from drake_cell.errors import DrakeCellError
from drake_cell.timing import check_accel_time
from drake_cell.trajectories.double_s import DoubleS, LinearUnitModel, table_energy

H = 0.8  # stroke, docs/design.md
CASES = [(0.8, 2.2, 2.2 / 3), (0.8, 3.0, 1.5), (0.8, 3.0, 0.05), (0.5, 1.0, 0.2), (1.3, 4.0, 0.01)]

# Paper Table 2 (R assumed 3 ohm, docs/design.md), and an exaggerated-friction unit in which every term of
# Eq. 7 weighs (with the paper's tiny f_v and F_c, typos in their terms would hide below 1e-6).
PAPER_LU = LinearUnitModel(mass=5.18, viscous=1e-3, coulomb=2e-2, resistance=3.0, force_constant=3.12, back_emf=3.1)
ROUGH_LU = LinearUnitModel(mass=5.18, viscous=7.0, coulomb=4.0, resistance=3.0, force_constant=3.12, back_emf=3.1)


def velocity(t, H, T, ta):
    """Eq. 19-20 written here, with the deceleration phase measured from T - t_a."""
    v0, w = H / (T - ta), np.pi / ta
    t = np.asarray(t, dtype=float)
    return np.where(
        t < ta,
        v0 / 2 * (1 - np.cos(w * t)),
        np.where(t <= T - ta, v0, v0 / 2 * (1 + np.cos(w * (t - (T - ta))))),
    )


def acceleration(t, H, T, ta):
    v0, w = H / (T - ta), np.pi / ta
    t = np.asarray(t, dtype=float)
    return np.where(
        t < ta, v0 / 2 * w * np.sin(w * t), np.where(t <= T - ta, 0.0, -v0 / 2 * w * np.sin(w * (t - (T - ta))))
    )


def power(t, lu, H, T, ta):
    """Eqs. 2, 3, 4, 6 from first principles: F = m qdd + f_v qd + F_c sign(qd), I = F/k_t, V = R I + k_b qd."""
    qd, qdd = velocity(t, H, T, ta), acceleration(t, H, T, ta)
    F = lu.mass * qdd + lu.viscous * qd + lu.coulomb * np.sign(qd)
    current = F / lu.force_constant
    return (lu.resistance * current + lu.back_emf * qd) * current


def integral_energy(lu, H, T, ta) -> float:
    pts = sorted({ta, T - ta})
    val, err = quad(power, 0.0, T, args=(lu, H, T, ta), points=pts, epsabs=1e-13, epsrel=1e-13, limit=500)
    return val


@pytest.mark.parametrize("H_, T, ta", CASES)
def test_double_s_motion(H_, T, ta):
    m = DoubleS(H_, T, ta)
    # rest at both ends, stops exactly at H at T
    assert m.evaluate(0.0, 0) == pytest.approx(0.0, abs=1e-15)
    assert m.evaluate(T, 0) == pytest.approx(H_, rel=1e-14)
    for d in (1, 2):
        assert abs(m.evaluate(0.0, d)) < 1e-12 and abs(m.evaluate(T, d)) < 1e-12
    assert m.cruise_speed == pytest.approx(H_ / (T - ta), rel=1e-15)
    t = np.linspace(0.0, T, 2001)
    # the velocity and acceleration are Eq. 19 and its derivative
    np.testing.assert_allclose(m.evaluate(t, 1), velocity(t, H_, T, ta), rtol=0, atol=1e-12)
    np.testing.assert_allclose(m.evaluate(t, 2), acceleration(t, H_, T, ta), rtol=0, atol=1e-9)
    # the position is the integral of the velocity
    tq = np.linspace(0.0, T, 23)
    pos = [
        quad(velocity, 0, tk, args=(H_, T, ta), points=[p for p in (ta, T - ta) if p < tk], epsabs=1e-14)[0]
        for tk in tq
    ]
    np.testing.assert_allclose(m.evaluate(tq, 0), pos, rtol=0, atol=1e-11)
    # each order is the numerical derivative of the one below (away from the phase boundaries,
    # where the acceleration has a kink and the jerk a jump)
    h = 1e-6 * T
    ti = np.linspace(h, T - h, 997)
    for d in (0, 1, 2):
        fd = (m.evaluate(ti + h, d) - m.evaluate(ti - h, d)) / (2 * h)
        ok = np.ones_like(ti, bool) if d < 1 else (np.abs(ti - ta) > 2 * h) & (np.abs(ti - (T - ta)) > 2 * h)
        scale = np.abs(m.evaluate(ti, d + 1)).max()
        np.testing.assert_allclose(m.evaluate(ti[ok], d + 1), fd[ok], rtol=0, atol=1e-6 * scale)
    # symmetric: q(T - t) = H - q(t), qd even, qdd odd about T/2
    np.testing.assert_allclose(m.evaluate(T - t, 0), H_ - m.evaluate(t, 0), atol=1e-12)
    np.testing.assert_allclose(m.evaluate(T - t, 1), m.evaluate(t, 1), atol=1e-12)
    np.testing.assert_allclose(m.evaluate(T - t, 2), -m.evaluate(t, 2), atol=1e-9)
    # monotone rest-to-rest
    assert np.all(np.diff(m.evaluate(t, 0)) >= -1e-15)


def test_accel_time_bounds():
    check_accel_time(3.0, 1.5)
    check_accel_time(3.0, 1e-3)
    for bad in (0.0, -0.1, 1.6):
        with pytest.raises(DrakeCellError, match="t_a"):
            check_accel_time(3.0, bad)


@pytest.mark.parametrize("lu", [PAPER_LU, ROUGH_LU], ids=["paper", "rough"])
@pytest.mark.parametrize("H_, T, ta", CASES)
def test_corrected_eq21_equals_integral_of_power(lu, H_, T, ta):
    E = table_energy(lu, H_, T, ta)
    ref = integral_energy(lu, H_, T, ta)
    print(f"{lu is PAPER_LU and 'paper' or 'rough'} H={H_} T={T} ta={ta:.4g}: Eq21={E[0]:.9g} integral={ref:.9g}")
    assert E[0] == pytest.approx(ref, rel=1e-6)
    # gradient entries against central finite differences of the closed form
    h = 1e-6 * ta
    dT = (table_energy(lu, H_, T + h, ta)[0] - table_energy(lu, H_, T - h, ta)[0]) / (2 * h)
    dta = (table_energy(lu, H_, T, ta + h)[0] - table_energy(lu, H_, T, ta - h)[0]) / (2 * h)
    assert E[1] == pytest.approx(dT, rel=1e-6, abs=1e-8 * abs(E[0]) / T)
    assert E[2] == pytest.approx(dta, rel=1e-6, abs=1e-8 * abs(E[0]) / ta)


@pytest.mark.parametrize("H_, T, ta", CASES)
def test_printed_eq21_is_far_from_the_integral(H_, T, ta):
    """The printed Eq. 21 (no pi^2 on the acceleration term, f_v for f_v^2, F_c for F_c^2) is off by ~90 %."""
    printed = table_energy(PAPER_LU, H_, T, ta, printed=True)[0]
    ref = integral_energy(PAPER_LU, H_, T, ta)
    rel = (printed - ref) / ref
    print(f"H={H_} T={T} ta={ta:.4g}: printed Eq.21 = {printed:.6g} J, integral = {ref:.6g} J, rel diff {rel:+.4f}")
    assert abs(rel) > 0.5
    # measured: the acceleration term dominates, so printed ~ integral / pi^2 (rel ~ -0.90)
    assert -0.91 < rel < -0.80


def test_position_partials_match_finite_differences():
    for H_, T, ta in CASES:
        m = DoubleS(H_, T, ta)
        t = np.concatenate([np.linspace(0, T, 41), [0.5 * ta, T - 0.5 * ta, 0.5 * T]])
        t = t[(np.abs(t - ta) > 1e-4) & (np.abs(t - (T - ta)) > 1e-4)]  # not on a phase boundary
        P = m.position_partials(t)
        assert P.shape == (3, len(t))
        h = 1e-7
        d_t = (m.evaluate(t + h) - m.evaluate(t - h)) / (2 * h)
        d_t[0], d_t[-1] = m.evaluate(t[[0, -1]], 1)  # at the ends the position is clamped
        # at fixed absolute time t; at t = T itself the table ends at H whatever T: use t < T there
        d_T = (DoubleS(H_, T + h, ta).evaluate(t) - DoubleS(H_, T - h, ta).evaluate(t)) / (2 * h)
        d_ta = (DoubleS(H_, T, ta + h).evaluate(t) - DoubleS(H_, T, ta - h).evaluate(t)) / (2 * h)
        inner = t < T
        np.testing.assert_allclose(P[0], d_t, rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(P[1][inner], d_T[inner], rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(P[2], d_ta, rtol=1e-6, atol=1e-7)


def test_ta_third_of_T_minimises_the_acceleration_term():
    """Acceleration term (R m^2 / k_t^2) integral(qdd^2): minimal at t_a = T/3 (paper Fig. 9)."""
    T = 2.5
    lu0 = LinearUnitModel(mass=5.18, viscous=0.0, coulomb=0.0, resistance=3.0, force_constant=3.12, back_emf=3.1)

    def acc_integral(ta):  # independent: quadrature of qdd^2 of Eq. 19
        return quad(lambda t: acceleration(t, H, T, ta) ** 2, 0, T, points=[ta, T - ta], epsabs=1e-12)[0]

    opt_int = minimize_scalar(acc_integral, bounds=(0.05, T / 2), method="bounded", options={"xatol": 1e-8})
    opt_closed = minimize_scalar(
        lambda ta: table_energy(lu0, H, T, ta)[0], bounds=(0.05, T / 2), method="bounded", options={"xatol": 1e-8}
    )
    print(f"argmin integral(qdd^2) = {opt_int.x:.6f}, argmin Eq.21 acc term = {opt_closed.x:.6f}, T/3 = {T / 3:.6f}")
    assert opt_int.x == pytest.approx(T / 3, abs=1e-5)
    assert opt_closed.x == pytest.approx(T / 3, abs=1e-5)
    # the closed-form gradient vanishes there
    assert abs(table_energy(lu0, H, T, T / 3)[2]) < 1e-10 * table_energy(lu0, H, T, T / 3)[0]

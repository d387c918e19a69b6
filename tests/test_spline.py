"""The '434' spline (paper Section 3, Cook and Ho, ref. 27) against its defining conditions and an
independent 4-3-4 solve in absolute local time."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import evaluate_at

from drake_cell.trajectories.spline434 import fit_434

NJ = 3
TOL = 1e-9


def random_problem(rng: np.random.Generator, N: int):
    via = rng.uniform(-1.5, 1.5, (N, NJ))
    T = rng.uniform(0.2, 2.0, N - 1)
    return via, T


def expected_degrees(N: int) -> list[int]:
    return [5] if N == 2 else [4] + [3] * (N - 3) + [4]


@pytest.mark.parametrize("N", [2, 3, 4, 6, 8])
def test_spline_conditions(rng, N):
    via, T = random_problem(rng, N)
    sp = fit_434(via, T)
    pp = sp.to_piecewise_polynomial()
    breaks = np.concatenate([[0.0], np.cumsum(T)])
    np.testing.assert_allclose(pp.get_segment_times(), breaks, rtol=0, atol=1e-14)
    scale = max(1.0, np.abs(via).max())

    def seg_eval(i: int, tau: float, d: int) -> np.ndarray:
        """d-th derivative of segment i at its local time tau (0..T_i), from its pydrake polynomials."""
        return np.array([pp.getPolynomial(i, j, 0).EvaluateUnivariate(tau, d) for j in range(NJ)])

    # Interpolates every via-point (at the break, and from both neighbouring segments).
    for k in range(N):
        np.testing.assert_allclose(pp.value(breaks[k])[:, 0], via[k], rtol=0, atol=TOL * scale)
        if k > 0:
            np.testing.assert_allclose(seg_eval(k - 1, T[k - 1], 0), via[k], rtol=0, atol=TOL * scale)
        if k < N - 1:
            np.testing.assert_allclose(seg_eval(k, 0.0, 0), via[k], rtol=0, atol=TOL * scale)
    # C2 at interior via-points: left and right limits of q, qd, qdd agree.
    for k in range(1, N - 1):
        for d in range(3):
            left, right = seg_eval(k - 1, T[k - 1], d), seg_eval(k, 0.0, d)
            tol = TOL * scale / min(T[k - 1], T[k]) ** d * 10
            np.testing.assert_allclose(left, right, rtol=0, atol=tol, err_msg=f"via {k + 1}, order {d}")
        # and, through the PiecewisePolynomial itself, just before and after the break
        eps = 1e-7
        for d in range(3):
            left = pp.EvalDerivative(breaks[k] - eps, d)[:, 0]
            right = pp.EvalDerivative(breaks[k] + eps, d)[:, 0]
            np.testing.assert_allclose(left, right, rtol=0, atol=1e-4 * scale / T.min() ** (d + 1))
    # Rest at both ends.
    for t in (breaks[0], breaks[-1]):
        for d in (1, 2):
            np.testing.assert_allclose(pp.EvalDerivative(t, d)[:, 0], 0.0, atol=TOL * scale / T.min() ** d)
    # Degrees: quartic first and last, cubic inside (quintic for a single segment).
    deg = expected_degrees(N)
    for i, dg in enumerate(deg):
        assert np.all(sp.coeffs[i, dg + 1 :] == 0.0), f"segment {i}: degree above {dg}"
        assert np.all(np.abs(sp.coeffs[i, dg]) > 1e-12), f"segment {i}: degree below {dg}"
        for j in range(NJ):  # the PiecewisePolynomial's own coefficients (pydrake keeps zero terms)
            c = np.asarray(pp.getPolynomial(i, j, 0).GetCoefficients())
            assert np.all(c[dg + 1 :] == 0.0) and abs(c[dg]) > 0.0


def test_single_segment_is_the_rest_to_rest_quintic(rng):
    """N = 2: q = q0 + (q1 - q0)(10 s^3 - 15 s^4 + 6 s^5), the unique quintic with rest at both ends."""
    via, T = random_problem(rng, 2)
    sp = fit_434(via, T)
    t = np.linspace(0, T[0], 51)
    s = t / T[0]
    expected = via[0] + (via[1] - via[0]) * (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
    np.testing.assert_allclose(evaluate_at(sp, t, 0), expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("N", [3, 4, 6, 8])
def test_jerk_is_derivative_of_acceleration(rng, N):
    via, T = random_problem(rng, N)
    sp = fit_434(via, T)
    pp = sp.to_piecewise_polynomial()
    breaks = sp.breaks
    h = 1e-5
    for i in range(N - 1):
        for s in (0.13, 0.5, 0.87):
            t = breaks[i] + s * T[i]
            jerk = pp.EvalDerivative(t, 3)[:, 0]
            fd = (pp.EvalDerivative(t + h, 2) - pp.EvalDerivative(t - h, 2))[:, 0] / (2 * h)
            np.testing.assert_allclose(jerk, fd, rtol=1e-6, atol=1e-6 * np.abs(jerk).max())
            # the same from the derivative of the segment's pydrake Polynomial (local time)
            poly = [pp.getPolynomial(i, j, 0).Derivative(3).EvaluateUnivariate(t - breaks[i]) for j in range(NJ)]
            np.testing.assert_allclose(jerk, poly, rtol=1e-12, atol=1e-12 * np.abs(jerk).max())


@pytest.mark.parametrize("N", [2, 4, 6])
def test_sample_and_evaluate_at_agree_with_piecewise_polynomial(rng, N):
    via, T = random_problem(rng, N)
    sp = fit_434(via, T)
    pp = sp.to_piecewise_polynomial()
    s = np.linspace(0.0, 1.0, 7)
    t_rand = np.sort(rng.uniform(0, sp.breaks[-1], 40))
    for d in range(4):
        samp = sp.sample(s, d)  # (nseg, len(s), nj)
        for i in range(N - 1):
            for n, sn in enumerate(s):
                # evaluate inside the segment: at sn = 1 approach the break from the left side
                t = sp.breaks[i] + sn * T[i] - (1e-13 if sn == 1.0 and d == 3 else 0.0)
                ref = pp.EvalDerivative(t, d)[:, 0]
                np.testing.assert_allclose(samp[i, n], ref, rtol=1e-9, atol=1e-9 * max(1, np.abs(ref).max()))
        ev = evaluate_at(sp, t_rand, d)
        ref = np.stack([pp.EvalDerivative(t, d)[:, 0] for t in t_rand])
        np.testing.assert_allclose(ev, ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())


def cook_ho_434(via: np.ndarray, T: np.ndarray) -> list[np.ndarray]:
    """Cook and Ho's 4-3-4 through 4 points, solved here in absolute local time tau in [0, T_i].

    Unknowns: quartic c0..c4 (segment 1), cubic d0..d3 (2), quartic e0..e4 (3): 14 per joint.
    Returns the coefficient vectors of each segment in powers of tau, for every joint (nc, nj).
    """
    T1, T2, T3 = T

    def row(seg: int, tau: float, order: int) -> np.ndarray:
        offs, ncs = (0, 5, 9), (5, 4, 5)
        r = np.zeros(14)
        for k in range(order, ncs[seg]):
            r[offs[seg] + k] = np.prod(np.arange(k - order + 1, k + 1)) * tau ** (k - order)
        return r

    A, b = [], []
    for d, val in ((0, via[0]), (1, 0 * via[0]), (2, 0 * via[0])):  # start at rest
        A.append(row(0, 0.0, d))
        b.append(val)
    A.append(row(0, T1, 0))  # lift-off point
    b.append(via[1])
    A.append(row(1, 0.0, 0))
    b.append(via[1])
    A.append(row(1, T2, 0))  # set-down point
    b.append(via[2])
    A.append(row(2, 0.0, 0))
    b.append(via[2])
    for d, val in ((0, via[3]), (1, 0 * via[0]), (2, 0 * via[0])):  # end at rest
        A.append(row(2, T3, d))
        b.append(val)
    for d in (1, 2):  # velocity and acceleration continuity at both interior points
        A.append(row(0, T1, d) - row(1, 0.0, d))
        b.append(0 * via[0])
        A.append(row(1, T2, d) - row(2, 0.0, d))
        b.append(0 * via[0])
    c = np.linalg.solve(np.array(A), np.array(b))
    return [c[0:5], c[5:9], c[9:14]]


def test_four_points_equal_cook_and_ho_434(rng):
    for _ in range(5):
        via, T = random_problem(rng, 4)
        sp = fit_434(via, T)
        ref = cook_ho_434(via, T)
        for i in range(3):
            nc = ref[i].shape[0]
            # normalised a_k (powers of s = tau / T_i) -> c_k = a_k / T_i^k (powers of tau)
            ours = sp.coeffs[i, :nc] / T[i] ** np.arange(nc)[:, None]
            np.testing.assert_allclose(ours, ref[i], rtol=1e-9, atol=1e-9 * np.abs(ref[i]).max())
            assert np.all(sp.coeffs[i, nc:] == 0.0)
        t = np.linspace(0, sp.breaks[-1], 301)
        seg = np.clip(np.searchsorted(sp.breaks, t, side="right") - 1, 0, 2)
        q_ref = np.stack(
            [np.polynomial.polynomial.polyval(t[n] - sp.breaks[seg[n]], ref[seg[n]]) for n in range(len(t))]
        )
        np.testing.assert_allclose(evaluate_at(sp, t, 0), q_ref, rtol=0, atol=1e-9)


@pytest.mark.parametrize("N", [2, 3, 6])
def test_coefficient_gradient_matches_finite_differences(rng, N):
    via, T = random_problem(rng, N)
    direction = rng.normal(size=(N, NJ))  # an extra variable x_N moves the via-points along this
    d_via = np.zeros((N, N, NJ))
    d_via[N - 1] = direction
    sp = fit_434(via, T, d_via, with_gradient=True)
    assert sp.d_coeffs.shape == (N, N - 1, sp.coeffs.shape[1], NJ)
    h = 1e-6
    scale = max(1.0, np.abs(sp.coeffs).max())
    if N == 2:  # the normalised quintic does not depend on T: the gradient wrt T must vanish
        np.testing.assert_allclose(sp.d_coeffs[0], 0.0, atol=1e-12)
    for v in range(N - 1):
        dT = np.zeros(N - 1)
        dT[v] = h
        fd = (fit_434(via, T + dT).coeffs - fit_434(via, T - dT).coeffs) / (2 * h)
        np.testing.assert_allclose(sp.d_coeffs[v], fd, rtol=1e-6, atol=1e-6 * scale)
    fd = (fit_434(via + h * direction, T).coeffs - fit_434(via - h * direction, T).coeffs) / (2 * h)
    np.testing.assert_allclose(sp.d_coeffs[N - 1], fd, rtol=1e-6, atol=1e-7 * scale)
    # Without d_via_q: only the durations are variables.
    sp2 = fit_434(via, T, with_gradient=True)
    np.testing.assert_allclose(sp2.d_coeffs, sp.d_coeffs[: N - 1], rtol=1e-12, atol=1e-14)

"""The root finders that cut the energy's pieces (velocity and power sign changes), on functions with known roots."""

from __future__ import annotations

import numpy as np

from drake_cell.numerics.quadrature import sign_change_roots, unit_roots, velocity_roots


class Counted:
    """f(seg, s) for rows of functions of s, counting the calls."""

    def __init__(self, *fns):
        self.fns, self.calls = fns, 0

    def __call__(self, seg, s):
        self.calls += 1
        return np.stack([fn(s) for fn in self.fns])


def _roots(fn_rows, s):
    f = Counted(*fn_rows)
    seg = np.zeros(s.size, dtype=int)
    rs, root, row = sign_change_roots(seg, s, f(seg, s), f)
    return root, row, f.calls - 1


def test_simple_roots_to_rounding_in_a_few_calls():
    """cos and a cubic, bracketed by a coarse grid: every root to |f| <= 1e-9 in at most 4 calls."""
    s = np.linspace(0.0, 1.0, 9)
    rows = (lambda s: np.cos(7 * s), lambda s: (s - 0.3) * (s - 0.61) * (s + 2))
    root, row, calls = _roots(rows, s)
    exact = {0: [np.pi / 14, 3 * np.pi / 14], 1: [0.3, 0.61]}
    for r in (0, 1):
        np.testing.assert_allclose(np.sort(root[row == r]), exact[r], atol=1e-9)
    print(f"{root.size} roots in {calls} calls")
    assert calls <= 4


def test_a_jump_through_zero_is_found_by_the_bracket_width():
    """A sign change by a jump (f = +1 left of 0.4, -1e-8 right of it): the bracket closes on the jump."""
    s = np.linspace(0.0, 1.0, 5)
    root, _, calls = _roots((lambda s: np.where(s < 0.4, 1.0, -1e-8),), s)
    assert root.size == 1 and abs(root[0] - 0.4) < 1e-11
    # No secant helps at a jump, but every step at least halves the bracket (its midpoint is evaluated):
    # from the grid's 0.25 to the 1e-12 width (measured: 36 calls, the iteration cap is 40).
    assert calls <= np.ceil(np.log2(0.25 / 1e-12))


def test_two_roots_of_a_shallow_dip_between_two_points():
    """f = (s - 0.5)^2 - 1e-6 dips below zero between two grid points: both roots, 0.5 -+ 1e-3."""
    s = np.linspace(0.0, 1.0, 8)
    root, _, _ = _roots((lambda s: (s - 0.5) ** 2 - 1e-6,), s)
    np.testing.assert_allclose(np.sort(root), [0.499, 0.501], atol=1e-6)  # |f| <= 1e-9 at slope 2e-3
    assert np.all(np.abs((root - 0.5) ** 2 - 1e-6) <= 1e-9)


def _position(roots_of_velocity, scale=1.0):
    """Coefficients (ascending) of a quartic position whose velocity is scale * prod(s - r)."""
    v = scale * np.polynomial.polynomial.polyfromroots(roots_of_velocity)
    return np.polynomial.polynomial.polyint(v)


def test_velocity_roots_of_a_narrow_dip_to_rounding():
    """A velocity that dips through zero over 8e-4 of a segment (the j3 dip of the small SCARA's case spans
    0.0035 of a segment), one whose minimum is 1e-12 below zero, a simple root, and one that only touches
    zero (no sign change, no cut): every sign change, each root to rounding."""
    w = 0.05 / 64
    cases = {
        "narrow dip": ([0.3 - w / 2, 0.3 + w / 2, 5.0], [0.3 - w / 2, 0.3 + w / 2]),
        "simple root": ([0.7, -3.0, 4.0], [0.7]),
    }
    coeffs = np.stack([_position(r) for r, _ in cases.values()], axis=-1)[None]  # (1 segment, 5, 2 joints)
    seg, s, joint = velocity_roots(coeffs, np.full((1, 2), 1e-15))
    for j, (_, exact) in enumerate(cases.values()):
        np.testing.assert_allclose(np.sort(s[joint == j]), exact, rtol=0, atol=1e-12)  # measured 4e-14
    assert np.all(seg == 0)
    # A touch (a double root) and a minimum 1e-12 below zero: no root, and two roots 2e-6 apart.
    touch = _position([0.4, 0.4, 3.0], scale=-1.0)  # v = (s - 0.4)^2 (3 - s) >= 0 near 0.4
    dip = touch.copy()
    dip[1] -= 1e-12  # v(0.4) = -1e-12, v'' / 2 = 2.6 there
    seg, s, joint = velocity_roots(np.stack([touch, dip], axis=-1)[None], np.full((1, 2), 1e-14))  # rounding: rest
    assert not np.any(joint == 0)
    np.testing.assert_allclose(np.sort(s[joint == 1]), 0.4 + np.array([-1, 1]) * np.sqrt(1e-12 / 2.6), atol=1e-13)


def test_velocity_roots_on_the_ends_of_the_brackets_parts_exactly():
    """A root that falls on an end of its bracket's parts (a symmetric timing's do: 1/4 of a segment is one of
    [0, 1]'s, where the search stops without another Newton step), one at 3/4 (inside a part), and one 1e-9
    beside a part's end: each to rounding."""
    cases = {
        "quarter": ([0.25, 1.7, -0.6], [0.25]),
        "three quarters": ([0.75, -0.4, 2.2], [0.75]),
        "beside a part's end": ([0.25 + 1e-9, 1.7, -0.6], [0.25 + 1e-9]),
    }
    coeffs = np.stack([_position(r) for r, _ in cases.values()], axis=-1)[None]
    seg, s, joint = velocity_roots(coeffs, np.full((1, len(cases)), 1e-15))
    for j, (_, exact) in enumerate(cases.values()):
        np.testing.assert_allclose(np.sort(s[joint == j]), exact, rtol=0, atol=1e-15)


def test_velocity_roots_of_the_free_forms_quintics_to_rounding():
    """Quintic positions (the free form's B-spline pieces, a velocity of degree 4): three sign changes within
    0.012 of the segment, a narrow dip beside a simple root, and four spread roots; every root to rounding,
    against numpy's roots of the velocity."""
    h = 1 / 64
    cases = {  # the roots, and the accuracy rounding allows (its noise in v over v's slope at the roots)
        "three in one interval": ([0.5 + 0.1 * h, 0.5 + 0.4 * h, 0.5 + 0.8 * h, 2.0], 1e-9),  # slope 8e-5
        "narrow dip and a root": ([0.2 - 0.02 * h, 0.2 + 0.02 * h, 0.75, -1.0], 1e-12),
        "four roots": ([0.1, 0.35, 0.6, 0.9], 1e-12),
    }
    coeffs = np.stack([_position(r) for r, _ in cases.values()], axis=-1)[None]  # (1 segment, 6, 3 joints)
    assert coeffs.shape == (1, 6, 3)
    seg, s, joint = velocity_roots(coeffs, np.full((1, 3), 1e-15))
    for j, (r, atol) in enumerate(cases.values()):
        exact = np.sort([x for x in r if 0 < x < 1])
        np.testing.assert_allclose(np.sort(s[joint == j]), exact, rtol=0, atol=atol)
    assert np.all(seg == 0)


def test_velocity_roots_of_random_quintics_are_their_sign_changes(rng):
    """On random quintics with dips, touches and clusters, the roots are the velocity's known roots in (0, 1) of
    odd multiplicity (a touch is none), a narrow dip's pair only where it reaches past the rest band; each to
    rounding: the noise of v (1e-13, 8 eps times its coefficients) over its slope there."""
    roots = rng.uniform(-0.2, 1.2, size=(400, 4))
    roots[::4, 1] = roots[::4, 0] + 1e-4 * rng.uniform(size=100)  # narrow dips
    roots[1::4, 1] = roots[1::4, 0]  # touches
    scale = rng.choice([-1.0, 1.0], size=400)
    coeffs = np.stack([_position(r, sc) for r, sc in zip(roots, scale, strict=True)], axis=-1)[None]  # (1, 6, 400)
    rest = 1e-12
    seg, s, joint = velocity_roots(coeffs, np.full((1, roots.shape[0]), rest))
    assert np.all(seg == 0)
    for j, r in enumerate(roots):
        v = np.polynomial.polynomial.polyder(coeffs[0, :, j])
        want = [x for x in r if 0 < x < 1]
        if j % 4 == 1:  # a touch: no sign change
            want = [x for x in want if x != r[0]]
        elif j % 4 == 0 and 0 < r[0] < 1 and 0 < r[1] < 1:  # a dip: a pair where it leaves the rest band
            if abs(np.polynomial.polynomial.polyval(0.5 * (r[0] + r[1]), v)) <= rest:
                want = [x for x in want if x not in (r[0], r[1])]
        got = np.sort(s[joint == j])
        assert got.size == len(want), (j, got, want)
        slope = np.abs(np.polynomial.polynomial.polyval(np.sort(want), np.polynomial.polynomial.polyder(v)))
        np.testing.assert_array_less(np.abs(got - np.sort(want)), 1e-12 + 1e-13 / slope)


def test_unit_roots_of_cubics_and_quartics_against_numpy(rng):
    """unit_roots (the velocity's extremes of a quintic are a cubic's roots) against numpy's companion matrix."""
    c = rng.normal(size=(200, 5))
    for nc in (3, 4, 5):
        got = unit_roots(c[:, :nc])
        for row, g in zip(c[:, :nc], got, strict=True):
            r = np.polynomial.polynomial.polyroots(row)
            r = np.sort(r.real[(np.abs(r.imag) < 1e-9) & (r.real > 0) & (r.real < 1)])
            np.testing.assert_allclose(g[g < 1], r, rtol=0, atol=1e-9)

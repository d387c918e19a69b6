"""The root finder that cuts the non-regenerative energy's pieces, on functions with known roots."""

from __future__ import annotations

import numpy as np

from drake_cell.quadrature import sign_change_roots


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

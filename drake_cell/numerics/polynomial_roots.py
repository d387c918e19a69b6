"""Real roots in [0, 1] of many small polynomials (a spline's segments, one row each), compiled with numba.

A polynomial is monotone between the real roots of its derivative: every sign change between them (and 0, 1)
is exactly one root, however close two of them lie. The roots of the lowest derivative (a quadratic) are in
closed form; each level up, every root is polished in its bracket by Newton's method, bisecting where a step
would leave the bracket, until |f| is rounding (its sign then says nothing) or s moves less than
ROOT_TOLERANCE. A row per polynomial, in compiled loops: vectorised over rows of a few entries, numpy's
per-call overhead dominated (bench_evaluate's energy evaluation: the velocity's roots took 87 of its 290 us,
compiled 11 us).

The compiled loops are built (or loaded from numba's cache) once per process, in a thread of their own
(``_compiled``): Python runs signal handlers in the main thread only, so a Ctrl-C during the build raises in
the main thread's wait, never inside one of llvmlite's ctypes callbacks, where the KeyboardInterrupt would be
printed as "Exception ignored" with a traceback and then lost.
"""

from __future__ import annotations

import threading

import numba
import numpy as np

ROUNDING = 8 * np.finfo(float).eps  # of a polynomial's value on [0, 1], relative to the sum of |coefficients|
ROOT_TOLERANCE = 1e-14  # Newton steps (in units of a segment) until a root moves less than this
NEWTON_ITERATIONS = 60  # at most (bisection where Newton leaves its bracket)


@numba.njit(cache=True)
def _value_and_slope(c: np.ndarray, s: float) -> tuple[float, float]:
    """sum_k c[k] s^k and its derivative in s (Horner's rule)."""
    f, slope = c[-1], 0.0
    for k in range(c.size - 2, -1, -1):
        slope = slope * s + f
        f = f * s + c[k]
    return f, slope


@numba.njit(cache=True)
def _derivative(c: np.ndarray) -> np.ndarray:
    """The coefficients of d/ds sum_k c[k] s^k."""
    out = np.empty(max(c.size - 1, 1))
    out[0] = 0.0
    for k in range(1, c.size):
        out[k - 1] = c[k] * k
    return out


@numba.njit(cache=True)
def _noise(c: np.ndarray) -> float:
    """The rounding of the polynomial's value on [0, 1]."""
    total = 0.0
    for k in range(c.size):
        total += abs(c[k])
    return ROUNDING * total


@numba.njit(cache=True)
def bracketed_root(c: np.ndarray, lo: float, hi: float, f_lo: float, f_hi: float, start: float) -> float:
    """The root of sum_k c[k] s^k in [lo, hi], where it changes sign (f_lo, f_hi at the ends), to rounding; from
    ``start`` where it lies inside the bracket (not NaN), else from the secant."""
    noise = _noise(c)
    s = start if lo < start < hi else lo - f_lo * (hi - lo) / (f_hi - f_lo)
    for _ in range(NEWTON_ITERATIONS):
        f, slope = _value_and_slope(c, s)
        if abs(f) <= noise:  # rounding, whose sign says nothing: a last Newton step, kept in the bracket
            if slope != 0.0:
                s = min(max(s - f / slope, lo), hi)
            break
        x = s
        if (f > 0.0) == (f_lo > 0.0):  # the root lies right of x
            lo = x
        else:
            hi = x
        newton = x - f / slope if slope != 0.0 else np.inf
        s = newton if lo < newton < hi else 0.5 * (lo + hi)
        if abs(s - x) <= ROOT_TOLERANCE:
            break
    return s


@numba.njit(cache=True)
def _quadratic_roots(c: np.ndarray, out: np.ndarray) -> int:
    """The real roots in (0, 1) of a0 + a1 s + a2 s^2 (fewer coefficients: zeros), sorted, into ``out``; their
    number. Without cancellation: the roots q / a2 and a0 / q (NaN and inf are no root in (0, 1))."""
    a0 = c[0]
    a1 = c[1] if c.size > 1 else 0.0
    a2 = c[2] if c.size > 2 else 0.0
    disc = a1 * a1 - 4 * a2 * a0
    if disc < 0.0:
        return 0
    q = -0.5 * (a1 + np.copysign(np.sqrt(disc), a1))
    count = 0
    for r in (q / a2 if a2 != 0.0 else np.nan, a0 / q if q != 0.0 else np.nan):
        if 0.0 < r < 1.0:
            out[count] = r
            count += 1
    if count == 2 and out[1] < out[0]:
        out[0], out[1] = out[1], out[0]
    return count


@numba.njit(cache=True)
def _unit_roots(c: np.ndarray, out: np.ndarray) -> int:
    """The real roots in (0, 1) of sum_k c[k] s^k, sorted, into ``out``; their number."""
    if c.size <= 3:
        return _quadratic_roots(c, out)
    count = _unit_roots(_derivative(c), out)  # the extremes: the polynomial is monotone between them
    ends = np.empty(count + 2)
    ends[0], ends[-1] = 0.0, 1.0
    ends[1:-1] = out[:count]
    found = 0
    f_a = _value_and_slope(c, ends[0])[0]
    for k in range(count + 1):
        f_b = _value_and_slope(c, ends[k + 1])[0]
        if f_a * f_b < 0.0:
            out[found] = bracketed_root(c, ends[k], ends[k + 1], f_a, f_b, np.nan)
            found += 1
        f_a = f_b
    return found


@numba.njit(cache=True)
def _unit_roots_rows(c: np.ndarray) -> np.ndarray:
    """unit_roots of each row of c (rows, nc): (rows, nc - 1), sorted, 1.0 where there are fewer."""
    rows, nc = c.shape
    out = np.empty((rows, max(nc - 1, 1)))
    for r in range(rows):
        out[r, _unit_roots(c[r], out[r]) :] = 1.0
    return out[:, : max(nc - 1, 0)]


@numba.njit(cache=True)
def _sign_change_roots_rows(c: np.ndarray, rest: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The roots (row, s in (0, 1)) where each row's polynomial c (rows, nc) changes sign, |f| <= rest[row]
    counting as zero: between consecutive points of [0, its extremes, 1], and through a zero on an extreme (the
    roots of a symmetric timing often fall there, within the rest band), from that extreme. The sign changes
    between points first, row by row, then those through a zero."""
    rows, nc = c.shape
    p = max(nc, 2)  # points per row: 0, up to nc - 2 extremes (1.0 where there are fewer), 1
    pts = np.ones((rows, p))
    v = np.empty((rows, p))
    extremes = np.empty(max(nc - 1, 1))
    for r in range(rows):
        count = _unit_roots(_derivative(c[r]), extremes)
        pts[r, 0] = 0.0
        pts[r, 1 : 1 + count] = extremes[:count]
        for k in range(p):
            f = _value_and_slope(c[r], pts[r, k])[0]
            v[r, k] = 0.0 if abs(f) <= rest[r] else f
    out_row = np.empty(rows * p, dtype=np.int64)
    out_s = np.empty(rows * p)
    n = 0
    for r in range(rows):
        for k in range(p - 1):
            if v[r, k] * v[r, k + 1] < 0.0:
                out_row[n] = r
                out_s[n] = bracketed_root(c[r], pts[r, k], pts[r, k + 1], v[r, k], v[r, k + 1], np.nan)
                n += 1
    for r in range(rows):
        for k in range(1, p - 1):
            if v[r, k] == 0.0 and v[r, k - 1] * v[r, k + 1] < 0.0:
                out_row[n] = r
                out_s[n] = bracketed_root(c[r], pts[r, k - 1], pts[r, k + 1], v[r, k - 1], v[r, k + 1], pts[r, k])
                n += 1
    return out_row[:n], out_s[:n]


_ROWS = numba.types.float64[:, ::1]  # the one signature of each compiled entry: C-ordered, writable float64
_LAYOUT = ("C", "W")  # what _rows makes of an argument (numba types a read-only array as another type)
_build_lock = threading.Lock()
_built = False


def _build() -> None:
    _unit_roots_rows.compile((_ROWS,))
    _sign_change_roots_rows.compile((_ROWS, numba.types.float64[::1]))
    for dispatcher in (_unit_roots_rows, _sign_change_roots_rows):
        dispatcher.disable_compile()  # every later call takes the signature above (the wrappers make sure)


def _compiled() -> None:
    """Builds the compiled loops (or loads them from numba's cache) in a daemon thread, waited for here; once
    per process. A daemon: an interrupted command exits without waiting for the build."""
    global _built
    if _built:
        return
    with _build_lock:
        if _built:
            return
        failure: list[BaseException] = []

        def build() -> None:
            try:
                _build()
            except BaseException as e:  # raised again in the caller's thread
                failure.append(e)

        thread = threading.Thread(target=build, name="drake_cell-numba-build", daemon=True)
        thread.start()
        thread.join()  # a Ctrl-C here raises KeyboardInterrupt in the main thread, as anywhere else
        if failure:
            raise failure[0]
        _built = True


def unit_roots_rows(c: np.ndarray) -> np.ndarray:
    """The real roots in (0, 1) of each row's polynomial sum_k c[r, k] s^k, for c (rows, nc): (rows, nc - 1),
    sorted, 1.0 where there are fewer."""
    _compiled()
    return _unit_roots_rows(_rows(c))


def sign_change_roots_rows(c: np.ndarray, rest: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The roots (row, s in (0, 1)) where each row's polynomial c (rows, nc) changes sign, |f| <= rest[row]
    (rows,) counting as zero (see _sign_change_roots_rows): row indices (int64) and normalised times."""
    _compiled()
    return _sign_change_roots_rows(_rows(c), _rows(rest))


def _rows(a: np.ndarray) -> np.ndarray:
    """``a`` as the compiled signature takes it: a copy only where it is not C-ordered, writable float64."""
    return np.require(a, dtype=float, requirements=_LAYOUT)

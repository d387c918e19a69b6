"""Drake trajectories as plain JSON data and back, exactly (floats are written with repr's round trip)."""

from __future__ import annotations

import numpy as np
from pydrake.polynomial import Polynomial
from pydrake.trajectories import PiecewisePolynomial

from drake_cell.errors import DrakeCellError
from drake_cell.table_motion import DoubleS


def piecewise_polynomial_to_json(pp: PiecewisePolynomial) -> dict:
    """{"breaks": [...], "coefficients": [segment][row][k]} of a column PiecewisePolynomial, in local time
    t - t_i of each segment (Drake's convention), lowest power first."""
    coefficients = []
    for i in range(pp.get_number_of_segments()):
        m = pp.getPolynomialMatrix(i)
        coefficients.append([np.asarray(m[r, 0].GetCoefficients(), dtype=float).tolist() for r in range(pp.rows())])
    return {"breaks": list(pp.get_segment_times()), "coefficients": coefficients}


def piecewise_polynomial_from_json(data: dict) -> PiecewisePolynomial:
    """The PiecewisePolynomial of piecewise_polynomial_to_json's data; checked first, since Drake's own checks
    of breaks and segments end the process (a failed assertion, not an exception)."""
    try:
        breaks = np.asarray(data["breaks"], dtype=float)
        segments = [[np.asarray(c, dtype=float) for c in seg] for seg in data["coefficients"]]
        rows = {len(seg) for seg in segments}
        if not (
            breaks.ndim == 1
            and len(breaks) == len(segments) + 1 >= 2
            and np.all(np.isfinite(breaks))
            and np.all(np.diff(breaks) >= np.finfo(float).eps)  # Drake's least step between breaks
            and len(rows) == 1
            and min(rows) >= 1
            and all(c.ndim == 1 and c.size >= 1 and np.all(np.isfinite(c)) for seg in segments for c in seg)
        ):
            raise ValueError("increasing finite breaks, one segment of finite coefficients between each two")
        polys = [np.array([[Polynomial(c)] for c in seg]) for seg in segments]
        return PiecewisePolynomial(polys, breaks.tolist())
    except (KeyError, TypeError, ValueError, RuntimeError) as e:
        raise DrakeCellError(f"robot_trajectory: expected breaks and coefficients ({e})") from None


def double_s_to_json(m: DoubleS) -> dict:
    return {"stroke_m": m.stroke, "cycle_time_s": m.duration, "accel_time_s": m.accel_time}


def double_s_from_json(data: dict) -> DoubleS:
    try:
        return DoubleS(float(data["stroke_m"]), float(data["cycle_time_s"]), float(data["accel_time_s"]))
    except (KeyError, TypeError, ValueError) as e:
        raise DrakeCellError(f"table_trajectory: expected stroke_m, cycle_time_s and accel_time_s ({e})") from None

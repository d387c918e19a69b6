"""Drake trajectories as plain JSON data and back, exactly (floats are written with repr's round trip)."""

from __future__ import annotations

import numpy as np
from pydrake.math import BsplineBasis
from pydrake.polynomial import Polynomial
from pydrake.trajectories import BsplineTrajectory, PiecewisePolynomial

from drake_cell.errors import DrakeCellError
from drake_cell.trajectories.double_s import DoubleS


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
        # pydrake's stubs type arrays as ndarray[float64[...]] (a shape, to numpy) and list this constructor's
        # matrices as list[ndarray[object[m, n]]] (an object shape)
        polys = [np.array([[Polynomial(c)] for c in seg]) for seg in segments]  # pyright: ignore[reportCallIssue, reportArgumentType]
        return PiecewisePolynomial(polys, breaks.tolist())  # pyright: ignore[reportCallIssue, reportArgumentType]
    except (KeyError, TypeError, ValueError, RuntimeError) as e:
        raise DrakeCellError(f"robot_trajectory: expected breaks and coefficients ({e})") from None


def double_s_to_json(m: DoubleS) -> dict:
    return {"stroke_m": m.stroke, "cycle_time_s": m.duration, "accel_time_s": m.accel_time}


def double_s_from_json(data: dict) -> DoubleS:
    try:
        return DoubleS(float(data["stroke_m"]), float(data["cycle_time_s"]), float(data["accel_time_s"]))
    except (KeyError, TypeError, ValueError) as e:
        raise DrakeCellError(f"table_trajectory: expected stroke_m, cycle_time_s and accel_time_s ({e})") from None


def bspline_to_json(traj: BsplineTrajectory) -> dict:
    """{"order": k, "knots": [...], "control_points": [point][row]} of a column BsplineTrajectory."""
    points = [np.asarray(p, dtype=float)[:, 0].tolist() for p in traj.control_points()]
    return {"order": traj.basis().order(), "knots": list(traj.basis().knots()), "control_points": points}


def bspline_from_json(data: dict) -> BsplineTrajectory:
    """The BsplineTrajectory of bspline_to_json's data; checked first, since Drake's own checks end the process."""
    try:
        order, knots = int(data["order"]), np.asarray(data["knots"], dtype=float)
        points = np.asarray(data["control_points"], dtype=float)
        if not (
            order >= 1
            and knots.ndim == 1
            and points.ndim == 2
            and points.shape[1] >= 1
            and len(knots) == len(points) + order
            and np.all(np.isfinite(knots))
            and np.all(np.diff(knots) >= 0)
            and knots[-order] - knots[order - 1] > 0
            and np.all(np.isfinite(points))
        ):
            raise ValueError("non-decreasing finite knots, as many as the control points and the order")
        return BsplineTrajectory(BsplineBasis(order, knots.tolist()), [p[:, None] for p in points])
    except (KeyError, TypeError, ValueError, RuntimeError) as e:
        raise DrakeCellError(f"robot_trajectory: expected order, knots and control_points ({e})") from None


def robot_trajectory_to_json(traj: PiecewisePolynomial | BsplineTrajectory) -> dict:
    """The robot's trajectory of either family as JSON data."""
    return bspline_to_json(traj) if isinstance(traj, BsplineTrajectory) else piecewise_polynomial_to_json(traj)


def robot_trajectory_from_json(data: dict) -> PiecewisePolynomial | BsplineTrajectory:
    """The robot's trajectory of robot_trajectory_to_json's data (a B-spline holds control points)."""
    if isinstance(data, dict) and "control_points" in data:
        return bspline_from_json(data)
    return piecewise_polynomial_from_json(data)

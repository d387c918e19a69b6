"""The trajectory export: an optimum's motion sampled at a fixed rate, for a controller (CSV).

Every robot joint's and the table's position, velocity and acceleration at t = k / rate over the
cycle (and at T itself, where the motion ends at rest, when T is off that grid), from the
optimum's own trajectories (the 434's PiecewisePolynomial or the free form's BsplineTrajectory,
the table's double-S), in the joints' own units: rad for a revolute joint, m for a prismatic one.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence

import numpy as np
from pydrake.multibody.tree import Joint, RevoluteJoint

from drake_cell.cell.case_model import FEASIBILITY_TOLERANCE
from drake_cell.cell.plant import Cell
from drake_cell.errors import DrakeCellError
from drake_cell.pipeline.evaluation import Evaluation, joint_profiles

MAX_ROWS = 10_000_000  # an export longer than this is a mistake in its rate


def check_rate(rate_hz: float) -> float:
    """The sampling rate in Hz; DrakeCellError unless it is positive and finite."""
    if not (isinstance(rate_hz, (int, float)) and math.isfinite(rate_hz) and rate_hz > 0):
        raise DrakeCellError(f"--rate: expected a positive sampling rate in Hz, got {rate_hz}")
    return float(rate_hz)


def sample_times(cycle_time: float, rate_hz: float) -> np.ndarray:
    """k / rate for every k with k / rate <= T, and T itself if it is not on that grid."""
    n = math.floor(cycle_time * rate_hz * (1 + 1e-12)) + 1
    if n > MAX_ROWS:
        raise DrakeCellError(
            f"--rate: {rate_hz:g} Hz gives {n} rows over T = {cycle_time:g} s, expected at most {MAX_ROWS}"
        )
    t = np.arange(n) / rate_hz
    return t if math.isclose(t[-1], cycle_time, rel_tol=1e-12) else np.append(t, cycle_time)


def joint_units(joints: Sequence[Joint]) -> tuple[str, ...]:
    """Each joint's unit of position: "rad" for a revolute joint, "m" for a prismatic one."""
    return tuple("rad" if isinstance(j, RevoluteJoint) else "m" for j in joints)


def trajectory_table(cell: Cell, evaluation: Evaluation, rate_hz: float) -> tuple[list[str], np.ndarray]:
    """The header (joint names and units) and the rows (n, 1 + 3 (nj + 1)): time, then position, velocity and
    acceleration of every robot joint, then of the table (at rest at 0 for the robot alone). DrakeCellError
    where the motion exceeds a limit of the drives or joints: a controller gets no motion its drives cannot make."""
    excess, limit = evaluation.limit_excess()
    if excess > FEASIBILITY_TOLERANCE:
        raise DrakeCellError(f"trajectory: the motion exceeds a limit ({limit}); nothing beyond the limits is exported")
    t = sample_times(evaluation.cycle_time_s, check_rate(rate_hz))
    prof = joint_profiles(evaluation, t)
    joints = [*cell.robot_joints, cell.table_joint]
    units = joint_units(joints)
    header = ["t [s]"]
    columns = [t]
    for order, (name, suffix) in enumerate((("q", ""), ("qd", "/s"), ("qdd", "/s^2"))):
        header += [f"{name} {j.name()} [{u}{suffix}]" for j, u in zip(joints, units, strict=True)]
        columns += [*prof["q"][order], prof["q4"][order]]
    return header, np.column_stack(columns)


def trajectory_csv(cell: Cell, evaluation: Evaluation, rate_hz: float) -> str:
    """trajectory_table as CSV text (floats with repr's round trip)."""
    header, rows = trajectory_table(cell, evaluation, rate_hz)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows([repr(float(v)) for v in row] for row in rows)
    return buf.getvalue()

"""The trajectory families: the paper's '434' spline through the via-points (Section 3), the free-form
quintic B-spline (beyond the paper), the linear unit's double-S motion and its energy (Eqs. 18-21), and Drake
trajectories as exact JSON data.
"""

from drake_cell.trajectories.bspline import DEFAULT_CONTROL_POINTS, BsplinePieces
from drake_cell.trajectories.double_s import DoubleS, DoubleSTrajectory, LinearUnitModel, table_energy, table_power
from drake_cell.trajectories.serialize import robot_trajectory_from_json, robot_trajectory_to_json
from drake_cell.trajectories.spline434 import fit_434, segment_degrees

__all__ = [
    "BsplinePieces",
    "DEFAULT_CONTROL_POINTS",
    "DoubleS",
    "DoubleSTrajectory",
    "LinearUnitModel",
    "fit_434",
    "robot_trajectory_from_json",
    "robot_trajectory_to_json",
    "segment_degrees",
    "table_energy",
    "table_power",
]

"""The trajectory families: the paper's '434' spline through the via-points (Section 3), the free-form
quintic B-spline (beyond the paper), the linear unit's double-S motion and its energy (Eqs. 18-21), and Drake
trajectories as exact JSON data.
"""

from typing import TYPE_CHECKING

from drake_cell.lazy import lazy_exports

if TYPE_CHECKING:  # what a type checker sees of the lazy names below
    from drake_cell.trajectories.bspline import DEFAULT_CONTROL_POINTS, BsplinePieces
    from drake_cell.trajectories.double_s import DoubleS, DoubleSTrajectory, LinearUnitModel, table_energy, table_power
    from drake_cell.trajectories.serialize import robot_trajectory_from_json, robot_trajectory_to_json
    from drake_cell.trajectories.spline434 import fit_434, segment_degrees

_EXPORTS = {
    "BsplinePieces": "drake_cell.trajectories.bspline",
    "DEFAULT_CONTROL_POINTS": "drake_cell.trajectories.bspline",
    "DoubleS": "drake_cell.trajectories.double_s",
    "DoubleSTrajectory": "drake_cell.trajectories.double_s",
    "LinearUnitModel": "drake_cell.trajectories.double_s",
    "fit_434": "drake_cell.trajectories.spline434",
    "robot_trajectory_from_json": "drake_cell.trajectories.serialize",
    "robot_trajectory_to_json": "drake_cell.trajectories.serialize",
    "segment_degrees": "drake_cell.trajectories.spline434",
    "table_energy": "drake_cell.trajectories.double_s",
    "table_power": "drake_cell.trajectories.double_s",
}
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
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

"""Evaluation: what the cell does on one timing, with the exact model: energy per motor and of the table,
peaks against their limits, each joint's range, how far the tool passes from each via-point, the IK branch,
and the motion as Drake trajectories."""

from __future__ import annotations

import dataclasses as dc

import numpy as np
from pydrake.trajectories import BsplineTrajectory, PiecewisePolynomial

from drake_cell.case import Case
from drake_cell.cell.case_model import FEASIBILITY_TOLERANCE, PEAK_QUANTITIES, CaseModel, Peaks
from drake_cell.cell.drives import motor_samples
from drake_cell.cell.kinematics import IKBranch
from drake_cell.cell.plant import Cell
from drake_cell.errors import expect_type
from drake_cell.pipeline import freeform
from drake_cell.pipeline.energy import cell_energy
from drake_cell.pipeline.motion import Motion, fit_motion
from drake_cell.pipeline.peaks import segment_peaks
from drake_cell.pipeline.ranges import joint_range
from drake_cell.timing import Timing
from drake_cell.trajectories.bspline import to_drake
from drake_cell.trajectories.double_s import DoubleS, DoubleSTrajectory, table_power
from drake_cell.trajectories.serialize import (
    double_s_from_json,
    double_s_to_json,
    robot_trajectory_from_json,
    robot_trajectory_to_json,
)

PEAK_FIELDS = tuple(q.field for q in PEAK_QUANTITIES)


@dc.dataclass(frozen=True)
class Evaluation:
    """The exact energy, peaks and ranges of one timing of one cell and case, and its motion.

    ``robot_trajectory``: the joint positions q(t) (nj x 1 over [0, T]): the 434's PiecewisePolynomial, or the
    free form's BsplineTrajectory (drake_cell.trajectories.bspline);
    ``table_trajectory``: q4(t) of the linear unit (a 1 x 1 Trajectory; None for the robot alone);
    ``via_point_miss_m``: how far (m) the tool frame's origin is from each via-point (N,) at its time, in the
    frame the via-point is given in (via_point_misses); ``branch``: the IK branch, with its postures at the
    via-points' world positions of this timing. Both are None in a file written before 0.2.0.
    """

    case: Case
    timing: Timing
    joint_names: tuple[str, ...]
    energy_per_motor_J: np.ndarray  # (num_joints,)
    energy_table_J: float
    peaks: Peaks
    limits: Peaks
    joint_range: np.ndarray  # (2, num_joints) lowest and highest position of each joint over the cycle
    position_limits: np.ndarray  # (2, num_joints) the URDF's lower and upper limits (not a constraint of Eq. 22)
    robot_trajectory: PiecewisePolynomial | BsplineTrajectory
    table_trajectory: DoubleSTrajectory | None
    via_point_miss_m: np.ndarray | None = None
    branch: IKBranch | None = None

    @property
    def max_via_point_miss_m(self) -> float | None:
        """The largest via-point miss (m), None where not known (an older file)."""
        return None if self.via_point_miss_m is None else float(np.max(self.via_point_miss_m))

    @property
    def cycle_time_s(self) -> float:
        return self.timing.cycle_time_s

    @property
    def segment_times_s(self) -> np.ndarray:
        return np.asarray(self.timing.segment_times_s)

    @property
    def accel_time_s(self) -> float | None:
        return self.timing.accel_time_s

    @property
    def energy_robot_J(self) -> float:
        return float(np.sum(self.energy_per_motor_J))

    @property
    def energy_total_J(self) -> float:
        return self.energy_robot_J + self.energy_table_J

    @property
    def bspline(self) -> BsplineTrajectory | None:
        """The free form's B-spline (None for the 434)."""
        return self.robot_trajectory if isinstance(self.robot_trajectory, BsplineTrajectory) else None

    @property
    def via_q(self) -> np.ndarray:
        """The joint positions (N, num_joints) at the via-point times."""
        return self.robot_trajectory.vector_values(self.timing.via_times_s.tolist()).T

    @property
    def outside_position_limits(self) -> np.ndarray:
        """How far (rad, rad, m) each joint goes beyond its URDF limits over the cycle (0 where within,
        to FEASIBILITY_TOLERANCE of the joint's range)."""
        below = self.position_limits[0] - self.joint_range[0]
        above = self.joint_range[1] - self.position_limits[1]
        excess = np.maximum(below, above)
        span = self.position_limits[1] - self.position_limits[0]
        return np.where(excess > FEASIBILITY_TOLERANCE * span, excess, 0.0)

    def limit_excess(self) -> tuple[float, str]:
        """The largest relative excess of a peak over its limit (<= 0: every peak within its drive's and joint's
        limits), and that limit in words: what a motion must meet before it goes to a controller."""
        peaks, limits = self.peaks.stacked(), self.limits.stacked()
        ratio = peaks / limits - 1.0
        q, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
        quantity = PEAK_QUANTITIES[q]
        unit = f" {quantity.unit}" if quantity.unit else ""
        words = f"peak {quantity.words} of {self.joint_names[j]}: {peaks[q, j]:.4g}{unit} against {limits[q, j]:g}"
        return float(ratio[q, j]), words

    def to_json(self) -> dict:
        """Plain data that :meth:`from_json` turns back into an equal Evaluation (floats exact)."""
        table = self.table_trajectory
        return {
            "case": self.case.to_json(),
            **self.timing.to_json(),
            "cycle_time_s": self.cycle_time_s,
            "joint_names": list(self.joint_names),
            "energy_J": {
                "total": self.energy_total_J,
                "robot": self.energy_robot_J,
                "linear_unit": self.energy_table_J,
                "per_motor": self.energy_per_motor_J.tolist(),
            },
            "peak": _peaks_json(self.peaks),
            "limit": _peaks_json(self.limits),
            "joint_range": {"min": self.joint_range[0].tolist(), "max": self.joint_range[1].tolist()},
            "joint_position_limit": {
                "lower": self.position_limits[0].tolist(),
                "upper": self.position_limits[1].tolist(),
            },
            "robot_trajectory": robot_trajectory_to_json(self.robot_trajectory),
            "table_trajectory": None if table is None else double_s_to_json(table.motion),
            "via_point_miss_m": None if self.via_point_miss_m is None else self.via_point_miss_m.tolist(),
            "branch": None if self.branch is None else self.branch.to_json(),
        }

    @classmethod
    def from_json(cls, data: dict) -> Evaluation:
        table = data["table_trajectory"]
        miss, branch = data.get("via_point_miss_m"), data.get("branch")
        return cls(
            case=Case.from_json(data["case"]),
            timing=Timing.from_json(data),
            joint_names=tuple(data["joint_names"]),
            energy_per_motor_J=np.asarray(data["energy_J"]["per_motor"], dtype=float),
            energy_table_J=float(data["energy_J"]["linear_unit"]),
            peaks=_peaks_from_json(data["peak"]),
            limits=_peaks_from_json(data["limit"]),
            joint_range=np.array([data["joint_range"]["min"], data["joint_range"]["max"]], dtype=float),
            position_limits=np.array(
                [data["joint_position_limit"]["lower"], data["joint_position_limit"]["upper"]], dtype=float
            ),
            robot_trajectory=robot_trajectory_from_json(data["robot_trajectory"]),
            table_trajectory=None if table is None else DoubleSTrajectory(double_s_from_json(table)),
            via_point_miss_m=None if miss is None else np.asarray(miss, dtype=float),
            branch=None if branch is None else IKBranch.from_json(branch),
        )


def _peaks_json(p: Peaks) -> dict:
    return {name: getattr(p, name).tolist() for name in PEAK_FIELDS}


def _peaks_from_json(data: dict) -> Peaks:
    return Peaks(**{name: np.asarray(data[name], dtype=float) for name in PEAK_FIELDS})


def check_grid(model: CaseModel) -> np.ndarray:
    """A uniform grid of each segment, ends included, for the reported peaks (4x the solver's nodes)."""
    return np.linspace(0.0, 1.0, 4 * len(model.solver_nodes) + 1)


def exact_peaks(model: CaseModel, motion: Motion) -> Peaks:
    """Peak absolute values over the cycle with the exact model: on the check grid, refined between nodes."""
    peak, _ = segment_peaks(model, motion.without_gradient(), check_grid(model))
    top = np.abs(peak).max(axis=-1)  # (5, num_joints)
    return Peaks.of_stacked(top)


def via_point_misses(model: CaseModel, timing: Timing, via_q: np.ndarray, table: DoubleS | None) -> np.ndarray:
    """How far (m) the tool frame's origin is from each via-point (N,) at that via-point's time: the plant's
    forward kinematics of the robot's positions there (via_q, (N, nj)), with the table where it then is, in
    the frame the via-point is given in (the workpiece frame rides on the table; the robot base frame stays).
    Zero to rounding under the synchronized via timing; under the paper's, the table's offset from where
    the paper puts it."""
    cell = model.cell
    t = timing.via_times_s
    q4 = np.zeros(len(t)) if table is None else table.evaluate(t)
    p_W = cell.tool_positions(via_q)
    p = np.where(model.plan.on_table[:, None], cell.in_workpiece_frame(p_W, q4), cell.X_WB.inverse().multiply(p_W.T).T)
    return np.linalg.norm(p - np.asarray(cell.config.task.via_points_m, dtype=float), axis=1)


def evaluate_vector(model: CaseModel, x: np.ndarray, peaks: Peaks | None = None) -> Evaluation:
    """The Evaluation of a decision vector (exact sign and max; DrakeCellError on an unreachable via-point)."""
    motion = fit_motion(model, x)
    energy = cell_energy(model, motion)
    if model.control_points is None:
        robot = motion.spline.to_piecewise_polynomial()
    else:
        robot = to_drake(freeform.split(model, x)[1], float(np.sum(x[: model.num_segments])))
    timing = model.timing(x)
    via_q = robot.vector_values(timing.via_times_s.tolist()).T
    nv = model.num_vars
    branch = dc.replace(model.branch, p_W=model.plan.world_positions(x[:nv])[0], q=model.joint_targets(x[:nv])[0])
    return Evaluation(
        case=model.case,
        timing=timing,
        joint_names=model.cell.joint_names,
        energy_per_motor_J=energy.per_motor,
        energy_table_J=energy.table,
        peaks=exact_peaks(model, motion) if peaks is None else peaks,
        limits=model.limits,
        joint_range=joint_range(model, motion),
        position_limits=model.position_limits,
        robot_trajectory=robot,
        table_trajectory=None if motion.table is None else DoubleSTrajectory(motion.table),
        via_point_miss_m=via_point_misses(model, timing, via_q, motion.table),
        branch=branch,
    )


def evaluate(
    cell: Cell,
    case: Case,
    timing: Timing,
    bspline: BsplineTrajectory | None = None,
    branch: str | IKBranch | None = None,
) -> Evaluation:
    """Energy per motor and of the table (Eqs. 5, 21), peaks against limits and joint ranges of one timing.

    Args:
        cell: the cell.
        case: the configuration, drives, via timing, table formula.
        timing: the segment durations T_1..T_{N-1} (s) and, for the redundant cell, t_a (s; default T/3).
        bspline: a free-form optimum's robot trajectory (Evaluation.bspline), evaluated with the timing's pass
            times and t_a; None for the 434 spline.
        branch: the IK branch: its name (CaseModel.branches), an Evaluation's own (Evaluation.branch), or None
            for the preset's.

    Returns:
        The Evaluation: energies in J (per motor, (num_joints,), and of the table), the peaks and their limits
        (Peaks, one value per joint), the joint ranges (2, num_joints) and the trajectories. A timing beyond
        the drives' limits is evaluated too (analysis); Evaluation.limit_excess() says by how much.

    Raises:
        DrakeCellError: an argument of the wrong type or a timing of the wrong length or value; TaskError for a
            via-point out of reach.
    """
    expect_type(cell, Cell, "cell")
    expect_type(case, Case, "case")
    expect_type(timing, Timing, "timing")
    if bspline is not None:
        expect_type(bspline, BsplineTrajectory, "bspline")
    if branch is not None:
        expect_type(branch, (str, IKBranch), "branch")
    control_points = None if bspline is None else bspline.num_control_points()
    if isinstance(branch, str):
        model = CaseModel.on_every_branch(cell, case, control_points, branch)[0]
    else:
        model = CaseModel.build(cell, case, control_points=control_points, branch=branch)
    return evaluate_vector(model, freeform.decision_vector(model, timing, bspline))


def joint_profiles(evaluation: Evaluation, t: np.ndarray) -> dict[str, np.ndarray]:
    """The joints' motion at absolute times t (clamped to the cycle) from the evaluation's trajectories: "q"
    (4, nj, n) position, velocity, acceleration and jerk of the robot's joints, "q4" (3, n) position, velocity
    and acceleration of the table (zeros for the robot alone)."""
    t = np.clip(np.asarray(t, dtype=float), 0.0, evaluation.cycle_time_s)
    traj = evaluation.robot_trajectory
    q = np.stack([traj.vector_values(t.tolist()) if d == 0 else traj.MakeDerivative(d).vector_values(t.tolist())
                  for d in range(4)])  # fmt: skip
    table = evaluation.table_trajectory
    q4 = np.zeros((3, len(t))) if table is None else np.stack([table.motion.evaluate(t, d) for d in range(3)])
    return {"t": t, "q": q, "q4": q4}


def profiles(model: CaseModel, evaluation: Evaluation, t: np.ndarray) -> dict[str, np.ndarray]:
    """Time series at absolute times t from the evaluation's trajectories, for plots, the animation and export:
    q, qd, qdd, qddd (n, nj); motor torque, current, voltage, power (n, nj) (Eqs. 1-4); q4, q4d, q4dd (n,) and the
    table's power (Eq. 7; zeros for the robot alone)."""
    joints = joint_profiles(evaluation, t)
    t, q, q4 = joints["t"], joints["q"], joints["q4"]
    tau = model.dynamics.tau(q[0], q[1], q[2])
    motor = motor_samples(model.drive, tau, q[1])
    table = evaluation.table_trajectory
    P4 = np.zeros(len(t)) if table is None else table_power(model.linear_unit, q4[1], q4[2])
    return {
        "t": t,
        "q": q[0].T,
        "qd": q[1].T,
        "qdd": q[2].T,
        "qddd": q[3].T,
        "motor_torque": motor.torque.T,
        "motor_current": motor.current.T,
        "motor_voltage": motor.voltage.T,
        "motor_power": motor.power.T,
        "q4": q4[0],
        "q4d": q4[1],
        "q4dd": q4[2],
        "table_power": P4,
    }

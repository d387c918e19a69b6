"""The numbers one study case needs, gathered once from the cell: drives, linear unit, via plan, limits.

A CaseModel holds parameters only; each stage of the pipeline is a function in its own module
(motion, samples, energy, peaks, ranges) that takes the model and a fitted motion.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np
from pydrake.multibody.tree import RevoluteJoint

from drake_cell.case import Case
from drake_cell.cell.drives import DriveModel
from drake_cell.cell.kinematics import IKBranch
from drake_cell.cell.plant import Cell, RobotDynamics
from drake_cell.cell.via_plan import ViaPlan
from drake_cell.errors import DrakeCellError
from drake_cell.numerics.quadrature import gauss_legendre
from drake_cell.timing import Timing
from drake_cell.trajectories.bspline import DEGREE, checked_control_points
from drake_cell.trajectories.double_s import LinearUnitModel

# Exactly re-evaluated violations up to this (relative to each bound, or to a joint's range) count as within.
FEASIBILITY_TOLERANCE = 1e-6


@dc.dataclass(frozen=True)
class Peaks:
    """A value per robot joint (num_joints,) of each bounded quantity of Eq. 22, in the order of
    PEAK_QUANTITIES: joint speed, acceleration and jerk (the joint's units per s, s^2, s^3: rad or m), motor
    torque (N m) and power (W). The limits, and the peaks of a motion (largest absolute values over the cycle)."""

    speed: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    motor_torque_Nm: np.ndarray
    motor_power_W: np.ndarray

    def stacked(self) -> np.ndarray:
        """(5, num_joints): the quantities in the order of PEAK_QUANTITIES."""
        return np.stack([getattr(self, q.field) for q in PEAK_QUANTITIES])

    @classmethod
    def of_stacked(cls, values: np.ndarray) -> Peaks:
        """The peaks of (5, num_joints) values in the order of PEAK_QUANTITIES."""
        return cls(**{q.field: values[i] for i, q in enumerate(PEAK_QUANTITIES)})


@dc.dataclass(frozen=True)
class PeakQuantity:
    """A bounded quantity of Eq. 22: its field of Peaks, its name in words, the unit of a motor's value (a
    joint's is the joint's own)."""

    field: str
    words: str
    unit: str


# The bounded quantities in the one order of Peaks' fields, Peaks.stacked(), the program's limit rows and the
# reports' names of a binding limit.
PEAK_QUANTITIES = (
    PeakQuantity("speed", "joint speed", ""),
    PeakQuantity("acceleration", "joint acceleration", ""),
    PeakQuantity("jerk", "joint jerk", ""),
    PeakQuantity("motor_torque_Nm", "motor torque", "N m"),
    PeakQuantity("motor_power_W", "motor power", "W"),
)


def via_plan(cell: Cell, case: Case) -> ViaPlan:
    """The via plan of ``cell`` in ``case``, its IK branch not yet chosen."""
    task = cell.config.task
    p_V = np.asarray(task.via_points_m, dtype=float)
    on_table = np.array([f == "workpiece" for f in task.via_point_frames])
    return ViaPlan(
        p_WV0=np.where(on_table[:, None], cell.X_WT0.multiply(p_V.T).T, cell.X_WB.multiply(p_V.T).T),
        on_table=on_table,
        axis_W=cell.rail_axis_W,
        stroke_m=cell.config.linear_unit.stroke_m,
        at_table_start=task.via_points_at_table_start,
        kinematics=cell.kinematics,
        revolute=np.array([isinstance(j, RevoluteJoint) for j in cell.robot_joints]),
        via_timing=case.via_timing,
        table_moves=not case.robot_only,
    )


@dc.dataclass(frozen=True)
class CaseModel:
    """One cell in one case: everything the pipeline's stages read, fixed for the whole study."""

    cell: Cell
    case: Case
    dynamics: RobotDynamics
    drive: DriveModel
    linear_unit: LinearUnitModel
    plan: ViaPlan
    fixed_targets: np.ndarray | None  # the joint targets (N, num_joints) when they do not depend on the timing
    piece_nodes: np.ndarray  # Gauss-Legendre rule of each smooth piece of the energy integral, on [0, 1]
    piece_weights: np.ndarray
    solver_nodes: np.ndarray  # Gauss-Legendre nodes of the solver's grid of the peaks, per segment
    min_segment_time_s: float
    limits: Peaks
    position_limits: np.ndarray  # (2, num_joints) the URDF's lower and upper joint limits
    control_points: int | None = (
        None  # K of the free-form B-spline (drake_cell.trajectories.bspline); None: the 434 spline
    )

    @classmethod
    def on_every_branch(
        cls, cell: Cell, case: Case, control_points: int | None = None, name: str | None = None
    ) -> list[CaseModel]:
        """The model on every IK branch within the joint limits (Cell.ik_branches, the preset's first), or on
        the one called ``name``.

        Raises:
            TaskError: no branch reaches the via-points within the joint limits (naming where).
            DrakeCellError: no branch is called ``name`` (naming those there are).
        """
        plan = via_plan(cell, case)
        branches = cell.ik_branches(plan.reference_positions(), every=True, fixed=not plan.targets_move)
        if name is not None:
            named = [b for b in branches if b.name == name]
            if not named:
                raise DrakeCellError(
                    f"branch {name!r}: expected one of {', '.join(b.name for b in branches)} (the IK's branches "
                    "within the joint limits)"
                )
            branches = named
        return [cls.build(cell, case, control_points=control_points, branch=b) for b in branches]

    @classmethod
    def build(
        cls,
        cell: Cell,
        case: Case,
        nodes_per_segment: int | None = None,
        nodes_per_piece: int | None = None,
        control_points: int | None = None,
        branch: IKBranch | None = None,
    ):
        """The model of ``cell`` in ``case``; the node counts default to the preset's numerics. With
        ``control_points``, the robot moves on the free-form B-spline of that many control points per joint.
        ``branch``: the arm's IK branch (default: the preset's, Cell.ik_branches; see :meth:`on_every_branch`).

        Raises:
            TaskError: a via-point out of reach, or beyond the joint limits on the preset's branch.
        """
        cfg = cell.config
        lu = cfg.linear_unit
        plan = via_plan(cell, case)
        if branch is None:
            branch = cell.ik_branches(plan.reference_positions(), fixed=not plan.targets_move)[0]
        elif branch.q.shape != (plan.num_via, len(cell.joint_names)):
            raise DrakeCellError(
                f"branch: expected postures for {plan.num_via} via-points and {len(cell.joint_names)} joints, got "
                f"an array of shape {branch.q.shape}"
            )
        plan = dc.replace(plan, branch=branch)
        drive = DriveModel.from_cell(cell)
        pieces = gauss_legendre(nodes_per_piece or cfg.numerics.quadrature_nodes_per_piece)
        lim = cfg.joint_limits
        fixed = None
        if not plan.targets_move:
            fixed = plan.joint_targets(np.ones(plan.num_vars))[0]
        return cls(
            cell=cell,
            case=case,
            dynamics=cell.dynamics,
            drive=drive,
            linear_unit=LinearUnitModel(
                mass=cell.table_mass_kg,
                viscous=lu.viscous_friction_Ns_per_m + cell.rail_damping_Ns_per_m,
                coulomb=lu.coulomb_friction_N,
                resistance=lu.resistance_ohm,
                force_constant=lu.force_constant_N_per_A,
                back_emf=lu.back_emf_Vs_per_m,
            ),
            plan=plan,
            fixed_targets=fixed,
            piece_nodes=pieces[0],
            piece_weights=pieces[1],
            solver_nodes=gauss_legendre(nodes_per_segment or cfg.numerics.solver_nodes_per_segment)[0],
            min_segment_time_s=cfg.numerics.min_segment_time_s,
            limits=Peaks(
                speed=np.array([j.max_speed for j in lim]),
                acceleration=np.array([j.max_acceleration for j in lim]),
                jerk=np.array([j.max_jerk for j in lim]),
                motor_torque_Nm=drive.peak_torque[:, 0],
                motor_power_W=drive.peak_power[:, 0],
            ),
            position_limits=cell.position_limits,
            control_points=None if control_points is None else checked_control_points(control_points),
        )

    @property
    def branch(self) -> IKBranch:
        assert self.plan.branch is not None  # set by build
        return self.plan.branch

    @property
    def num_via(self) -> int:
        return self.plan.num_via

    @property
    def num_segments(self) -> int:
        return self.plan.num_via - 1

    @property
    def num_joints(self) -> int:
        return len(self.cell.joint_names)

    @property
    def num_vars(self) -> int:
        """The timing vector's length: T_1..T_{N-1}[, t_a] (the 434's durations, the B-spline's pass times)."""
        return self.plan.num_vars

    @property
    def num_spline_segments(self) -> int:
        """The robot's polynomial pieces: the 434's segments between via-points, or the B-spline's knot intervals."""
        return self.num_segments if self.control_points is None else self.control_points - DEGREE

    @property
    def num_decision_vars(self) -> int:
        """The decision vector's length: the timing vector, then the B-spline's control points (K x nj, by row)."""
        return self.num_vars + (0 if self.control_points is None else self.num_joints * self.control_points)

    def joint_targets(
        self, x: np.ndarray, gradient: bool = False, clamp: bool = False
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """The via-points in joint space (N, nj) of the timing vector x, and d q / dx (nvar, N, nj) if asked: the via
        plan's (ViaPlan.joint_targets), or the fixed targets where they do not depend on the timing."""
        if self.fixed_targets is None:
            return self.plan.joint_targets(x, gradient, clamp)
        return self.fixed_targets, np.zeros((self.num_vars, *self.fixed_targets.shape)) if gradient else None

    def vector(self, timing: Timing) -> np.ndarray:
        """The timing vector x = (T_1..T_{N-1}[, t_a]) of a checked timing (t_a = T/3 unless given)."""
        t = timing.check(self.num_via, self.case.robot_only)
        T = np.asarray(t.segment_times_s)
        if self.case.robot_only:
            return T
        assert t.accel_time_s is not None  # a checked timing of the moving table has its t_a
        return np.append(T, t.accel_time_s)

    def timing(self, x: np.ndarray) -> Timing:
        """The typed timing of a timing (or decision) vector."""
        nseg = self.num_segments
        return Timing(tuple(np.asarray(x[:nseg], dtype=float)), None if self.case.robot_only else float(x[nseg]))

"""The robot's kinematics, read from the plant: where its tool frame is, and the joints that put it at a point.

Two kinds, with one interface (branches, inverse, inverse_jacobian, reach_excess, reach_scale_m):
ScaraKinematics, analytic; SerialKinematics, numerical, for any other serial chain.

An arm reaches most points in several ways (a SCARA with its elbow on either side; a 6-axis arm with its
shoulder, elbow and wrist each one way or the other). An IKBranch is one of them, fixed for a whole task: the
joint positions at every via-point, within the URDF's position limits. The inverse kinematics of moving
via-points follows a branch continuously from its reference, so that its answer depends on the branch and the
points only, never on what was solved before.

A SCARA-type chain (drives R, R, P with the two revolute axes parallel to the prismatic one) gets the
analytic inverse: its geometry (a point on the first axis, the axis direction, the planar offsets of the
second axis and of the tool, the axis signs, the vertical offsets) is read off the plant's frames at
q = 0, so a base placed anywhere, any joint origins and a tool flange offset are honoured. In the frame S
(z along the common axis, origin on the first axis):

    p_S(q) = Rz(s1 q1) (c1 + Rz(s2 q2) (c2 + s3 q3 z))

with c1 from the first axis to the second and c2 from the second axis to the tool at q = 0.
"""

from __future__ import annotations

import dataclasses as dc
from collections.abc import Sequence

import numpy as np
from pydrake.math import RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable, Joint, PrismaticJoint, RevoluteJoint
from pydrake.solvers import Solve
from pydrake.systems.framework import Context

from drake_cell.errors import DrakeCellError, PresetError, TaskError

PARALLEL_TOLERANCE = 1e-9  # |sin| of the angle between axes that count as parallel


def joint_axis_W(plant: MultibodyPlant, context: Context, joint: Joint) -> np.ndarray:
    """A 1-dof joint's axis in the world at the context's positions (unit vector)."""
    # a 1-dof joint that is not revolute is a PrismaticJoint
    axis_F = joint.revolute_axis() if isinstance(joint, RevoluteJoint) else joint.translation_axis()  # pyright: ignore[reportAttributeAccessIssue]
    R_WF = plant.CalcRelativeTransform(context, plant.world_frame(), joint.frame_on_parent()).rotation()
    return R_WF @ np.asarray(axis_F, dtype=float)


def is_scara(plant: MultibodyPlant, joints: list[Joint]) -> bool:
    """Whether the drives are R, R, P with parallel axes (at q = 0; they stay parallel, turning about them)."""
    kinds = (RevoluteJoint, RevoluteJoint, PrismaticJoint)
    if len(joints) != 3 or not all(isinstance(j, k) for j, k in zip(joints, kinds, strict=True)):
        return False
    context = plant.CreateDefaultContext()
    axes = [joint_axis_W(plant, context, j) for j in joints]
    return all(np.linalg.norm(np.cross(axes[0], a)) <= PARALLEL_TOLERANCE for a in axes[1:])


def _rotation_to_z(axis: np.ndarray) -> np.ndarray:
    """R_WS of a frame S whose z is ``axis`` (its x, y: any orthonormal completion; the identity for +z)."""
    z = axis / np.linalg.norm(axis)
    if np.allclose(z, [0.0, 0.0, 1.0], atol=0.0, rtol=0.0):
        return np.eye(3)
    x = np.cross([0.0, 1.0, 0.0] if abs(z[1]) < 0.9 else [1.0, 0.0, 0.0], z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


POSITION_LIMIT_TOLERANCE = 1e-9  # rad or m: an IK solution this far past a URDF limit counts as within


@dc.dataclass(frozen=True)
class IKBranch:
    """One branch of the arm's inverse kinematics for a task: the joint positions q (N, nj) with the tool at
    p_W (N, 3), each via-point's, within the URDF's limits. ``elbow_sign``: a SCARA's planar elbow (+1 or -1),
    which decides its analytic IK; 0 for a numerical branch, which the IK follows from q."""

    name: str
    p_W: np.ndarray
    q: np.ndarray
    elbow_sign: float = 0.0

    def to_json(self) -> dict:
        return {"name": self.name, "p_W": self.p_W.tolist(), "q": self.q.tolist(), "elbow_sign": self.elbow_sign}

    @classmethod
    def from_json(cls, data: dict) -> IKBranch:
        """The branch of to_json()'s data; DrakeCellError naming the field that is malformed."""
        if not isinstance(data, dict) or set(data) != {"name", "p_W", "q", "elbow_sign"}:
            raise DrakeCellError("branch: expected an object with name, p_W, q and elbow_sign")
        p_W, q = np.asarray(data["p_W"], dtype=float), np.asarray(data["q"], dtype=float)
        if p_W.ndim != 2 or p_W.shape[1] != 3 or q.ndim != 2 or len(q) != len(p_W) or not np.all(np.isfinite(q)):
            raise DrakeCellError("branch: expected p_W (N, 3) and q (N, joints) of finite numbers")
        if not isinstance(data["name"], str) or data["elbow_sign"] not in (-1.0, 0.0, 1.0):
            raise DrakeCellError("branch: expected a name and an elbow_sign of -1, 0 or 1")
        return cls(data["name"], p_W, q, float(data["elbow_sign"]))


def limits_excess(q: np.ndarray, limits: np.ndarray, names: Sequence[str], what: str) -> str | None:
    """None if every q (N, nj) lies within ``limits`` (2, nj); else the first via-point and joint beyond them,
    in words (``what`` names the rows: e.g. "via-point")."""
    beyond = (q < limits[0] - POSITION_LIMIT_TOLERANCE) | (q > limits[1] + POSITION_LIMIT_TOLERANCE)
    if not beyond.any():
        return None
    k, j = (int(i[0]) for i in np.nonzero(beyond))
    return f"{what} {k + 1}: {names[j]} at {q[k, j]:.4g}, beyond its URDF limits {limits[0, j]:g} .. {limits[1, j]:g}"


@dc.dataclass(frozen=True)
class ScaraKinematics:
    """The analytic kinematics of a SCARA-type chain, with its geometry from the plant (see the module)."""

    p_WO: np.ndarray  # a point on the first axis (the first joint's frame origin)
    R_WS: np.ndarray  # frame S: z along the first axis
    c1: np.ndarray  # (3,) in S: first axis point -> second axis point, at q = 0
    c2: np.ndarray  # (3,) in S: second axis point -> tool, at q = 0
    signs: np.ndarray  # (3,) +1 or -1: each joint's axis along +z_S or -z_S

    @classmethod
    def from_plant(cls, plant: MultibodyPlant, joints: list[Joint], tool: Frame):
        context = plant.CreateDefaultContext()
        a1 = joint_axis_W(plant, context, joints[0])
        R_WS = _rotation_to_z(a1)
        world = plant.world_frame()
        p_WO = plant.CalcRelativeTransform(context, world, joints[0].frame_on_parent()).translation()
        p_W2 = plant.CalcRelativeTransform(context, world, joints[1].frame_on_parent()).translation()
        p_WT = plant.CalcRelativeTransform(context, world, tool).translation()
        signs = np.array([float(np.sign(R_WS[:, 2] @ joint_axis_W(plant, context, j))) for j in joints])
        R_SW = R_WS.T
        # pydrake's stubs type translation() as ndarray[float64[3, 1]], which numpy's stubs read as a shape
        return cls(p_WO, R_WS, R_SW @ (p_W2 - p_WO), R_SW @ (p_WT - p_W2), signs)  # pyright: ignore[reportArgumentType, reportOperatorIssue]

    @property
    def link_lengths(self) -> np.ndarray:
        """The planar distances: first axis to second, second axis to the tool."""
        return np.array([np.hypot(*self.c1[:2]), np.hypot(*self.c2[:2])])

    @property
    def reach_scale_m(self) -> float:
        """A length to measure reach violations by: the arm's planar reach."""
        return float(np.sum(self.link_lengths))

    def forward(self, q: np.ndarray) -> np.ndarray:
        """p_W of the tool (n, 3) at joint positions q (n, 3)."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        t1, t2, d3 = self.signs[:, None] * q.T
        c1, c2 = self.c1, self.c2
        x2 = np.cos(t2) * c2[0] - np.sin(t2) * c2[1] + c1[0]
        y2 = np.sin(t2) * c2[0] + np.cos(t2) * c2[1] + c1[1]
        p_S = np.stack([np.cos(t1) * x2 - np.sin(t1) * y2, np.sin(t1) * x2 + np.cos(t1) * y2, c1[2] + c2[2] + d3], -1)
        return self.p_WO + p_S @ self.R_WS.T

    def _planar(self, p_W: np.ndarray) -> np.ndarray:
        """The points in S relative to the first axis (n, 3)."""
        return (np.atleast_2d(np.asarray(p_W, dtype=float)) - self.p_WO) @ self.R_WS

    def reach_excess(self, p_W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """How far (m) each point lies outside the annulus |L1 - L2| <= r <= L1 + L2 (<= 0 inside), and its
        gradient with respect to p_W (n, 3)."""
        L1, L2 = self.link_lengths
        d = self._planar(p_W)
        r = np.hypot(d[:, 0], d[:, 1])
        excess = np.maximum(r - (L1 + L2), abs(L1 - L2) - r)
        dr_S = np.zeros_like(d)
        dr_S[:, :2] = d[:, :2] / np.maximum(r, 1e-12)[:, None]
        beyond = r >= max(L1, L2)  # the outer bound is the nearer one, else the inner
        return excess, np.where(beyond[:, None], dr_S, -dr_S) @ self.R_WS.T

    def branches(
        self, p_W: np.ndarray, elbow_sign: float, revolute: np.ndarray, limits: np.ndarray, clamp: bool = False
    ) -> list[IKBranch]:
        """Both elbow branches at the via-points p_W (N, 3), the preset's ``elbow_sign`` first, named
        "elbow+" (q2 > 0 for the paper's SCARA) and "elbow-"; each revolute joint turning the short way from one
        via-point to the next within its limits (turned_into_limits). Raises TaskError naming the first
        via-point out of reach, unless ``clamp`` (the IK clamped at the edge of the reach)."""
        out = []
        for sign in (elbow_sign, -elbow_sign):
            q = turned_into_limits(self.inverse(p_W, sign, "via-point", clamp), revolute, limits)
            out.append(IKBranch("elbow+" if sign > 0 else "elbow-", np.array(p_W, dtype=float), q, sign))
        return out

    def inverse(self, p_W: np.ndarray, elbow_sign: float, label: str = "point", clamp: bool = False) -> np.ndarray:
        """Joint positions (n, 3) putting the tool at p_W (n, 3), with the planar elbow on the side of
        ``elbow_sign`` (+1 or -1); angles in (-pi, pi].

        Raises TaskError naming the first point out of reach and by how many millimetres; with
        ``clamp`` (inside the solver, which constrains the reach) the elbow is clamped instead."""
        p_W = np.atleast_2d(np.asarray(p_W, dtype=float))
        L1, L2 = self.link_lengths
        excess, _ = self.reach_excess(p_W)
        if not clamp and np.any(excess > 0):
            k = int(np.argmax(excess > 0))
            raise TaskError(
                f"{label} {k + 1} at {np.round(p_W[k], 4).tolist()} m is out of the robot's reach "
                f"by {1e3 * excess[k]:.1f} mm"
            )
        x, y, z = self._planar(p_W).T
        c1, c2 = self.c1, self.c2
        cos_b = np.clip((x**2 + y**2 - L1**2 - L2**2) / (2 * L1 * L2), -1.0, 1.0)
        beta = elbow_sign * np.arccos(cos_b)
        alpha = np.arctan2(y, x) - np.arctan2(L2 * np.sin(beta), L1 + L2 * np.cos(beta))
        phi1, phi2 = np.arctan2(c1[1], c1[0]), np.arctan2(c2[1], c2[0])
        t1 = alpha - phi1 if phi1 else alpha
        t2 = beta + phi1 - phi2 if phi1 or phi2 else beta
        t1, t2 = _wrap(t1), _wrap(t2)
        d3 = z - c1[2] - c2[2] if c1[2] or c2[2] else z
        return np.stack([t1, t2, d3], -1) * self.signs

    def vertical_positions(self, p_W: np.ndarray) -> np.ndarray:
        """The prismatic joint's position (n,) that puts the tool at the height of each point p_W (n, 3)."""
        z = self._planar(p_W)[:, 2]
        return (z - self.c1[2] - self.c2[2]) * self.signs[2]

    def inverse_jacobian(self, q: np.ndarray) -> np.ndarray:
        """dq/dp_W (n, 3, 3) at joint positions q (n, 3): the inverse of the tool's position Jacobian.

        At the edge of the reach (a straight elbow) the Jacobian is singular: there, where the solver's
        clamped IK puts a point it has not yet brought back into reach, this is the pseudo-inverse."""
        q = np.atleast_2d(q)
        t1, t2 = self.signs[0] * q[:, 0], self.signs[1] * q[:, 1]
        c1, c2 = self.c1, self.c2
        # planar positions in S: the second axis a = Rz(t1) c1, the tool p = a + Rz(t1 + t2) c2
        ax, ay = np.cos(t1) * c1[0] - np.sin(t1) * c1[1], np.sin(t1) * c1[0] + np.cos(t1) * c1[1]
        t12 = t1 + t2
        bx, by = np.cos(t12) * c2[0] - np.sin(t12) * c2[1], np.sin(t12) * c2[0] + np.cos(t12) * c2[1]
        J = np.zeros((len(q), 3, 3))
        J[:, 0, 0], J[:, 1, 0] = -(ay + by) * self.signs[0], (ax + bx) * self.signs[0]
        J[:, 0, 1], J[:, 1, 1] = -by * self.signs[1], bx * self.signs[1]
        J[:, 2, 2] = self.signs[2]
        return np.linalg.pinv(J) @ self.R_WS.T  # dq/dp_S dp_S/dp_W


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Angles in (-pi, pi] (unchanged where they already are)."""
    return np.where(np.abs(angle) > np.pi, np.mod(angle + np.pi, 2 * np.pi) - np.pi, angle)


def turned_into_limits(q: np.ndarray, revolute: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """q (N, nj) with each revolute joint turning the short way from one via-point to the next, by whole turns
    of the same pose (an analytic IK's angles are in (-pi, pi]: a task straddling +-pi would otherwise send
    the arm the long way round), and the long way where the short one leaves the joint's limits. A via-point
    no whole turn brings within the limits keeps the short way's angle (beyond: the caller's check)."""
    q = np.array(q, dtype=float)
    q[:, revolute] = np.unwrap(q[:, revolute], axis=0)
    turns = 2 * np.pi * np.arange(-2, 3)
    for j in np.flatnonzero(revolute):
        for k in range(len(q)):
            candidates = q[k, j] + turns
            within = candidates[(candidates >= limits[0, j]) & (candidates <= limits[1, j])]
            if within.size:
                previous = q[k, j] if k == 0 else q[k - 1, j]
                q[k, j] = within[np.argmin(np.abs(within - previous))]
    return q


def nearest_turn(q: np.ndarray, reference: np.ndarray, revolute: np.ndarray) -> np.ndarray:
    """q (N, nj) with each revolute joint's angle turned by whole turns to the nearest to ``reference``
    (N, nj): the same poses, on the branch's side of every turn."""
    q = np.array(q, dtype=float)
    turns = np.round((reference[:, revolute] - q[:, revolute]) / (2 * np.pi))
    q[:, revolute] += 2 * np.pi * turns  # exactly q where no turn is needed
    return q


IK_TOLERANCE = 1e-12  # m and rad: the pose error at which a numerical IK solution is exact
IK_SOLVED = 1e-9  # m and rad: the largest pose error of a point the IK reaches
NEWTON_ITERATIONS = 30
# The farthest (m) a via-point moves per Newton solve when the IK follows a branch to it: well inside the
# region where Newton's method converges to the solution it starts near (the arm's links are 0.1-0.3 m).
CONTINUATION_STEP_M = 0.02
# The postures the search for branches starts Drake's InverseKinematics from, beyond robot.ik_seed: the zero
# posture and this many uniformly random ones within the joint limits (a fixed seed: the same branches every
# run). On irb120_rail with every joint's limits widened to +-3.1 rad (4 branches then), 32 starts found 3 of
# them and 128 all 4; with its own limits, one branch.
BRANCH_SEARCH_STARTS = 128
BRANCH_SEARCH_RNG_SEED = 0
SAME_POSTURE_RAD = 1e-4  # two branches within this at every via-point (modulo 2 pi) are one


class SerialKinematics:
    """The kinematics of any other serial chain, by the plant: Drake's InverseKinematics, with the joint limits,
    finds each branch's postures at the via-points (the tool's position, and its orientation when the task
    gives one), each via-point seeded by the previous one's solution so that a branch's postures belong
    together; Newton's method on the square pose equations then follows a via-point that moves with the table
    from its branch's posture, and the implicit function theorem gives dq/dp exactly.

    The pose equations are square: 3 position equations for a 3-joint chain, 3 position and 3 orientation
    equations for a 6-joint one. The reach bound is a sphere about the second joint's origin whose radius
    is the chain's length beyond it (an outer bound: a point inside it the arm cannot reach is an IK error).
    """

    def __init__(self, plant: MultibodyPlant, joints: list[Joint], tool: Frame, R_WTool, limits: np.ndarray):
        nj = len(joints)
        if nj == 6 and R_WTool is None:
            raise PresetError(
                "task.tool_rpy: a 6-joint arm's IK needs the tool's orientation (roll, pitch, yaw in rad, in the "
                "workpiece frame)"
            )
        if nj != (3 if R_WTool is None else 6):
            need = "3 joints, or 6 with task.tool_rpy"
            raise PresetError(f"motors: a {nj}-joint chain's IK is not square here (expected {need})")
        self.plant, self.joints, self.tool, self.R_WTool = plant, joints, tool, R_WTool
        self.limits = limits
        self.context = plant.CreateDefaultContext()
        self.q_index = np.array([j.position_start() for j in joints])
        home = plant.CreateDefaultContext()
        world = plant.world_frame()
        points = [plant.CalcRelativeTransform(home, world, j.frame_on_parent()).translation() for j in joints[1:]]
        points.append(plant.CalcRelativeTransform(home, world, tool).translation())
        self.p_W2 = points[0]  # the second joint's origin (on the first axis for an arm like the IRB 120)
        self.reach_scale_m = float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))

    def _set(self, q: np.ndarray) -> None:
        full = np.zeros(self.plant.num_positions())
        full[self.q_index] = q
        self.plant.SetPositions(self.context, full)  # pyright: ignore[reportArgumentType]  # pydrake stub: ndarray[float64]

    def _error_and_jacobian(self, q: np.ndarray, p_W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The tool's pose error (position; then orientation as a rotation vector in W) and its Jacobian."""
        self._set(q)
        plant, world = self.plant, self.plant.world_frame()
        X = plant.CalcRelativeTransform(self.context, world, self.tool)
        # pydrake's stubs type arrays as ndarray[float64[...]], which numpy's stubs read as a shape
        J = plant.CalcJacobianSpatialVelocity(
            self.context,
            JacobianWrtVariable.kQDot,
            self.tool,
            np.zeros(3),  # pyright: ignore[reportArgumentType]
            world,
            world,
        )[:, self.q_index]  # rows: angular, then translational
        err = X.translation() - p_W
        if self.R_WTool is None:
            return err, J[3:]
        aa = (self.R_WTool.inverse() @ X.rotation()).ToAngleAxis()
        rot = self.R_WTool.matrix() @ (aa.angle() * aa.axis())
        return np.concatenate([err, rot]), np.vstack([J[3:], J[:3]])

    def _newton(self, q: np.ndarray, p_W: np.ndarray) -> tuple[np.ndarray, float]:
        for _ in range(NEWTON_ITERATIONS):
            err, J = self._error_and_jacobian(q, p_W)
            if np.max(np.abs(err)) <= IK_TOLERANCE:
                break
            q = q - np.linalg.lstsq(J, err, rcond=None)[0]
        err, _ = self._error_and_jacobian(q, p_W)
        return q, float(np.max(np.abs(err)))

    def _follow(self, q0: np.ndarray, p0: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, float]:
        """The posture at p reached from the posture q0 at p0 along the straight line, in steps of at most
        CONTINUATION_STEP_M (the branch of q0 by continuation), and the pose error left there."""
        steps = max(1, int(np.ceil(np.linalg.norm(p - p0) / CONTINUATION_STEP_M)))
        q, residual = q0, 0.0
        for i in range(1, steps + 1):
            q, residual = self._newton(q, p0 + (p - p0) * (i / steps))
        return q, residual

    def _drake_ik(self, seed: np.ndarray, p_W: np.ndarray) -> np.ndarray:
        """Drake's InverseKinematics for one point, from a seed, within the joint limits: the posture nearest
        to the seed."""
        ik = InverseKinematics(self.plant, with_joint_limits=True)
        world = self.plant.world_frame()
        ik.AddPositionConstraint(self.tool, np.zeros(3), world, p_W, p_W)  # pyright: ignore[reportArgumentType]  # pydrake stub: ndarray[float64]
        if self.R_WTool is not None:
            ik.AddOrientationConstraint(world, self.R_WTool, self.tool, RotationMatrix(), 0.0)
        q = ik.q()
        others = np.setdiff1d(np.arange(self.plant.num_positions()), self.q_index)
        full_seed = np.zeros(self.plant.num_positions())
        full_seed[self.q_index] = seed
        prog = ik.get_mutable_prog()
        if others.size:
            prog.AddBoundingBoxConstraint(0.0, 0.0, q[others])
        # pydrake's stubs type arrays as ndarray[float64[...]], which numpy's stubs read as a shape
        prog.AddQuadraticErrorCost(np.eye(len(self.q_index)), seed, q[self.q_index])  # pyright: ignore[reportCallIssue, reportArgumentType]
        result = Solve(prog, full_seed)  # pyright: ignore[reportArgumentType]
        return np.asarray(result.GetSolution(q))[self.q_index]

    def _postures_from(self, seed: np.ndarray, p_W: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
        """The postures (N, nj) at the via-points p_W (N, 3), each by Drake's IK from the previous one's (the
        first from ``seed``) and polished by Newton's method; the largest pose error, and each point's."""
        q = np.empty((len(p_W), len(self.joints)))
        residuals = np.empty(len(p_W))
        previous = seed
        for k, p in enumerate(p_W):
            q[k], residuals[k] = self._newton(self._drake_ik(previous, p), p)
            previous = q[k]
        return q, float(residuals.max()), residuals

    @property
    def joint_names(self) -> list[str]:
        return [j.name() for j in self.joints]

    @property
    def revolute(self) -> np.ndarray:
        """(nj,) bool: the revolute joints (whose postures repeat every whole turn)."""
        return np.array([isinstance(j, RevoluteJoint) for j in self.joints])

    def branch_from_seed(self, seed: np.ndarray, p_W: np.ndarray, name: str) -> IKBranch:
        """The branch whose first posture is the one nearest to ``seed``. Raises TaskError naming the first
        via-point the arm cannot reach, or the first joint an IK solution cannot keep within its limits."""
        q, _, residuals = self._postures_from(np.asarray(seed, dtype=float), p_W)
        bad = np.flatnonzero(residuals > IK_SOLVED)
        if bad.size:
            k = int(bad[0])
            what = "position and orientation" if self.R_WTool is not None else "position"
            raise TaskError(
                f"via-point {k + 1} at {np.round(p_W[k], 4).tolist()} m is out of the robot's reach within its "
                f"joint limits (the IK's {what} error stays {1e3 * residuals[k]:.1f} mm or mrad)"
            )
        beyond = limits_excess(q, self.limits, self.joint_names, "via-point")
        if beyond is not None:
            raise TaskError(f"{beyond}: no IK solution within the limits from this branch's seed")
        return IKBranch(name, np.array(p_W, dtype=float), q)

    def branches(self, p_W: np.ndarray, seed: np.ndarray | None) -> list[IKBranch]:
        """Every branch within the joint limits that the search finds at the via-points p_W (N, 3): Drake's IK
        at the first via-point from ``seed`` (robot.ik_seed) first, then from the zero posture and
        BRANCH_SEARCH_STARTS random ones; each distinct first posture (modulo whole turns) continued over the
        via-points. Named "B1", "B2", ... in that order. Raises TaskError (the first start's) when none is."""
        lo, hi = np.maximum(self.limits[0], -np.pi), np.minimum(self.limits[1], np.pi)
        rng = np.random.default_rng(BRANCH_SEARCH_RNG_SEED)
        starts = [np.zeros(len(self.joints)), *rng.uniform(lo, hi, (BRANCH_SEARCH_STARTS, len(self.joints)))]
        if seed is not None:
            starts.insert(0, np.asarray(seed, dtype=float))
        firsts: list[np.ndarray] = []
        for start in starts:
            q, residual, _ = self._postures_from(start, p_W[:1])
            if residual > IK_SOLVED or limits_excess(q, self.limits, self.joint_names, "via-point") is not None:
                continue
            d = q[0] - np.array(firsts).reshape(-1, len(self.joints))
            d[:, self.revolute] = np.mod(d[:, self.revolute] + np.pi, 2 * np.pi) - np.pi  # whole turns apart
            if not np.any(np.all(np.abs(d) < SAME_POSTURE_RAD, axis=1)):
                firsts.append(q[0])
        found: list[IKBranch] = []
        first_error: TaskError | None = None
        for q_first in firsts or starts[:1]:
            try:
                found.append(self.branch_from_seed(q_first, p_W, f"B{len(found) + 1}"))
            except TaskError as e:
                first_error = first_error or e
        if not found:
            assert first_error is not None  # every start failed with its reason
            raise first_error
        return found

    def inverse(
        self, p_W: np.ndarray, starts: tuple[np.ndarray, np.ndarray], label: str = "point", clamp: bool = False
    ) -> np.ndarray:
        """Joint positions (n, nj) putting the tool at p_W (n, 3) (with the task's orientation), each point
        followed from its start: the posture q0[k] (n, nj) with the tool at p0[k] (n, 3), ``starts = (p0, q0)``
        (a branch's reference, or a nearer solution of the same branch). TaskError on a point it cannot reach,
        unless ``clamp``."""
        p_W = np.atleast_2d(np.asarray(p_W, dtype=float))
        p0, q0 = starts
        out = np.empty((len(p_W), len(self.joints)))
        for k, p in enumerate(p_W):
            out[k], residual = self._follow(q0[k], p0[k], p)
            if residual > IK_SOLVED and not clamp:
                what = "position and orientation" if self.R_WTool is not None else "position"
                raise TaskError(
                    f"{label} {k + 1} at {np.round(p, 4).tolist()} m is out of the robot's reach "
                    f"(the IK's {what} error stays {1e3 * residual:.1f} mm or mrad)"
                )
        return out

    def inverse_jacobian(self, q: np.ndarray) -> np.ndarray:
        """dq/dp_W (n, nj, 3): the pose equations' Jacobian inverted, the orientation held (the implicit
        function theorem at a solution)."""
        out = []
        for q_k in np.atleast_2d(q):
            self._set(q_k)
            _, J = self._error_and_jacobian(q_k, np.zeros(3))
            out.append(np.linalg.pinv(J)[:, :3])
        return np.array(out)

    def reach_excess(self, p_W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """How far (m) each point lies outside the sphere of the chain's length about its second joint (<= 0
        inside), and its gradient with respect to p_W (n, 3)."""
        d = np.atleast_2d(np.asarray(p_W, dtype=float)) - self.p_W2
        r = np.linalg.norm(d, axis=1)
        return r - self.reach_scale_m, d / np.maximum(r, 1e-12)[:, None]

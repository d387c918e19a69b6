"""The cell: the URDF in a MultibodyPlant, with the preset's drives, and its dynamics compiled.

The plant (Drake's Parser on the URDF) is the one source of the mechanics: link
masses and inertias, gear ratios and rotor inertias (``drake:gear_ratio``,
``drake:rotor_inertia``; the plant adds the reflected inertia), the table's
moving mass. Its inverse dynamics (Eq. 1 without friction, gravity included) are
built once with the symbolic scalar type and compiled into vectorised numpy
functions over all time samples, with their Jacobians for exact gradients.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses as dc
import logging
import math
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterator, Mapping
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    BodyIndex,
    Frame,
    Joint,
    PrismaticJoint,
    RevoluteJoint,
    RigidBody,
    RotationalInertia,
    SpatialInertia,
)
from pydrake.symbolic import Jacobian
from pydrake.systems.framework import Context

from drake_cell.cell.config import CellConfig, config_from_dict, config_to_dict, load_config, validated, with_changes
from drake_cell.cell.kinematics import (
    IKBranch,
    ScaraKinematics,
    SerialKinematics,
    is_scara,
    joint_axis_W,
    limits_excess,
)
from drake_cell.cell.presets import preset_path
from drake_cell.errors import PresetError, TaskError, expect_type
from drake_cell.numerics.symbolic_numpy import compile_expressions, compile_with_derivatives, symbolic_inverse_dynamics

# A URDF's size: the shipped cells' are 7-10 kB, published arms' (meshes apart) tens of kB; a file of 16 MB is
# no robot description.
MAX_URDF_BYTES = 16_000_000


@dc.dataclass(frozen=True)
class RobotDynamics:
    """Vectorised inverse dynamics of the robot's joints, from the plant.

    ``tau(q, v, a)``: joint torques/forces (nj, n) for states (nj, n) each.
    ``tau_and_jacobians(q, v, a)``: tau and d tau/dq, d tau/dv, d tau/da stacked (3, nj, nj, n), in one pass.
    """

    tau: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
    tau_and_jacobians: Callable[[np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


def check_urdf(urdf: Path) -> None:
    """What Drake's parser would take with a warning or a crash: a non-finite number in any attribute (it reads
    "nan" and "inf"), a negative mass or an impossible inertia of a link, a joint's lower limit above its upper.
    PresetError naming the element otherwise; a file above MAX_URDF_BYTES is refused before it is parsed."""
    size = urdf.stat().st_size
    if size > MAX_URDF_BYTES:
        raise PresetError(f"{urdf.name}: {size / 1e6:.3g} MB, expected a URDF of at most {MAX_URDF_BYTES / 1e6:g} MB")
    try:
        root = ET.parse(urdf).getroot()
    except ET.ParseError as e:
        raise PresetError(f"{urdf.name}: not valid XML ({e})") from None
    for element in root.iter():
        for key, value in element.attrib.items():
            for token in value.split():
                try:
                    number = float(token)
                except ValueError:
                    continue
                if not math.isfinite(number):
                    owner = element.get("name") or element.tag
                    raise PresetError(
                        f"{urdf.name}: <{element.tag}> {owner!r}: {key}={value!r}, expected finite numbers"
                    )
    for link in root.iter("link"):
        name, mass, inertia = link.get("name"), link.find("inertial/mass"), link.find("inertial/inertia")
        m = _number(mass, "value", 0.0)
        if m is not None and m < 0:
            raise PresetError(f"link {name!r}: expected a mass >= 0, got {m:g} kg")
        if inertia is not None:
            moments = [_number(inertia, k, 0.0) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")]
            if None not in moments and not RotationalInertia(*moments).CouldBePhysicallyValid():
                raise PresetError(
                    f"link {name!r}: its inertia (ixx, iyy, izz, ixy, ixz, iyz) = {moments} is not physically valid"
                )
            if m == 0 and None not in moments and any(moments):
                raise PresetError(f"link {name!r}: expected a positive mass with its non-zero inertia, got 0 kg")
    if not root.get("name"):
        raise PresetError(f"{urdf.name}: expected a name for the <robot>")
    for joint in root.findall("joint"):
        limit = joint.find("limit")
        lo, hi = _number(limit, "lower", -math.inf), _number(limit, "upper", math.inf)
        if lo is not None and hi is not None and lo > hi:
            raise PresetError(f"joint {joint.get('name')!r}: its lower limit {lo:g} is above its upper limit {hi:g}")
        for key in ("velocity", "effort"):
            value = _number(limit, key, 0.0)
            if value is not None and value < 0:
                raise PresetError(f"joint {joint.get('name')!r}: expected a limit {key} >= 0, got {value:g}")


def _number(element, attribute: str, default: float) -> float | None:
    """A numeric attribute of an element (its default if either is missing; None if it is not a number:
    the parser then says so)."""
    if element is None or element.get(attribute) is None:
        return default
    try:
        return float(element.get(attribute))
    except ValueError:
        return None


class _HeldRecords(logging.Handler):
    def __init__(self):
        super().__init__()
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)


@contextlib.contextmanager
def drake_warnings_held() -> Iterator[None]:
    """Drake's log records of the block, held back: logged as usual when the block ends normally, dropped when
    it raises (a model that is then rejected says what is wrong in its one-line error, without Drake's
    warnings about the same file before it)."""
    logger = logging.getLogger("drake")
    held, handlers, propagate = _HeldRecords(), logger.handlers[:], logger.propagate
    for handler in handlers:
        logger.removeHandler(handler)
    logger.addHandler(held)
    logger.propagate = False
    try:
        yield
    finally:
        logger.removeHandler(held)
        for handler in handlers:
            logger.addHandler(handler)
        logger.propagate = propagate
    for record in held.records:  # the block ended normally
        logger.handle(record)


def build_plant(cfg: CellConfig) -> tuple[MultibodyPlant, Context]:
    """Parses the preset's URDF into a finalised plant; returns it with a context holding the preset."""
    check_urdf(cfg.urdf_path)
    plant = MultibodyPlant(time_step=0.0)
    try:
        # pydrake's stubs: AddModels(os.PathLike), though it takes a str; arrays as ndarray[float64[...]] (a shape)
        Parser(plant).AddModels(str(cfg.urdf_path))  # pyright: ignore[reportArgumentType]
        plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -cfg.gravity_m_per_s2])  # pyright: ignore[reportArgumentType]
        plant.Finalize()
    except (RuntimeError, ValueError, SystemExit) as e:  # Drake's parser and plant say what, on their first line
        message = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        message = message.replace(f"{cfg.urdf_path}:", "line ").replace(": error: ", ": ")
        raise PresetError(f"{cfg.urdf_path.name}: {message}") from None
    return plant, plant.CreateDefaultContext()


@dc.dataclass(frozen=True)
class Roles:
    """The URDF's parts the preset names: the robot's drives in order, the rail, the tool and workpiece frames."""

    robot_joints: tuple[Joint, ...]
    table_joint: PrismaticJoint
    tool_frame: Frame
    workpiece_frame: Frame
    base_body: RigidBody  # the body the robot's first joint is mounted on, fixed in the world


def _joint(plant: MultibodyPlant, name: str, field: str) -> Joint:
    if not plant.HasJointNamed(name):
        names = sorted(plant.get_joint(i).name() for i in plant.GetJointIndices())
        raise PresetError(f"{field}: no joint named {name!r} in the URDF (its joints: {', '.join(names)})")
    joint = plant.GetJointByName(name)
    if joint.num_positions() != 1 or not isinstance(joint, (RevoluteJoint, PrismaticJoint)):
        raise PresetError(f"{field}: joint {name!r} is {joint.type_name()}, expected a revolute or prismatic joint")
    return joint


def _frame(plant: MultibodyPlant, name: str, field: str) -> Frame:
    if not plant.HasFrameNamed(name):
        raise PresetError(f"{field}: no link or frame named {name!r} in the URDF")
    return plant.GetFrameByName(name)


def resolve_roles(plant: MultibodyPlant, cfg: CellConfig) -> Roles:
    """The parts the preset names, checked to fit their roles: a serial chain of 1-dof robot joints on a base
    fixed in the world, the tool frame on its last link, a prismatic rail on the world carrying the workpiece
    frame. PresetError naming the joint, link or frame and what was expected otherwise."""
    joints = tuple(_joint(plant, m.joint, f"motors[{i}].joint") for i, m in enumerate(cfg.motors))
    for i, (motor, limit) in enumerate(zip(cfg.motors, cfg.joint_limits, strict=True)):
        if limit.joint != motor.joint:
            _joint(plant, limit.joint, f"joint_limits[{i}].joint")  # a name the URDF lacks, named as such
            raise PresetError(
                f"joint_limits[{i}].joint: {limit.joint!r} is not motors[{i}].joint {motor.joint!r} (the same order)"
            )
    lu = cfg.linear_unit
    table = _joint(plant, lu.joint, "linear_unit.joint")
    if not isinstance(table, PrismaticJoint):
        raise PresetError(f"linear_unit.joint: joint {lu.joint!r} is {table.type_name()}, expected prismatic (a rail)")
    if table in joints:
        raise PresetError(f"linear_unit.joint: joint {lu.joint!r} is also a robot drive in motors")
    fixed = set(b.index() for b in plant.GetBodiesWeldedTo(plant.world_body()))
    if table.parent_body().index() not in fixed:
        raise PresetError(f"linear_unit.joint: the rail {lu.joint!r} must hang from a link fixed in the world")
    base = joints[0].parent_body()
    if base.index() not in fixed:
        raise PresetError(
            f"motors[0].joint: the robot's first joint {joints[0].name()!r} must sit on a link fixed in the world "
            f"(it sits on {base.name()!r})"
        )
    for i in range(1, len(joints)):
        link = joints[i - 1].child_body()
        on = set(b.index() for b in plant.GetBodiesWeldedTo(link))
        if joints[i].parent_body().index() not in on:
            raise PresetError(
                f"motors[{i}].joint: {joints[i].name()!r} does not follow {joints[i - 1].name()!r} in the chain "
                f"(expected it on {link.name()!r})"
            )
    tool = _frame(plant, cfg.robot.tool_frame, "robot.tool_frame")
    last = joints[-1].child_body()
    if tool.body().index() not in set(b.index() for b in plant.GetBodiesWeldedTo(last)):
        raise PresetError(
            f"robot.tool_frame: {tool.name()!r} is on {tool.body().name()!r}, expected the robot's last link "
            f"{last.name()!r} (or a link welded to it)"
        )
    workpiece = _frame(plant, lu.workpiece_frame, "linear_unit.workpiece_frame")
    carried = table.child_body()
    if workpiece.body().index() not in set(b.index() for b in plant.GetBodiesWeldedTo(carried)):
        raise PresetError(
            f"linear_unit.workpiece_frame: {workpiece.name()!r} is on {workpiece.body().name()!r}, expected the table "
            f"{carried.name()!r} that {lu.joint!r} moves"
        )
    return Roles(joints, table, tool, workpiece, base)


def check_mechanics(plant: MultibodyPlant, roles: Roles, cfg: CellConfig) -> None:
    """Physically possible mechanics: positive masses and valid inertias of every moving link, positive gear
    ratios and non-negative rotor inertias of the drives, ordered joint limits, the stroke on the rail."""
    fixed = set(b.index() for b in plant.GetBodiesWeldedTo(plant.world_body()))
    for i in range(plant.num_bodies()):
        body = plant.get_body(BodyIndex(i))
        if body.index() in fixed:
            continue
        if not body.default_mass() >= 0:
            raise PresetError(f"link {body.name()!r}: expected a mass >= 0, got {body.default_mass():g} kg")
        inertia = body.default_spatial_inertia()
        if not np.all(np.isfinite(inertia.CopyToFullMatrix6())):  # a centre of mass far enough out overflows
            com = ", ".join(f"{v:g}" for v in inertia.get_com())
            raise PresetError(
                f"link {body.name()!r}: its inertia about its frame is not finite (centre of mass at ({com}) m)"
            )
        if not inertia.IsPhysicallyValid():
            raise PresetError(f"link {body.name()!r}: its inertia is not physically valid (triangle inequality)")
        group = plant.GetBodiesWeldedTo(body)  # a massless link (a flange, a frame) welded to a massive one is fine
        if not sum(b.default_mass() for b in group) > 0:
            raise PresetError(f"link {body.name()!r}: expected a positive mass (it and the links welded to it)")
    actuators = {
        plant.get_joint_actuator(i).joint().name(): plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices()
    }
    for i, joint in enumerate(roles.robot_joints):
        if joint.name() not in actuators:
            raise PresetError(f"motors[{i}].joint: joint {joint.name()!r} has no transmission (actuator) in the URDF")
        act = actuators[joint.name()]
        if not act.default_gear_ratio() > 0:
            raise PresetError(
                f"joint {joint.name()!r}: expected a positive drake:gear_ratio, got {act.default_gear_ratio():g}"
            )
        if not act.default_rotor_inertia() >= 0:
            raise PresetError(
                f"joint {joint.name()!r}: expected a drake:rotor_inertia >= 0, got {act.default_rotor_inertia():g}"
            )
    given = transmission_tags(cfg.urdf_path)
    for i, joint in enumerate(roles.robot_joints):
        for tag, taken in (("gear_ratio", "1"), ("rotor_inertia", "0")):
            if tag not in given.get(joint.name(), set()):
                raise PresetError(
                    f"motors[{i}].joint: the URDF's transmission of {joint.name()!r} has no drake:{tag} on its "
                    f"<actuator> (Drake would take {taken}, and the drive's model would not be the URDF's)"
                )
    for joint in (*roles.robot_joints, roles.table_joint):
        lo, hi = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
        if not lo <= hi:
            raise PresetError(f"joint {joint.name()!r}: its lower limit {lo:g} is above its upper limit {hi:g}")
    lo, hi = roles.table_joint.position_lower_limits()[0], roles.table_joint.position_upper_limits()[0]
    if not (lo <= 0.0 and cfg.linear_unit.stroke_m <= hi):
        raise PresetError(
            f"linear_unit.stroke_m: the table's travel 0 .. {cfg.linear_unit.stroke_m:g} m leaves the rail "
            f"{roles.table_joint.name()!r}'s limits {lo:g} .. {hi:g} m"
        )


def apply_preset_parameters(plant: MultibodyPlant, context: Context, roles: Roles, cfg: CellConfig) -> None:
    """Sets the preset's changes to the URDF's mechanics in the context's parameters.

    The payload is a point mass at the tool frame's origin, on the tool's link. The links' mass
    distribution moves the COM of the first two moving links along the link (toward the next joint)
    and scales their inertia about the COM.
    """
    if cfg.payload_kg > 0:
        tool = roles.tool_frame
        body = tool.body()
        p_BoTool = tool.GetFixedPoseInBodyFrame().translation()
        M = body.default_spatial_inertia()
        M += SpatialInertia.MakeFromCentralInertia(cfg.payload_kg, p_BoTool, RotationalInertia(0.0, 0.0, 0.0))
        body.SetSpatialInertiaInBodyFrame(context, M)
    dist = cfg.link_mass_distribution
    joints = roles.robot_joints
    for joint, next_joint in zip(joints[:2], joints[1:3], strict=False):
        link = joint.child_body()
        p_LJ = next_joint.frame_on_parent().GetFixedPoseInBodyFrame().translation()
        M = link.default_spatial_inertia()
        p_com = M.get_com()
        I_com = M.Shift(p_com).CalcRotationalInertia()
        moments, products = I_com.get_moments(), I_com.get_products()
        k = dist.inertia_scale
        # pydrake's stubs type these vectors as ndarray[float64[3, 1]], which numpy's stubs read as a shape
        I_new = RotationalInertia(*(k * moments), *(k * products))  # pyright: ignore[reportOperatorIssue]
        M_new = SpatialInertia.MakeFromCentralInertia(M.get_mass(), p_com + dist.com_shift_fraction * p_LJ, I_new)  # pyright: ignore[reportOperatorIssue]
        link.SetSpatialInertiaInBodyFrame(context, M_new)


DRAKE_XMLNS = "{http://drake.mit.edu}"


def transmission_tags(urdf_path: Path) -> dict[str, set[str]]:
    """joint name -> the drake: elements (without the prefix) its transmission's <actuator> gives."""
    out: dict[str, set[str]] = {}
    for transmission in ET.parse(urdf_path).getroot().iter("transmission"):
        joint, actuator = transmission.find("joint"), transmission.find("actuator")
        if joint is not None and actuator is not None:
            tags = {child.tag.removeprefix(DRAKE_XMLNS) for child in actuator if child.tag.startswith(DRAKE_XMLNS)}
            out.setdefault(str(joint.get("name")), set()).update(tags)
    return out


def urdf_joint_dynamics(cfg: CellConfig, roles: Roles) -> dict[str, tuple[float, float]]:
    """The non-zero ``<dynamics damping friction>`` the URDF gives the cell's driven joints (the robot's and the
    rail): joint name -> (damping in N m s/rad or N s/m, friction in N m or N)."""
    driven = {j.name() for j in roles.robot_joints} | {roles.table_joint.name()}
    out = {}
    for joint in ET.parse(cfg.urdf_path).getroot().iter("joint"):
        dynamics = joint.find("dynamics")
        if joint.get("name") not in driven or dynamics is None:
            continue
        try:
            values = (float(dynamics.get("damping", 0.0)), float(dynamics.get("friction", 0.0)))
        except ValueError:
            raise PresetError(f"joint {joint.get('name')!r}: <dynamics> expected numbers") from None
        if any(values):
            out[str(joint.get("name"))] = values
    return out


def apply_urdf_joint_dynamics(plant: MultibodyPlant, context: Context, roles: Roles, cfg: CellConfig) -> float:
    """Applies ``robot.urdf_joint_damping`` to the URDF's joint damping and friction: "ignore" sets every driven
    joint's damping to 0 in the context; "include" keeps the robot joints' in the plant's inverse dynamics and
    returns the rail's (N s/m), which the linear unit's viscous friction takes (the table's energy has its own
    model, Eq. 7). Drake's plant has no model of a URDF's Coulomb ``friction``, so "include" refuses one.

    Raises:
        PresetError: the URDF has damping or friction and the preset does not say what to do with it; or
            "include" with friction.
    """
    given = urdf_joint_dynamics(cfg, roles)
    choice = cfg.robot.urdf_joint_damping
    if given and not choice:
        listed = ", ".join(f"{name} (damping {d:g}, friction {f:g})" for name, (d, f) in given.items())
        raise PresetError(
            f"robot.urdf_joint_damping: the URDF's <dynamics> give {listed}; expected 'ignore' (the preset's "
            "friction alone) or 'include' (the URDF's damping added to the dynamics)"
        )
    if choice == "include":
        rubbing = [name for name, (_, f) in given.items() if f]
        if rubbing:
            raise PresetError(
                f"robot.urdf_joint_damping: 'include' takes the URDF's damping, but {rubbing[0]}'s <dynamics "
                "friction> has no model in the plant: give it as the preset's Coulomb friction and choose 'ignore'"
            )
        return float(roles.table_joint.GetDampingVector(context)[0])
    for joint in (*roles.robot_joints, roles.table_joint):
        joint.SetDampingVector(context, np.zeros(1))  # pyright: ignore[reportArgumentType]  # pydrake stub
    return 0.0


class Cell:
    """A robotic cell: its URDF in a MultibodyPlant, the preset's drives, limits and task, and the plant's
    inverse dynamics compiled once for all samples.

    Build one with :meth:`from_yaml` (a preset file), :meth:`from_dict` (the same data in memory) or
    ``Cell(config)``; :meth:`with_changes` gives a changed copy. Every way validates the preset with the
    same one-line DrakeCellError naming the field. The config is read-only: ``cell.config`` is a copy.
    """

    def __init__(self, config: CellConfig):
        """The cell of a preset built or changed in code (validated as loading its file would be)."""
        expect_type(config, CellConfig, "config")
        self._build(validated(config))

    @classmethod
    def _of_validated(cls, cfg: CellConfig) -> Cell:
        """The cell of a preset that load_config, config_from_dict or with_changes has just validated (a second
        validation, a YAML round trip, would cost about half of building the cell)."""
        cell = cls.__new__(cls)
        cell._build(cfg)
        return cell

    def _build(self, cfg: CellConfig) -> None:
        with drake_warnings_held():
            self._build_held(cfg)

    def _build_held(self, cfg: CellConfig) -> None:
        self._config = cfg
        self.plant, self.context = build_plant(cfg)
        plant = self.plant
        self.roles = roles = resolve_roles(plant, cfg)
        check_mechanics(plant, roles, cfg)
        apply_preset_parameters(plant, self.context, roles, cfg)
        # The rail's URDF damping (N s/m) the linear unit's viscous friction takes: robot.urdf_joint_damping.
        self.rail_damping_Ns_per_m = apply_urdf_joint_dynamics(plant, self.context, roles, cfg)
        self.robot_joints = list(roles.robot_joints)
        self.table_joint = roles.table_joint
        self.robot_q_index = np.array([j.position_start() for j in self.robot_joints])
        self.table_q_index = self.table_joint.position_start()
        actuators = {
            plant.get_joint_actuator(i).joint().name(): plant.get_joint_actuator(i)
            for i in plant.GetJointActuatorIndices()
        }
        self.gear_ratio = np.array([actuators[j.name()].default_gear_ratio() for j in self.robot_joints])
        # The URDF's position limits of the robot's joints, (2, nj): lower, upper (rad or m).
        self.position_limits = np.array(
            [
                [j.position_lower_limits()[0] for j in self.robot_joints],
                [j.position_upper_limits()[0] for j in self.robot_joints],
            ]
        )
        world = plant.world_frame()
        home = plant.CreateDefaultContext()  # every joint at 0: the rail's start
        # pydrake's stubs type arrays as ndarray[float64[...]], which numpy's stubs read as a shape
        X_offset = RigidTransform(np.asarray(cfg.linear_unit.workpiece_offset_m, dtype=float))  # pyright: ignore[reportCallIssue, reportArgumentType]
        # The workpiece frame T in its table link L, and in the world with the table at the rail's start.
        self.X_LT = roles.workpiece_frame.GetFixedPoseInBodyFrame() @ X_offset
        self.X_WT0 = plant.CalcRelativeTransform(home, world, roles.workpiece_frame) @ X_offset
        self.X_WB = plant.CalcRelativeTransform(home, world, roles.base_body.body_frame())  # the robot's base
        self.rail_axis_W = joint_axis_W(plant, home, self.table_joint)
        self.check_robot_fields()
        self.check_task_heights()

    @classmethod
    def from_yaml(cls, path: str | Path) -> Cell:
        """The cell of a preset YAML file (its URDF is found relative to the file), or of a packaged preset
        by name: ``Cell.from_yaml("paper_literal")``.

        Args:
            path: the preset's path, or a packaged preset's name (PACKAGED_PRESETS).

        Raises:
            PresetError: naming the file, its line or the field that is not a valid cell.
        """
        expect_type(path, (str, Path), "path")
        return cls._of_validated(load_config(preset_path(path)))

    @classmethod
    def from_dict(cls, data: dict, base_dir: str | Path = ".") -> Cell:
        """The cell of a preset given as plain data (the YAML file's content); a relative URDF is found
        from ``base_dir``.

        Args:
            data: the preset as a dict of plain data (numbers, strings, lists, dicts).
            base_dir: the folder a relative ``urdf`` is found from.

        Raises:
            PresetError: naming the field that is not a valid cell.
        """
        expect_type(data, dict, "data")
        expect_type(base_dir, (str, Path), "base_dir")
        return cls._of_validated(config_from_dict(data, base_dir))

    def with_changes(self, changes: Mapping[str, Any] | None = None, **fields: Any) -> Cell:
        """A new cell with preset values replaced, by dotted path or keyword: ``cell.with_changes(payload_kg=1.0)``,
        ``cell.with_changes({"linear_unit.resistance_ohm": 0.78, "motors[2].peak_torque_Nm": 2.0})``.

        Args:
            changes: dotted path (as in the preset YAML) -> new value, in the preset's units.
            **fields: top-level fields by name, the same way.

        Raises:
            PresetError: naming a path that is no field, or a value that is not valid there.
        """
        if changes is not None:
            expect_type(changes, Mapping, "changes")
            for path in changes:
                expect_type(path, str, "changes: a dotted path")
        return Cell._of_validated(with_changes(self._config, {**(changes or {}), **fields}))

    @property
    def config(self) -> CellConfig:
        """A copy of the validated preset (changing it changes nothing here: use :meth:`with_changes`)."""
        return copy.deepcopy(self._config)

    @property
    def name(self) -> str:
        return self._config.name

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The robot's driven joints, in the preset's motor order."""
        return tuple(m.joint for m in self._config.motors)

    @property
    def num_via(self) -> int:
        return len(self._config.task.via_points_m)

    def to_dict(self) -> dict:
        """The preset as plain data, with the URDF's absolute path: ``Cell.from_dict`` rebuilds this cell."""
        return {**config_to_dict(self._config), "urdf": str(self._config.urdf_path)}

    @cached_property
    def kinematics(self) -> ScaraKinematics | SerialKinematics:
        """The robot's inverse kinematics: analytic for a SCARA-type chain (geometry from the plant), else
        Drake's InverseKinematics with Newton's method (kinematics.SerialKinematics), the tool's orientation
        ``task.tool_rpy`` given in the workpiece frame (it turns with the workpiece frame and the cell)."""
        cfg = self._config
        if is_scara(self.plant, self.robot_joints):
            return ScaraKinematics.from_plant(self.plant, self.robot_joints, self.roles.tool_frame)
        R = None
        if cfg.task.tool_rpy:
            # pydrake's stubs type arrays as ndarray[float64[...]], which numpy's stubs read as a shape
            R = self.X_WT0.rotation() @ RotationMatrix(RollPitchYaw(cfg.task.tool_rpy))  # pyright: ignore[reportCallIssue, reportArgumentType]
        return SerialKinematics(self.plant, self.robot_joints, self.roles.tool_frame, R, self.position_limits)

    def ik_branches(self, p_W: np.ndarray, every: bool = False, fixed: bool = True) -> list[IKBranch]:
        """The arm's IK branches at the via-points' world positions p_W (N, 3): the preset's first (a
        SCARA-type chain's on ``task.elbow_sign``'s side, another arm's from ``robot.ik_seed`` or from the zero
        posture without one, or where that gives none the search's first: SerialKinematics.branches), then,
        with ``every``, every other one found. Where the via-points are ``fixed`` at p_W, each branch reaches
        them within the URDF's position limits; where they move with the timing, p_W only chooses the branch
        (a SCARA's IK clamped at the edge of its reach), and the optimiser keeps the via-points within reach
        and limits where they are reached. Another arm's search keeps the limits always.

        Raises:
            TaskError: naming the via-point out of reach, or the first via-point and joint that the preset's
                branch (with ``every``: each branch) cannot keep within the limits.
        """
        k, names, limits = self.kinematics, self.joint_names, self.position_limits
        if isinstance(k, ScaraKinematics):
            revolute = np.array([isinstance(j, RevoluteJoint) for j in self.robot_joints])
            branches = k.branches(p_W, self._config.task.elbow_sign, revolute, limits, clamp=not fixed)
            beyond = [limits_excess(b.q, limits, names, "via-point") if fixed else None for b in branches]
            within = [b for b, e in zip(branches, beyond, strict=True) if e is None]
            if beyond[0] is not None and not (every and within):
                raise TaskError(f"{beyond[0]} (the IK's branch {branches[0].name}, task.elbow_sign)")
            return within if every else within[:1]
        seed = np.asarray(self._config.robot.ik_seed, dtype=float) if self._config.robot.ik_seed else None
        if every:
            return k.branches(p_W, seed)
        try:
            return [k.branch_from_seed(np.zeros(len(names)) if seed is None else seed, p_W, "B1")]
        except TaskError:  # the seed's nearest posture is not a branch within the limits: the search's first is
            return k.branches(p_W, seed)[:1]

    def check_robot_fields(self) -> None:
        """The robot's preset fields that depend on its kind: a SCARA-type chain takes no robot.ik_seed and no
        task.tool_rpy (its IK is analytic, its tool keeps its orientation), another arm no task.elbow_sign
        other than the default; robot.ik_seed within the URDF's position limits (it is finite: the preset has
        no NaN). PresetError naming the first field that is not."""
        cfg, scara = self._config, is_scara(self.plant, self.robot_joints)
        if scara and cfg.robot.ik_seed:
            raise PresetError(
                "robot.ik_seed: a SCARA-type chain's IK is analytic and takes no seed (its branch is "
                "task.elbow_sign): expected [] or no field"
            )
        if scara and cfg.task.tool_rpy:
            raise PresetError("task.tool_rpy: a SCARA-type chain's tool keeps its orientation: expected [] or no field")
        if not scara and cfg.task.elbow_sign != 1.0:
            raise PresetError(
                "task.elbow_sign: the elbow of a SCARA-type chain's analytic IK; this arm's branch comes from "
                "robot.ik_seed: expected no field"
            )
        lo, hi = self.position_limits
        for j, (value, joint) in enumerate(zip(cfg.robot.ik_seed, self.joint_names, strict=False)):
            if not lo[j] <= value <= hi[j]:
                raise PresetError(
                    f"robot.ik_seed[{j}]: {value:g} is beyond {joint}'s URDF limits {lo[j]:g} .. {hi[j]:g}"
                )

    def check_task_heights(self) -> None:
        """For a SCARA-type chain, every via-point's height within the vertical joint's range; TaskError
        naming the first one that is not (the height does not depend on where the table is, its rail being
        horizontal). Any other chain's joint limits are constraints of its numerical IK."""
        cfg, k = self._config, self.kinematics
        if not isinstance(k, ScaraKinematics):
            return
        p_V = np.asarray(cfg.task.via_points_m, dtype=float)
        on_table = np.array([f == "workpiece" for f in cfg.task.via_point_frames])
        p_W = np.where(on_table[:, None], self.X_WT0.multiply(p_V.T).T, self.X_WB.multiply(p_V.T).T)
        q3 = k.vertical_positions(p_W)
        joint = self.robot_joints[2]
        lo, hi = self.position_limits[:, 2]
        bad = np.nonzero((q3 < lo - 1e-12) | (q3 > hi + 1e-12))[0]
        if bad.size:
            i = int(bad[0])
            raise TaskError(
                f"task.via_points_m[{i}]: its height needs {joint.name()} = {q3[i]:.4g} m, beyond the joint's range "
                f"{lo:g} .. {hi:g} m"
            )

    def tool_positions(self, q: np.ndarray) -> np.ndarray:
        """p_W of the tool frame's origin (n, 3) at robot joint positions q (n, nj), by the plant's own
        forward kinematics (every other joint at 0)."""
        plant, context = self.plant, self.plant.CreateDefaultContext()
        world, tool = plant.world_frame(), self.roles.tool_frame
        q_full = np.zeros(plant.num_positions())
        out = np.empty((len(q), 3))
        for k, q_k in enumerate(np.asarray(q, dtype=float)):
            q_full[self.robot_q_index] = q_k
            plant.SetPositions(context, q_full)  # pyright: ignore[reportArgumentType]  # pydrake stub: ndarray[float64]
            out[k] = plant.CalcRelativeTransform(context, world, tool).translation()
        return out

    def in_workpiece_frame(self, p_W: np.ndarray, q4: np.ndarray) -> np.ndarray:
        """Points p_W (n, 3) in the world, with the table at q4 (n,), expressed in the workpiece frame."""
        p = np.asarray(p_W, dtype=float) - np.asarray(q4, dtype=float)[:, None] * self.rail_axis_W
        return (p - self.X_WT0.translation()) @ self.X_WT0.rotation().matrix()

    @cached_property
    def table_mass_kg(self) -> float:
        """The moving mass of the linear unit: its diagonal entry of the plant's mass matrix."""
        M = self.plant.CalcMassMatrix(self.context)
        return float(M[self.table_q_index, self.table_q_index])

    @cached_property
    def base_turns_about_gravity(self) -> bool:
        """Whether j1 is revolute about the gravity direction (a SCARA's base joint): the robot's inverse
        dynamics are then the same at every j1 angle, the whole arm turning with gravity unchanged."""
        j1 = self.robot_joints[0]
        if not isinstance(j1, RevoluteJoint):
            return False
        axis_W = joint_axis_W(self.plant, self.context, j1)
        g_W = self.plant.gravity_field().gravity_vector()
        return bool(np.linalg.norm(np.cross(axis_W, g_W)) <= 1e-12 * np.linalg.norm(g_W))

    @cached_property
    def dynamics(self) -> RobotDynamics:
        """The plant's inverse dynamics of the robot joints and their Jacobians, compiled once for all samples.

        The Jacobians of a chain of up to 3 joints (a SCARA) are compiled from the symbolic Jacobian, whose code
        evaluates faster; those of a longer chain by forward-mode derivatives of tau's code (the symbolic Jacobian
        of the IRB 120's first 4 joints takes 2 s, of 5 a minute, of a 6-axis arm more than 14 minutes).
        """
        # j1 about gravity: the dynamics do not depend on its angle, set to 0 (about half the operations)
        tau, qva = symbolic_inverse_dynamics(self.plant, self.context, self.robot_joints, self.base_turns_about_gravity)
        tau_f, _ = compile_expressions(tau, qva)
        if len(self.robot_joints) > 3:
            return RobotDynamics(tau_f, compile_with_derivatives(tau, qva)[0])
        nj, jac = len(tau), np.stack([Jacobian(tau, x) for x in qva])  # (3 wrt, nj tau, nj var)
        both_f, _ = compile_expressions(np.concatenate([tau, jac.ravel()]), qva)  # sharing their subexpressions

        def tau_and_jac(q: np.ndarray, v: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            both = both_f(q, v, a)
            return both[:nj], both[nj:].reshape(jac.shape + both.shape[1:])

        return RobotDynamics(tau_f, tau_and_jac)

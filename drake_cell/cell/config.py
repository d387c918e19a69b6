"""The cell preset: typed, validated parameters loaded with ``yaml_load_typed``.

Units are in the field names (SI). Every field is required: the raw YAML is
checked against the schema first, so that a missing field, an unknown key or a
wrong type fails with a one-line error naming the field, then the values are
checked to be physical. Treat the loaded objects as read-only.
"""

import dataclasses as dc
import math
import typing
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_dump, yaml_load, yaml_load_typed

from drake_cell.errors import PresetError
from drake_cell.timing import MAX_DURATION_S

# A preset file's size: the shipped ones are 4-6 kB; a file of a megabyte is no preset, and is refused before
# it is parsed (a 50 MB file took over a minute).
MAX_PRESET_BYTES = 1_000_000
MAX_ROBOT_JOINTS = 7
# Field metadata tags for the value checks.
POSITIVE = {"check": "positive"}
NONNEGATIVE = {"check": "nonnegative"}


def _num(check: dict | None = None) -> typing.Any:
    return dc.field(default=math.nan, metadata=check or {})


def _within(lower: float, upper: float, default: float = math.nan) -> typing.Any:
    """A number that must lie in [lower, upper]: a value beyond is a typo that would only cost time or memory."""
    return dc.field(default=default, metadata={"range": (lower, upper)})


URDF_JOINT_DAMPING = ("ignore", "include")  # robot.urdf_joint_damping's choices


@dc.dataclass
class RobotParams:
    """Which frame of the URDF is the end-effector: ``tool_frame``, a link or frame of the robot's last
    link, whose origin must pass the via-points (any offset from its link allowed); and, for a chain without
    an analytic inverse, the joint positions (rad or m) its numerical IK starts from at the first via-point
    (``ik_seed``, one per drive; [] for a SCARA-type chain, whose IK is analytic)."""

    tool_frame: str = ""
    ik_seed: list[float] = dc.field(default_factory=list, metadata={"optional": True})
    # What to do with the URDF's <dynamics damping friction> of the driven joints: "ignore" them (the preset's
    # friction alone), or "include" the damping in the inverse dynamics. Needed only where the URDF has any: a
    # simulation's damping would otherwise be added to the preset's friction unseen.
    urdf_joint_damping: str = dc.field(default="", metadata={"optional": True})


@dc.dataclass
class MotorParams:
    """One robot drive, motor side (paper Table 1). Gear ratio and rotor inertia are in the URDF."""

    joint: str = ""
    viscous_friction_Nms_per_rad: float = _num(NONNEGATIVE)
    coulomb_friction_Nm: float = _num(NONNEGATIVE)
    resistance_ohm: float = _num(NONNEGATIVE)
    back_emf_Vs_per_rad: float = _num(POSITIVE)
    torque_constant_Nm_per_A: float = _num(POSITIVE)
    peak_torque_Nm: float = _num(POSITIVE)
    peak_power_W: float = _num(POSITIVE)


@dc.dataclass
class JointLimits:
    """Kinematic bounds of one joint (rad or m based)."""

    joint: str = ""
    max_speed: float = _num(POSITIVE)
    max_acceleration: float = _num(POSITIVE)
    max_jerk: float = _num(POSITIVE)


@dc.dataclass
class LinearUnitParams:
    """The direct-drive linear unit (paper Table 2). Its moving mass is in the URDF."""

    joint: str = ""
    workpiece_frame: str = ""  # the frame fixed to the table in which the via-points are given
    # The workpiece frame's origin moved by this vector from the URDF's placement, along the frame's own axes:
    # the knob of a layout study or a calibration ([0, 0, 0]: the URDF's own placement).
    workpiece_offset_m: list[float] = dc.field(default_factory=list)
    viscous_friction_Ns_per_m: float = _num(NONNEGATIVE)
    coulomb_friction_N: float = _num(NONNEGATIVE)
    resistance_ohm: float = _num(NONNEGATIVE)
    back_emf_Vs_per_m: float = _num(POSITIVE)
    force_constant_N_per_A: float = _num(POSITIVE)
    stroke_m: float = _num(POSITIVE)


VIA_POINT_FRAMES = ("workpiece", "robot_base")


@dc.dataclass
class TaskParams:
    """The via-points (paper Table 3), each in the workpiece frame (it travels with the table) or in the
    robot's base frame (a home pose that does not); how many of the first ones the robot reaches with the
    table at its start under the paper's via timing (the rest with the table at its end); the IK branch
    of a SCARA-type chain (the elbow's sign: optional, +1 left out); and, for an arm with a numerical IK,
    the tool frame's orientation in the workpiece frame at every via-point, roll-pitch-yaw in rad (e.g.
    [3.14159, 0, 0] for a tool pointing down; [] or left out for a SCARA, whose tool keeps its orientation)."""

    via_points_m: list[list[float]] = dc.field(default_factory=list)
    via_point_frames: list[str] = dc.field(default_factory=list)
    via_points_at_table_start: int = 0
    elbow_sign: float = dc.field(default=1.0, metadata={"optional": True})
    tool_rpy: list[float] = dc.field(default_factory=list, metadata={"optional": True})


@dc.dataclass
class NumericsParams:
    """Resolution of the energy integral and of the solver's peak grid; the shortest segment."""

    # Gauss-Legendre with 64 nodes is exact to degree 127 on each smooth piece: more only costs time.
    quadrature_nodes_per_piece: int = _within(2, 64, default=0)
    # The peaks are refined between the grid's nodes: a grid finer than 64 nodes a segment only costs time.
    solver_nodes_per_segment: int = _within(2, 64, default=0)
    # At least 10 ms, so that the starting guesses stay above Timing's 1 ms floor; at most a cycle's cap.
    min_segment_time_s: float = _within(0.01, MAX_DURATION_S)
    rest_speed: float = _num(POSITIVE)


@dc.dataclass
class LinkMassDistribution:
    """How the mass of links 1 and 2 is spread, relative to the URDF's (which stays the one source).

    ``com_shift_fraction``: each link's COM moved along the link by this fraction of its length
    (0: as in the URDF). ``inertia_scale``: factor on each link's moment of inertia about its COM.
    """

    # At +-1 the centre of mass has moved a whole link length: beyond, it is off the link (a typo).
    com_shift_fraction: float = _within(-1.0, 1.0)
    inertia_scale: float = _num(POSITIVE)


@dc.dataclass
class CellConfig:
    """A whole preset: the URDF it names, the drives, the limits, the task."""

    name: str = ""
    urdf: str = ""
    gravity_m_per_s2: float = _num(NONNEGATIVE)
    payload_kg: float = _num(NONNEGATIVE)  # a point mass at the tool frame's origin
    robot: RobotParams = dc.field(default_factory=RobotParams)
    link_mass_distribution: LinkMassDistribution = dc.field(default_factory=LinkMassDistribution)
    motors: list[MotorParams] = dc.field(default_factory=list)
    joint_limits: list[JointLimits] = dc.field(default_factory=list)
    linear_unit: LinearUnitParams = dc.field(default_factory=LinearUnitParams)
    task: TaskParams = dc.field(default_factory=TaskParams)
    numerics: NumericsParams = dc.field(default_factory=NumericsParams)
    source_dir: str = dc.field(default="", metadata={"internal": True})

    @property
    def urdf_path(self) -> Path:
        return Path(self.source_dir) / self.urdf


def _check_raw(raw: typing.Any, schema: typing.Any, where: str) -> None:
    """Checks raw YAML data against a dataclass schema: missing, unknown, wrong type."""
    origin = typing.get_origin(schema)
    if dc.is_dataclass(schema):
        if not isinstance(raw, dict):
            raise PresetError(f"{where or 'preset'}: expected a mapping, got {raw!r}")
        hints = typing.get_type_hints(schema)
        fields = [f for f in dc.fields(schema) if not f.metadata.get("internal")]
        names = {f.name for f in fields}
        unknown = sorted(set(raw) - names)
        if unknown:
            raise PresetError(f"{where or 'preset'}: unknown key '{unknown[0]}' (expected one of {sorted(names)})")
        for f in fields:
            path = f"{where}.{f.name}" if where else f.name
            if f.name not in raw:
                if f.metadata.get("optional"):
                    continue
                raise PresetError(f"{path}: missing field")
            _check_raw(raw[f.name], hints[f.name], path)
    elif origin is list:
        if not isinstance(raw, list):
            raise PresetError(f"{where}: expected a list, got {raw!r}")
        (item,) = typing.get_args(schema)
        for i, r in enumerate(raw):
            _check_raw(r, item, f"{where}[{i}]")
    elif schema is float:
        if isinstance(raw, bool) or not isinstance(raw, (int, float)):
            raise PresetError(f"{where}: expected a number, got {raw!r}")
        if not math.isfinite(raw):
            raise PresetError(f"{where}: expected a finite number, got {raw!r}")
    elif schema is int:
        if isinstance(raw, bool) or not isinstance(raw, int):
            raise PresetError(f"{where}: expected an integer, got {raw!r}")
    elif schema is str:
        if not isinstance(raw, str):
            raise PresetError(f"{where}: expected a string, got {raw!r}")


def _check_values(obj: typing.Any, where: str) -> None:
    """Checks that every tagged number is finite and physical."""
    for f in dc.fields(obj):
        value = getattr(obj, f.name)
        path = f"{where}.{f.name}" if where else f.name
        if dc.is_dataclass(value):
            _check_values(value, path)
        elif isinstance(value, list) and value and dc.is_dataclass(value[0]):
            for i, v in enumerate(value):
                _check_values(v, f"{path}[{i}]")
        elif isinstance(value, (int, float)) and not f.metadata.get("internal"):
            if not math.isfinite(value):
                raise PresetError(f"{path}: expected a finite number, got {value}")
            check = f.metadata.get("check")
            if check == "positive" and not value > 0:
                raise PresetError(f"{path}: expected a positive value, got {value}")
            if check == "nonnegative" and not value >= 0:
                raise PresetError(f"{path}: expected a value >= 0, got {value}")
            lower, upper = f.metadata.get("range", (-math.inf, math.inf))
            if not lower <= value <= upper:
                raise PresetError(f"{path}: expected a value from {lower:g} to {upper:g}, got {value:g}")


MAX_NAME_CHARS = 200  # the cell's name stands in one-line outputs and the report's tables


def _check_cell(cfg: CellConfig) -> None:
    if not cfg.name.strip() or len(cfg.name) > MAX_NAME_CHARS or not cfg.name.isprintable():
        raise PresetError(
            f"name: expected a cell name of 1 to {MAX_NAME_CHARS} printable characters, got {cfg.name[:40]!r}"
        )
    vias = cfg.task.via_points_m
    if len(vias) < 2:
        raise PresetError(f"task.via_points_m: expected at least 2 via-points, got {len(vias)}")
    for i, p in enumerate(vias):
        if len(p) != 3 or not all(math.isfinite(c) for c in p):
            raise PresetError(f"task.via_points_m[{i}]: expected 3 finite coordinates [x, y, z], got {p}")
    offset = cfg.linear_unit.workpiece_offset_m
    if len(offset) != 3 or not all(math.isfinite(c) for c in offset):
        raise PresetError(f"linear_unit.workpiece_offset_m: expected 3 finite coordinates [x, y, z], got {offset}")
    task = cfg.task
    if len(task.via_point_frames) != len(vias):
        raise PresetError(
            f"task.via_point_frames: expected one frame per via-point ({len(vias)}), got {len(task.via_point_frames)}"
        )
    for i, f in enumerate(task.via_point_frames):
        if f not in VIA_POINT_FRAMES:
            raise PresetError(f"task.via_point_frames[{i}]: expected one of {', '.join(VIA_POINT_FRAMES)}, got '{f}'")
    if not 0 <= task.via_points_at_table_start <= len(vias):
        raise PresetError(
            f"task.via_points_at_table_start: expected 0 to {len(vias)}, got {task.via_points_at_table_start}"
        )
    if task.elbow_sign not in (-1.0, 1.0):
        raise PresetError(f"task.elbow_sign: expected +1 or -1 (the elbow's branch), got {task.elbow_sign}")
    if task.tool_rpy and len(task.tool_rpy) != 3:
        raise PresetError(f"task.tool_rpy: expected [] or [roll, pitch, yaw] in rad, got {task.tool_rpy}")
    if cfg.robot.urdf_joint_damping not in ("", *URDF_JOINT_DAMPING):
        raise PresetError(
            f"robot.urdf_joint_damping: expected one of {', '.join(URDF_JOINT_DAMPING)}, got "
            f"{cfg.robot.urdf_joint_damping!r}"
        )
    if cfg.robot.ik_seed and len(cfg.robot.ik_seed) != len(cfg.motors):
        raise PresetError(
            f"robot.ik_seed: expected [] or one position per drive ({len(cfg.motors)}), got {len(cfg.robot.ik_seed)}"
        )
    if not 1 <= len(cfg.motors) <= MAX_ROBOT_JOINTS:
        raise PresetError(f"motors: expected 1 to {MAX_ROBOT_JOINTS} robot drives, got {len(cfg.motors)}")
    names = [m.joint for m in cfg.motors]
    if len(set(names)) != len(names):
        raise PresetError(f"motors: expected each joint once, got {names}")
    limits = [j.joint for j in cfg.joint_limits]
    if len(limits) != len(names):
        raise PresetError(f"joint_limits: expected one entry per entry of motors ({len(names)}), got {len(limits)}")
    # each joint_limits[i].joint is motors[i].joint: checked where the URDF's joints are known (plant.resolve_roles),
    # so that a misspelt motor joint is named as such


def config_to_dict(cfg: CellConfig, every: bool = False) -> dict:
    """The preset as plain data (dicts, lists, numbers, strings), as it would stand in its YAML file: an optional
    field left at its default out of it, unless ``every`` (the data a dotted path may change)."""
    return {f.name: _plain(getattr(cfg, f.name), every) for f in dc.fields(cfg) if not f.metadata.get("internal")}


def _default(f: dc.Field) -> typing.Any:
    return f.default_factory() if f.default_factory is not dc.MISSING else f.default


def _plain(value: typing.Any, every: bool) -> typing.Any:
    if dc.is_dataclass(value):  # an optional field left unset stays out, as it is in the file
        return {
            f.name: _plain(getattr(value, f.name), every)
            for f in dc.fields(value)
            if every or not (f.metadata.get("optional") and getattr(value, f.name) == _default(f))
        }
    if isinstance(value, list):
        return [_plain(v, every) for v in value]
    return value


def config_from_dict(data: typing.Any, base_dir: str | Path = ".") -> CellConfig:
    """A validated preset from plain data (what its YAML file holds; numpy numbers and arrays are taken as
    numbers and lists); a relative URDF is found from base_dir.

    Raises PresetError naming the first bad field: missing, unknown, of the wrong type, or not physical.
    """
    data = _python(data)
    _check_raw(data, CellConfig, "")
    cfg = yaml_load_typed(schema=CellConfig, data=yaml_dump(data))
    cfg.source_dir = str(Path(base_dir).resolve())
    _check_values(cfg, "")
    _check_cell(cfg)
    if not cfg.urdf_path.is_file():
        raise PresetError(f"urdf: no such file {cfg.urdf_path}")
    return cfg


def _python(value: typing.Any) -> typing.Any:
    """Plain Python data: numpy scalars and arrays turned into numbers and lists, recursively."""
    if isinstance(value, dict):
        return {k: _python(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_python(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def load_config(path: str | Path) -> CellConfig:
    """Loads and validates a preset YAML; raises PresetError naming the bad field. The file is bounded
    (MAX_PRESET_BYTES) and read as plain YAML first: no anchor or alias (a few hundred bytes of aliases expand
    to gigabytes), no key twice in a mapping (YAML keeps the last one silently)."""
    path = Path(path)
    if not path.is_file():
        raise PresetError(f"{path}: no such preset file")
    size = path.stat().st_size
    if size > MAX_PRESET_BYTES:
        raise PresetError(f"{path}: {size / 1e6:.3g} MB, expected a preset of at most {MAX_PRESET_BYTES / 1e6:g} MB")
    try:
        text = path.read_text()
        _check_plain_yaml(text, path)
        raw = yaml_load(data=text)
    except PresetError:
        raise
    except Exception as e:  # the YAML parser's own message
        raise PresetError(f"{path}: not valid YAML ({(str(e).splitlines() or [type(e).__name__])[0]})") from None
    return config_from_dict(raw, path.parent)


def _check_plain_yaml(text: str, path: Path) -> None:
    """PresetError at the first anchor, alias or repeated mapping key of a YAML text (its line named)."""
    open_nodes: list[list] = []  # per open collection: [is a mapping, its keys so far, the next node is a key]
    for event in yaml.parse(text, Loader=yaml.SafeLoader):
        line = event.start_mark.line + 1
        if isinstance(event, yaml.AliasEvent) or getattr(event, "anchor", None):
            raise PresetError(f"{path}: line {line}: a YAML anchor or alias (&, *); write the value out")
        if isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            open_nodes.pop()
            continue
        if not isinstance(event, (yaml.ScalarEvent, yaml.MappingStartEvent, yaml.SequenceStartEvent)):
            continue
        if open_nodes and open_nodes[-1][0]:
            parent = open_nodes[-1]
            if parent[2]:
                key = event.value if isinstance(event, yaml.ScalarEvent) else None
                if key is not None and key in parent[1]:
                    raise PresetError(f"{path}: line {line}: the key {key!r} twice in one mapping")
                parent[1].add(key)
            parent[2] = not parent[2]
        if isinstance(event, yaml.MappingStartEvent):
            open_nodes.append([True, set(), True])
        elif isinstance(event, yaml.SequenceStartEvent):
            open_nodes.append([False, set(), False])


def validated(cfg: CellConfig) -> CellConfig:
    """A validated copy of a preset built or changed in code (the same checks as loading its file)."""
    return config_from_dict(config_to_dict(cfg), cfg.source_dir or ".")


def with_changes(cfg: CellConfig, changes: typing.Mapping[str, typing.Any]) -> CellConfig:
    """A validated copy with the values at dotted paths replaced, e.g. {"payload_kg": 1.0,
    "linear_unit.resistance_ohm": 0.78, "motors[2].peak_torque_Nm": 2.0}."""
    data = config_to_dict(cfg, every=True)
    for path, value in changes.items():
        *parents, last = _steps(path)
        node = data
        for step in parents:
            node = _child(node, step, path)
        _child(node, last, path)  # the field must exist
        node[last] = value
    return config_from_dict(data, cfg.source_dir or ".")


def get_field(cfg: CellConfig, path: str) -> typing.Any:
    """The preset's value at a dotted path such as "linear_unit.workpiece_offset_m[0]"."""
    node = config_to_dict(cfg, every=True)
    for step in _steps(path):
        node = _child(node, step, path)
    return node


def _steps(path: str) -> list[str | int]:
    steps: list[str | int] = []
    for part in path.split("."):
        name, *indices = part.replace("]", "").split("[")
        steps.append(name)
        for i in indices:
            if not i.isdigit():
                raise PresetError(f"{path}: expected an index such as motors[0], got '[{i}]'")
            steps.append(int(i))
    return steps


def _child(node: typing.Any, step: str | int, path: str) -> typing.Any:
    if isinstance(step, int):
        if not isinstance(node, list) or not 0 <= step < len(node):
            raise PresetError(f"{path}: no item [{step}] here")
        return node[step]
    if not isinstance(node, dict) or step not in node:
        raise PresetError(
            f"{path}: no field '{step}' (expected one of {sorted(node) if isinstance(node, dict) else []})"
        )
    return node[step]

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

from pydrake.common.yaml import yaml_dump, yaml_load, yaml_load_typed

from drake_cell.errors import DrakeCellError

# Field metadata tags for the value checks.
POSITIVE = {"check": "positive"}
NONNEGATIVE = {"check": "nonnegative"}


def _num(check: dict | None = None) -> typing.Any:
    return dc.field(default=math.nan, metadata=check or {})


@dc.dataclass
class MotorParams:
    """One SCARA drive, motor side (paper Table 1). Gear ratio and rotor inertia are in the URDF."""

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
    viscous_friction_Ns_per_m: float = _num(NONNEGATIVE)
    coulomb_friction_N: float = _num(NONNEGATIVE)
    resistance_ohm: float = _num(NONNEGATIVE)
    back_emf_Vs_per_m: float = _num(POSITIVE)
    force_constant_N_per_A: float = _num(POSITIVE)
    stroke_m: float = _num(POSITIVE)


@dc.dataclass
class TaskParams:
    """The via-points, in the table frame T, and the IK branch (paper Table 3)."""

    via_points_m: list[list[float]] = dc.field(default_factory=list)
    elbow_sign: float = _num()


@dc.dataclass
class NumericsParams:
    """Resolution of the energy integral and of the solver's peak grid; the shortest segment."""

    quadrature_nodes_per_piece: int = 0
    solver_nodes_per_segment: int = 0
    min_segment_time_s: float = _num(POSITIVE)
    rest_speed: float = _num(POSITIVE)


@dc.dataclass
class LinkMassDistribution:
    """How the mass of links 1 and 2 is spread, relative to the URDF's (which stays the one source).

    ``com_shift_fraction``: each link's COM moved along the link by this fraction of its length
    (0: as in the URDF). ``inertia_scale``: factor on each link's moment of inertia about its COM.
    """

    com_shift_fraction: float = _num()
    inertia_scale: float = _num(POSITIVE)


@dc.dataclass
class CellConfig:
    """A whole preset: the URDF it names, the drives, the limits, the task."""

    name: str = ""
    urdf: str = ""
    gravity_m_per_s2: float = _num(NONNEGATIVE)
    payload_kg: float = _num(NONNEGATIVE)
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
            raise DrakeCellError(f"{where or 'preset'}: expected a mapping, got {raw!r}")
        hints = typing.get_type_hints(schema)
        fields = [f for f in dc.fields(schema) if not f.metadata.get("internal")]
        names = {f.name for f in fields}
        unknown = sorted(set(raw) - names)
        if unknown:
            raise DrakeCellError(f"{where or 'preset'}: unknown key '{unknown[0]}' (expected one of {sorted(names)})")
        for f in fields:
            path = f"{where}.{f.name}" if where else f.name
            if f.name not in raw:
                raise DrakeCellError(f"{path}: missing field")
            _check_raw(raw[f.name], hints[f.name], path)
    elif origin is list:
        if not isinstance(raw, list):
            raise DrakeCellError(f"{where}: expected a list, got {raw!r}")
        (item,) = typing.get_args(schema)
        for i, r in enumerate(raw):
            _check_raw(r, item, f"{where}[{i}]")
    elif schema is float:
        if isinstance(raw, bool) or not isinstance(raw, (int, float)):
            raise DrakeCellError(f"{where}: expected a number, got {raw!r}")
    elif schema is int:
        if isinstance(raw, bool) or not isinstance(raw, int):
            raise DrakeCellError(f"{where}: expected an integer, got {raw!r}")
    elif schema is str:
        if not isinstance(raw, str):
            raise DrakeCellError(f"{where}: expected a string, got {raw!r}")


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
        elif isinstance(value, float) and not f.metadata.get("internal"):
            if not math.isfinite(value):
                raise DrakeCellError(f"{path}: expected a finite number, got {value}")
            check = f.metadata.get("check")
            if check == "positive" and not value > 0:
                raise DrakeCellError(f"{path}: expected a positive value, got {value}")
            if check == "nonnegative" and not value >= 0:
                raise DrakeCellError(f"{path}: expected a value >= 0, got {value}")


def _check_cell(cfg: CellConfig) -> None:
    vias = cfg.task.via_points_m
    if len(vias) < 2:
        raise DrakeCellError(f"task.via_points_m: expected at least 2 via-points, got {len(vias)}")
    for i, p in enumerate(vias):
        if len(p) != 3 or not all(math.isfinite(c) for c in p):
            raise DrakeCellError(f"task.via_points_m[{i}]: expected 3 finite coordinates [x, y, z], got {p}")
    if cfg.task.elbow_sign not in (-1.0, 1.0):
        raise DrakeCellError(f"task.elbow_sign: expected +1 (q2 > 0) or -1 (q2 < 0), got {cfg.task.elbow_sign}")
    if len(cfg.motors) != 3:
        raise DrakeCellError(f"motors: expected 3 SCARA drives (j1, j2, j3), got {len(cfg.motors)}")
    if [m.joint for m in cfg.motors] != [j.joint for j in cfg.joint_limits]:
        raise DrakeCellError("joint_limits: expected one entry per motor, in the same joint order as motors")
    for name in ("quadrature_nodes_per_piece", "solver_nodes_per_segment"):
        if getattr(cfg.numerics, name) < 2:
            raise DrakeCellError(f"numerics.{name}: expected an integer >= 2, got {getattr(cfg.numerics, name)}")


def config_to_dict(cfg: CellConfig) -> dict:
    """The preset as plain data (dicts, lists, numbers, strings), as it would stand in its YAML file."""
    return {f.name: _plain(getattr(cfg, f.name)) for f in dc.fields(cfg) if not f.metadata.get("internal")}


def _plain(value: typing.Any) -> typing.Any:
    if dc.is_dataclass(value):
        return {f.name: _plain(getattr(value, f.name)) for f in dc.fields(value)}
    if isinstance(value, list):
        return [_plain(v) for v in value]
    return value


def config_from_dict(data: typing.Any, base_dir: str | Path = ".") -> CellConfig:
    """A validated preset from plain data (what its YAML file holds); a relative URDF is found from base_dir.

    Raises DrakeCellError naming the first bad field: missing, unknown, of the wrong type, or not physical.
    """
    _check_raw(data, CellConfig, "")
    cfg = yaml_load_typed(schema=CellConfig, data=yaml_dump(data))
    cfg.source_dir = str(Path(base_dir).resolve())
    _check_values(cfg, "")
    _check_cell(cfg)
    if not cfg.urdf_path.is_file():
        raise DrakeCellError(f"urdf: no such file {cfg.urdf_path}")
    return cfg


def load_config(path: str | Path) -> CellConfig:
    """Loads and validates a preset YAML; raises DrakeCellError naming the bad field."""
    path = Path(path)
    if not path.is_file():
        raise DrakeCellError(f"{path}: no such preset file")
    try:
        raw = yaml_load(filename=str(path))
    except Exception as e:  # the YAML parser's own message
        raise DrakeCellError(f"{path}: not valid YAML ({str(e).splitlines()[0]})") from None
    return config_from_dict(raw, path.parent)


def validated(cfg: CellConfig) -> CellConfig:
    """A validated copy of a preset built or changed in code (the same checks as loading its file)."""
    return config_from_dict(config_to_dict(cfg), cfg.source_dir or ".")


def with_changes(cfg: CellConfig, changes: typing.Mapping[str, typing.Any]) -> CellConfig:
    """A validated copy with the values at dotted paths replaced, e.g. {"payload_kg": 1.0,
    "linear_unit.resistance_ohm": 0.78, "motors[2].peak_torque_Nm": 2.0}."""
    data = config_to_dict(cfg)
    for path, value in changes.items():
        *parents, last = _steps(path)
        node = data
        for step in parents:
            node = _child(node, step, path)
        _child(node, last, path)  # the field must exist
        node[last] = value
    return config_from_dict(data, cfg.source_dir or ".")


def _steps(path: str) -> list[str | int]:
    steps: list[str | int] = []
    for part in path.split("."):
        name, *indices = part.replace("]", "").split("[")
        steps.append(name)
        for i in indices:
            if not i.isdigit():
                raise DrakeCellError(f"{path}: expected an index such as motors[0], got '[{i}]'")
            steps.append(int(i))
    return steps


def _child(node: typing.Any, step: str | int, path: str) -> typing.Any:
    if isinstance(step, int):
        if not isinstance(node, list) or not 0 <= step < len(node):
            raise DrakeCellError(f"{path}: no item [{step}] here")
        return node[step]
    if not isinstance(node, dict) or step not in node:
        raise DrakeCellError(
            f"{path}: no field '{step}' (expected one of {sorted(node) if isinstance(node, dict) else []})"
        )
    return node[step]

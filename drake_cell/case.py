"""The study case: which configuration, which drives, which via timing, which table formula.

One vocabulary for each choice, used by the Python API, the command line and the study alike: the drives as
the enum Drives, the via timing and the table formula as Literal names (VIA_TIMINGS, TABLE_FORMULAS).
"""

from __future__ import annotations

import dataclasses as dc
import enum
from typing import Literal, get_args

from drake_cell.errors import DrakeCellError

ViaTiming = Literal["paper", "synchronized"]
TableFormula = Literal["corrected", "printed"]
VIA_TIMINGS: tuple[str, ...] = get_args(ViaTiming)
TABLE_FORMULAS: tuple[str, ...] = get_args(TableFormula)


class Drives(str, enum.Enum):
    """The drives' kind: what the cell draws from the grid (Eq. 5 and its variants).

    ``regenerative``: E = the integral of the sum of every drive's power (braking energy goes back);
    ``per-drive``: each drive burns its own braking energy in its resistor, E = the integral of
    sum_j max(P_j, 0) (the paper's non-regenerative case); ``shared-bus`` (beyond the paper): one DC bus,
    one axis's braking feeds the others before the resistor, E = the integral of max(sum_j P_j + P_table, 0).
    """

    REGENERATIVE = "regenerative"
    PER_DRIVE = "per-drive"
    SHARED_BUS = "shared-bus"

    def __str__(self) -> str:  # its name, as the command line and the JSON write it (on every Python version)
        return self.value

    def __format__(self, spec: str) -> str:
        return format(self.value, spec)

    @property
    def folder(self) -> str:
        """The study's name of the kind, as its folders and summary keys have it: regen, non_regen, shared_bus."""
        return {"regenerative": "regen", "per-drive": "non_regen", "shared-bus": "shared_bus"}[self.value]

    @property
    def words(self) -> str:
        """The kind in words: regenerative, non-regenerative, shared DC bus."""
        return {"regenerative": "regenerative", "per-drive": "non-regenerative", "shared-bus": "shared DC bus"}[
            self.value
        ]

    @property
    def regenerative(self) -> bool:
        return self is Drives.REGENERATIVE

    @classmethod
    def of(cls, value: Drives | str) -> Drives:
        """The kind of a name (regenerative, per-drive, shared-bus); DrakeCellError naming the choices otherwise."""
        try:
            return cls(value)
        except ValueError:
            raise DrakeCellError(f"drives '{value}': expected one of {', '.join(d.value for d in cls)}") from None


DRIVES: tuple[str, ...] = tuple(d.value for d in Drives)


@dc.dataclass(frozen=True)
class Case:
    """Robot alone or redundant cell (robot + moving table); the drives (Drives: regenerative, per-drive or,
    beyond the paper, shared-bus; a name is taken too); the via timing (``paper``: the first via-points with
    the table at its start, the rest at its end; ``synchronized``: each via-point where the table is at its
    time); the table's Eq. 21 (``corrected`` or ``printed``); and whether the URDF's joint position limits
    are constraints (beyond the paper's Eq. 22)."""

    robot_only: bool = False
    drives: Drives = Drives.REGENERATIVE
    via_timing: ViaTiming = "synchronized"  # the user's task: every via-point reached in its frame
    table_formula: TableFormula = "corrected"
    position_limits: bool = False

    def __post_init__(self):
        for name in ("robot_only", "position_limits"):
            value = getattr(self, name)
            if not isinstance(value, bool):
                raise DrakeCellError(f"case.{name}: expected true or false, got {value!r}")
        object.__setattr__(self, "drives", Drives.of(self.drives))  # a name becomes its kind
        if self.via_timing not in VIA_TIMINGS:
            raise DrakeCellError(f"via timing '{self.via_timing}': expected one of {', '.join(VIA_TIMINGS)}")
        if self.table_formula not in TABLE_FORMULAS:
            raise DrakeCellError(f"table formula '{self.table_formula}': expected one of {', '.join(TABLE_FORMULAS)}")
        if self.shared_bus and self.table_formula == "printed":
            raise DrakeCellError("case: on a shared DC bus the table's power is integrated, not Eq. 21 (printed)")

    @property
    def regenerative(self) -> bool:
        return self.drives is Drives.REGENERATIVE

    @property
    def shared_bus(self) -> bool:
        return self.drives is Drives.SHARED_BUS

    @property
    def configuration(self) -> str:
        """'robot_only' or 'redundant'."""
        return "robot_only" if self.robot_only else "redundant"

    @property
    def label(self) -> str:
        return f"{self.configuration}, {self.drives.folder}"

    def to_json(self) -> dict:
        return {**dc.asdict(self), "drives": self.drives.value}

    @classmethod
    def from_json(cls, data: dict) -> Case:
        """The case of a JSON object; DrakeCellError on an unknown key or a bad value. The drives of version
        0.1.0's files (two booleans, ``regenerative`` and ``shared_bus``) are read as their kind."""
        if not isinstance(data, dict):
            raise DrakeCellError(f"case: expected an object, got {data!r}")
        names = {f.name for f in dc.fields(cls)}
        legacy = {"regenerative", "shared_bus"}
        unknown = sorted(set(data) - names - legacy)
        if unknown:
            raise DrakeCellError(f"case: unknown key '{unknown[0]}' (expected {sorted(names)})")
        if legacy & set(data):
            if "drives" in data:
                raise DrakeCellError("case: expected either 'drives' or the booleans of version 0.1.0, not both")
            flags = {k: data[k] for k in legacy & set(data)}
            if not all(isinstance(v, bool) for v in flags.values()):
                raise DrakeCellError(f"case: expected true or false, got {flags}")
            regenerative, shared_bus = flags.get("regenerative", True), flags.get("shared_bus", False)
            if regenerative and shared_bus:
                raise DrakeCellError("case: a shared DC bus is a kind of non-regenerative drive (regenerative=false)")
            kind = Drives.REGENERATIVE if regenerative else Drives.SHARED_BUS if shared_bus else Drives.PER_DRIVE
            data = {**{k: v for k, v in data.items() if k not in legacy}, "drives": kind}
        return cls(**data)

"""The study case: which configuration, which drives, which via timing, which table formula."""

from __future__ import annotations

import dataclasses as dc

from drake_cell.errors import DrakeCellError

VIA_TIMINGS = ("paper", "synchronized")
TABLE_FORMULAS = ("corrected", "printed")
DRIVES = ("regenerative", "per-drive", "shared-bus")


@dc.dataclass(frozen=True)
class Case:
    """Robot alone or redundant cell (robot + moving table); the drives: regenerative (E = the integral of
    the sum of every drive's power), per-drive braking resistors (``regenerative=False``: each drive burns its
    own braking energy, E = the integral of sum_j max(P_j, 0)) or, beyond the paper, a shared DC bus
    (``regenerative=False, shared_bus=True``: one axis's braking feeds the others before the resistor, E =
    the integral of max(sum_j P_j + P_table, 0)); the via timing (``paper``: the first via-points with the
    table at its start, the rest at its end; ``synchronized``: each via-point where the table is at its
    time); the table's Eq. 21 (``corrected`` or ``printed``); and whether the URDF's joint position limits
    are constraints (beyond the paper's Eq. 22)."""

    robot_only: bool = False
    regenerative: bool = True
    via_timing: str = "paper"
    table_formula: str = "corrected"
    position_limits: bool = False
    shared_bus: bool = False

    def __post_init__(self):
        for f in dc.fields(self):
            value = getattr(self, f.name)
            if f.type in (bool, "bool") and not isinstance(value, bool):
                raise DrakeCellError(f"case.{f.name}: expected true or false, got {value!r}")
        if self.via_timing not in VIA_TIMINGS:
            raise DrakeCellError(f"via timing '{self.via_timing}': expected one of {', '.join(VIA_TIMINGS)}")
        if self.table_formula not in TABLE_FORMULAS:
            raise DrakeCellError(f"table formula '{self.table_formula}': expected one of {', '.join(TABLE_FORMULAS)}")
        if self.shared_bus and self.regenerative:
            raise DrakeCellError("case: a shared DC bus is a kind of non-regenerative drive (regenerative=False)")
        if self.shared_bus and self.table_formula == "printed":
            raise DrakeCellError("case: on a shared DC bus the table's power is integrated, not Eq. 21 (printed)")

    @classmethod
    def of_drives(cls, drives: str, **fields) -> Case:
        """The case of a drive kind's name: regenerative, per-drive or shared-bus."""
        if drives not in DRIVES:
            raise DrakeCellError(f"drives '{drives}': expected one of {', '.join(DRIVES)}")
        return cls(regenerative=drives == "regenerative", shared_bus=drives == "shared-bus", **fields)

    @property
    def drives(self) -> str:
        """regenerative, per-drive or shared-bus."""
        return "regenerative" if self.regenerative else "shared-bus" if self.shared_bus else "per-drive"

    @property
    def configuration(self) -> str:
        """'robot_only' or 'redundant'."""
        return "robot_only" if self.robot_only else "redundant"

    @property
    def label(self) -> str:
        drives = {"regenerative": "regen", "per-drive": "non_regen", "shared-bus": "shared_bus"}[self.drives]
        return f"{self.configuration}, {drives}"

    def to_json(self) -> dict:
        return dc.asdict(self)

    @classmethod
    def from_json(cls, data: dict) -> Case:
        """The case of a JSON object; DrakeCellError on an unknown key or a bad value."""
        if not isinstance(data, dict):
            raise DrakeCellError(f"case: expected an object, got {data!r}")
        names = {f.name for f in dc.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise DrakeCellError(f"case: unknown key '{unknown[0]}' (expected {sorted(names)})")
        return cls(**data)

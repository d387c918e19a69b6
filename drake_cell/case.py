"""The study case: which configuration, which drives, which via timing, which table formula."""

from __future__ import annotations

import dataclasses as dc

from drake_cell.errors import DrakeCellError

VIA_TIMINGS = ("paper", "synchronized")
TABLE_FORMULAS = ("corrected", "printed")


@dc.dataclass(frozen=True)
class Case:
    """Robot alone or redundant cell (robot + moving table), regenerative drives or not, the via timing
    (``paper``: the pick half with the table at its start, the place half at its end; ``synchronized``:
    each via-point where the table is at its time), the table's Eq. 21 (``corrected`` or ``printed``),
    and whether the URDF's joint position limits are constraints (beyond the paper's Eq. 22)."""

    robot_only: bool = False
    regenerative: bool = True
    via_timing: str = "paper"
    table_formula: str = "corrected"
    position_limits: bool = False

    def __post_init__(self):
        for f in dc.fields(self):
            value = getattr(self, f.name)
            if f.type in (bool, "bool") and not isinstance(value, bool):
                raise DrakeCellError(f"case.{f.name}: expected true or false, got {value!r}")
        if self.via_timing not in VIA_TIMINGS:
            raise DrakeCellError(f"via timing '{self.via_timing}': expected one of {', '.join(VIA_TIMINGS)}")
        if self.table_formula not in TABLE_FORMULAS:
            raise DrakeCellError(f"table formula '{self.table_formula}': expected one of {', '.join(TABLE_FORMULAS)}")

    @property
    def configuration(self) -> str:
        """'robot_only' or 'redundant'."""
        return "robot_only" if self.robot_only else "redundant"

    @property
    def label(self) -> str:
        return f"{self.configuration}, {'regen' if self.regenerative else 'non_regen'}"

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

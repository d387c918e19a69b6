"""The answer of a solve: its status, the binding limit, the timing, and the exact evaluation of the motion."""

from __future__ import annotations

import dataclasses as dc
import enum
import json
import math

import numpy as np
from pydrake.trajectories import BsplineTrajectory, PiecewisePolynomial

from drake_cell.case import Case
from drake_cell.cell.case_model import FEASIBILITY_TOLERANCE, Peaks
from drake_cell.errors import DrakeCellError
from drake_cell.pipeline.evaluation import Evaluation
from drake_cell.timing import Timing
from drake_cell.trajectories.bspline import TRAJECTORIES
from drake_cell.trajectories.double_s import DoubleSTrajectory


def violation_text(violation: float, binding: str) -> str:
    """The exact check of a solve in words: the constraint with the largest violation, or that none is violated."""
    if violation <= FEASIBILITY_TOLERANCE:
        return f"no constraint violated (nearest limit: {binding})"
    return f"largest violation {violation:.3g} ({binding})"


class Status(str, enum.Enum):
    """How a solve ended: optimal (a feasible local optimum, re-checked with the exact model), infeasible
    (the solver proved the constraints inconsistent and the exact model agrees), failed (anything else)."""

    OPTIMAL = "optimal"
    INFEASIBLE = "infeasible"
    FAILED = "failed"


@dc.dataclass(frozen=True)
class Solution:
    """What one solve found. ``timing`` is the answer, or where the solver stopped when it did not succeed;
    ``evaluation`` (energies per motor and of the table, peaks against limits, joint ranges, the robot's and
    the table's trajectories) is there only when the status is optimal. ``preset`` is the cell's preset as
    plain data (``Cell.from_dict(solution.preset)`` rebuilds the cell)."""

    status: Status
    detail: str
    binding: str  # the limit nearest to (or farthest past) its bound
    max_violation: float  # largest relative constraint violation, re-evaluated with the exact model
    solver: str
    evaluations: int  # gradient evaluations (Drake's SNOPT/IPOPT bindings expose no iteration count)
    solve_time_s: float
    start: str
    case: Case
    timing: Timing
    evaluation: Evaluation | None
    preset: dict | None = None
    trajectory: str = "434"  # the family: the paper's 434 spline, or the free-form "bspline"
    branch: str = ""  # the IK branch's name (kinematics.IKBranch; its postures are the evaluation's)
    cycle_time_range_s: tuple[float, float] | None = None  # the range searched with the cycle time free

    @property
    def at_bound(self) -> str | None:
        """ "lower" or "upper" where a free cycle time ends at that end of its range (within AT_BOUND_REL of
        it: the least energy may lie beyond the range), else None (also for a fixed cycle time)."""
        if self.cycle_time_range_s is None:
            return None
        T, (lo, hi) = self.timing.cycle_time_s, self.cycle_time_range_s
        if T <= lo * (1 + AT_BOUND_REL):
            return "lower"
        return "upper" if T >= hi * (1 - AT_BOUND_REL) else None

    @property
    def success(self) -> bool:
        return self.status is Status.OPTIMAL

    @property
    def limits_text(self) -> str:
        """The constraint with the largest exact violation, or that none is violated (and the nearest limit)."""
        return violation_text(self.max_violation, self.binding)

    def _result(self) -> Evaluation:
        if self.evaluation is None:
            raise DrakeCellError(f"no result: the solve ended {self.status.value} ({self.detail})")
        return self.evaluation

    @property
    def energy_total_J(self) -> float:
        return self._result().energy_total_J

    @property
    def energy_per_motor_J(self) -> dict[str, float]:
        e = self._result()
        return dict(zip(e.joint_names, e.energy_per_motor_J.tolist(), strict=True))

    @property
    def energy_table_J(self) -> float:
        return self._result().energy_table_J

    @property
    def peaks(self) -> Peaks:
        return self._result().peaks

    @property
    def limits(self) -> Peaks:
        return self._result().limits

    @property
    def robot_trajectory(self) -> PiecewisePolynomial | BsplineTrajectory:
        return self._result().robot_trajectory

    @property
    def table_trajectory(self) -> DoubleSTrajectory | None:
        return self._result().table_trajectory

    def to_json(self) -> dict:
        """Plain data (finite numbers only) that :meth:`from_json` turns back into an equal Solution."""
        out = {
            "status": self.status.value,
            "detail": self.detail,
            "binding": self.binding,
            "max_violation": self.max_violation if math.isfinite(self.max_violation) else None,
            "solver": self.solver,
            "evaluations": self.evaluations,
            "solve_time_s": self.solve_time_s,
            "start": self.start,
            "case": self.case.to_json(),
            "timing": self.timing.to_json(),
            "evaluation": None if self.evaluation is None else self.evaluation.to_json(),
            "preset": self.preset,
            "trajectory": self.trajectory,
            "branch": self.branch,
            "cycle_time_range_s": None if self.cycle_time_range_s is None else list(self.cycle_time_range_s),
            "at_bound": self.at_bound,
        }
        _check_finite(out, "solution")
        return out

    def dumps(self) -> str:
        """The JSON text of to_json() (never NaN or Infinity)."""
        return json.dumps(self.to_json(), indent=2, allow_nan=False)

    @classmethod
    def from_json(cls, data: dict) -> Solution:
        """The Solution of to_json()'s data, every field checked (its type, finite numbers, a status consistent
        with its evaluation); DrakeCellError naming the field that is missing or malformed."""
        if not isinstance(data, dict):
            raise DrakeCellError(f"solution: expected a JSON object, got {type(data).__name__}")
        unknown = sorted(set(data) - set(FIELDS))
        if unknown:
            raise DrakeCellError(f"solution: unknown field '{unknown[0]}' (expected {', '.join(FIELDS)})")
        missing = [k for k in FIELDS if k not in data and k not in OPTIONAL_FIELDS]
        if missing:
            raise DrakeCellError(f"solution: missing field '{missing[0]}'")
        try:
            status = Status(data["status"])
        except ValueError:
            raise DrakeCellError(
                f"solution.status: expected one of {', '.join(s.value for s in Status)}, got {data['status']!r}"
            ) from None
        violation = data["max_violation"]
        if violation is not None:
            violation = _number(violation, "max_violation")
        trajectory = data.get("trajectory", "434")
        if trajectory not in TRAJECTORIES:
            raise DrakeCellError(f"solution.trajectory: expected one of {', '.join(TRAJECTORIES)}, got {trajectory!r}")
        evaluations = data["evaluations"]
        if isinstance(evaluations, bool) or not isinstance(evaluations, int) or evaluations < 0:
            raise DrakeCellError(f"solution.evaluations: expected a whole number >= 0, got {evaluations!r}")
        preset = data.get("preset")
        if preset is not None and not isinstance(preset, dict):
            raise DrakeCellError(
                f"solution.preset: expected the cell's preset as an object, got {type(preset).__name__}"
            )
        if (status is Status.OPTIMAL) != (data["evaluation"] is not None):
            raise DrakeCellError(
                f"solution.evaluation: expected an evaluation exactly when the status is optimal (status "
                f"'{status.value}', evaluation {'present' if data['evaluation'] is not None else 'null'})"
            )
        if status is Status.OPTIMAL and (violation is None or violation > FEASIBILITY_TOLERANCE):
            raise DrakeCellError(
                f"solution.max_violation: an optimal solution violates no constraint (at most "
                f"{FEASIBILITY_TOLERANCE:g}), got {violation!r}"
            )
        try:
            evaluation = None if data["evaluation"] is None else Evaluation.from_json(data["evaluation"])
            solution = cls(
                status=status,
                detail=_text(data["detail"], "detail"),
                binding=_text(data["binding"], "binding"),
                max_violation=math.inf if violation is None else violation,
                solver=_text(data["solver"], "solver"),
                evaluations=evaluations,
                solve_time_s=_number(data["solve_time_s"], "solve_time_s"),
                start=_text(data["start"], "start"),
                case=Case.from_json(data["case"]),
                timing=Timing.from_json(data["timing"]),
                evaluation=evaluation,
                preset=preset,
                trajectory=trajectory,
                branch=_text(data.get("branch", ""), "branch"),
                cycle_time_range_s=_range(data.get("cycle_time_range_s")),
            )
            if data.get("at_bound", solution.at_bound) != solution.at_bound:
                raise DrakeCellError(
                    f"solution.at_bound: {data['at_bound']!r} is not where its cycle time lies in its range "
                    f"({solution.at_bound!r})"
                )
            return solution
        except (KeyError, TypeError, ValueError, IndexError, OverflowError, RecursionError) as e:
            if isinstance(e, DrakeCellError):
                raise
            raise DrakeCellError(f"solution: malformed ({(str(e).splitlines() or [type(e).__name__])[0]})") from None

    def __reduce__(self):  # pickled (to and from a process pool) through its exact JSON form
        return (Solution.from_json, (self.to_json(),))


FIELDS = (
    "status", "detail", "binding", "max_violation", "solver", "evaluations", "solve_time_s", "start", "case",
    "timing", "evaluation", "preset", "trajectory", "branch", "cycle_time_range_s", "at_bound",
)  # fmt: skip
# written since 0.1.0 (an older file's trajectory is the 434) and 0.2.0 (an older file's branch is the preset's)
OPTIONAL_FIELDS = ("preset", "trajectory", "branch", "cycle_time_range_s", "at_bound")
# A free cycle time this close to an end of its range (relative), where SNOPT leaves an active bound, is at it.
AT_BOUND_REL = 1e-6


def _text(value, field: str) -> str:
    if not isinstance(value, str):
        raise DrakeCellError(f"solution.{field}: expected text, got {type(value).__name__}")
    return value


def _range(value) -> tuple[float, float] | None:
    """A searched cycle-time range [lower, upper] (s), or None."""
    if value is None:
        return None
    if not isinstance(value, list) or len(value) != 2:
        raise DrakeCellError(f"solution.cycle_time_range_s: expected [lower, upper] in s or null, got {value!r}")
    lo, hi = (_number(v, "cycle_time_range_s") for v in value)
    if not 0 < lo < hi:
        raise DrakeCellError(f"solution.cycle_time_range_s: expected 0 < lower < upper, got {value!r}")
    return lo, hi


def _number(value, field: str) -> float:
    """A finite number >= 0 (JSON's numbers; neither a boolean nor inf, which 1e400 reads as)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
        raise DrakeCellError(f"solution.{field}: expected a finite number >= 0, got {value!r}")
    return float(value)


def _check_finite(value, where: str) -> None:
    """Raises DrakeCellError at the first non-finite number: JSON has no NaN or Infinity."""
    if isinstance(value, float) and not math.isfinite(value):
        raise DrakeCellError(f"{where}: the result is not finite ({value})")
    if isinstance(value, dict):
        for k, v in value.items():
            _check_finite(v, f"{where}.{k}")
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            _check_finite(v, f"{where}[{i}]")
    elif isinstance(value, np.ndarray):
        _check_finite(value.tolist(), where)

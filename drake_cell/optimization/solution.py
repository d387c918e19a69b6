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
        }
        _check_finite(out, "solution")
        return out

    def dumps(self) -> str:
        """The JSON text of to_json() (never NaN or Infinity)."""
        return json.dumps(self.to_json(), indent=2, allow_nan=False)

    @classmethod
    def from_json(cls, data: dict) -> Solution:
        """The Solution of to_json()'s data; DrakeCellError naming what is missing or malformed."""
        if not isinstance(data, dict):
            raise DrakeCellError(f"solution: expected a JSON object, got {type(data).__name__}")
        try:
            evaluation = None if data["evaluation"] is None else Evaluation.from_json(data["evaluation"])
            return cls(
                status=Status(data["status"]),
                detail=str(data["detail"]),
                binding=str(data["binding"]),
                max_violation=math.inf if data["max_violation"] is None else float(data["max_violation"]),
                solver=str(data["solver"]),
                evaluations=int(data["evaluations"]),
                solve_time_s=float(data["solve_time_s"]),
                start=str(data["start"]),
                case=Case.from_json(data["case"]),
                timing=Timing.from_json(data["timing"]),
                evaluation=evaluation,
                preset=data.get("preset"),
                trajectory=str(data.get("trajectory", "434")),
            )
        except KeyError as e:
            raise DrakeCellError(f"solution: missing field {e}") from None
        except (TypeError, ValueError) as e:
            raise DrakeCellError(f"solution: malformed ({str(e).splitlines()[0]})") from None

    def __reduce__(self):  # pickled (to and from a process pool) through its exact JSON form
        return (Solution.from_json, (self.to_json(),))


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

"""drake-cell: energy-optimal motion for redundant robotic cells (a robot plus a linear unit), built on Drake.

The nouns::

    cell = Cell.from_yaml("models/paper_literal.yaml")      # or Cell.from_dict(data), cell.with_changes(...)
    case = Case(robot_only=False, regenerative=True)       # configuration, drives, via timing
    solution = optimize(cell, case, cycle_time=3.0)        # or cycle_time_range=(2.0, 7.0)
    solution.status, solution.energy_total_J, solution.robot_trajectory   # a frozen, queryable result
    evaluation = evaluate(cell, case, Timing((0.6,) * 5))  # one timing, with the exact model
    result = sweep(cell, case, SweepRange(7.0, 2.0, 0.1))  # the optimum at each cycle time

Every error caused by the input is a :class:`DrakeCellError` (a ValueError) with a one-line message.
"""

from importlib.metadata import PackageNotFoundError, version

from drake_cell.case import Case
from drake_cell.cell import Cell
from drake_cell.cycle_time_sweep import SweepRange, SweepResult, sweep
from drake_cell.errors import DrakeCellError
from drake_cell.evaluation import Evaluation, evaluate
from drake_cell.model import Peaks
from drake_cell.solution import Solution, Status
from drake_cell.solve import optimize
from drake_cell.timing import Timing

try:
    __version__ = version("drake_cell")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"

__all__ = [
    "Case",
    "Cell",
    "DrakeCellError",
    "Evaluation",
    "Peaks",
    "Solution",
    "Status",
    "SweepRange",
    "SweepResult",
    "Timing",
    "__version__",
    "evaluate",
    "optimize",
    "sweep",
]

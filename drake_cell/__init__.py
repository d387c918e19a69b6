"""drake-cell: energy-optimal motion for redundant robotic cells (a robot plus a linear unit), built on Drake.

The nouns::

    cell = Cell.from_yaml("models/paper_literal.yaml")      # or Cell.from_dict(data), cell.with_changes(...)
    case = Case(robot_only=False, drives="regenerative")       # configuration, drives, via timing
    solution = optimize(cell, case, cycle_time=3.0)        # or cycle_time_range=(2.0, 7.0)
    solution.status, solution.energy_total_J, solution.robot_trajectory   # a frozen, queryable result
    evaluation = evaluate(cell, case, Timing((0.4, 0.2, 1.8, 0.2, 0.4), 1.2))  # one timing, the exact model
    result = sweep(cell, case, SweepRange(7.0, 2.0, 0.1))  # the optimum at each cycle time

Every error caused by the input is a :class:`DrakeCellError` (a ValueError) with a one-line message.
"""

from importlib.metadata import PackageNotFoundError, version
from typing import TYPE_CHECKING

from drake_cell.lazy import lazy_exports

if TYPE_CHECKING:  # what a type checker sees of the lazy names below
    from drake_cell.case import Case, Drives
    from drake_cell.cell.case_model import Peaks
    from drake_cell.cell.plant import Cell
    from drake_cell.errors import DrakeCellError, InfeasibleError, PresetError, TaskError
    from drake_cell.optimization.cycle_time_sweep import SweepRange, SweepResult, sweep
    from drake_cell.optimization.solution import Solution, Status
    from drake_cell.optimization.solve import optimize
    from drake_cell.pipeline.evaluation import Evaluation, evaluate
    from drake_cell.timing import Timing

# The public names and the modules they live in; imported on first use (PEP 562), so that `import drake_cell`
# is quick and the command line can handle Ctrl-C from its first instant.
_EXPORTS = {
    "Case": "drake_cell.case",
    "Drives": "drake_cell.case",
    "Cell": "drake_cell.cell.plant",
    "SweepRange": "drake_cell.optimization.cycle_time_sweep",
    "SweepResult": "drake_cell.optimization.cycle_time_sweep",
    "sweep": "drake_cell.optimization.cycle_time_sweep",
    "DrakeCellError": "drake_cell.errors",
    "PresetError": "drake_cell.errors",
    "TaskError": "drake_cell.errors",
    "InfeasibleError": "drake_cell.errors",
    "Evaluation": "drake_cell.pipeline.evaluation",
    "evaluate": "drake_cell.pipeline.evaluation",
    "Peaks": "drake_cell.cell.case_model",
    "Solution": "drake_cell.optimization.solution",
    "Status": "drake_cell.optimization.solution",
    "optimize": "drake_cell.optimization.solve",
    "Timing": "drake_cell.timing",
}

try:
    __version__ = version("drake_cell")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"

__all__ = [
    "Case",
    "Cell",
    "DrakeCellError",
    "Drives",
    "Evaluation",
    "InfeasibleError",
    "Peaks",
    "PresetError",
    "Solution",
    "Status",
    "SweepRange",
    "SweepResult",
    "TaskError",
    "Timing",
    "__version__",
    "evaluate",
    "optimize",
    "sweep",
]


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

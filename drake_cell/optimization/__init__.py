"""Energy-optimal timing (Eq. 22): the solution, the timing program on Drake's MathematicalProgram
(SNOPT or IPOPT), the starts and the public optimize(), and the cycle-time sweep (Figs. 2, 7).
"""

from typing import TYPE_CHECKING

from drake_cell.lazy import lazy_exports

if TYPE_CHECKING:  # what a type checker sees of the lazy names below
    from drake_cell.optimization.cycle_time_sweep import SweepRange, SweepResult, sweep, write_sweep_csv
    from drake_cell.optimization.solution import Solution, Status
    from drake_cell.optimization.solve import initial_guesses, optimize, task_cycle_time_range
    from drake_cell.optimization.timing_program import TimingProblem

_EXPORTS = {
    "Solution": "drake_cell.optimization.solution",
    "Status": "drake_cell.optimization.solution",
    "SweepRange": "drake_cell.optimization.cycle_time_sweep",
    "SweepResult": "drake_cell.optimization.cycle_time_sweep",
    "TimingProblem": "drake_cell.optimization.timing_program",
    "initial_guesses": "drake_cell.optimization.solve",
    "optimize": "drake_cell.optimization.solve",
    "task_cycle_time_range": "drake_cell.optimization.solve",
    "sweep": "drake_cell.optimization.cycle_time_sweep",
    "write_sweep_csv": "drake_cell.optimization.cycle_time_sweep",
}
__all__ = [
    "Solution",
    "Status",
    "SweepRange",
    "SweepResult",
    "TimingProblem",
    "initial_guesses",
    "optimize",
    "sweep",
    "task_cycle_time_range",
    "write_sweep_csv",
]
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

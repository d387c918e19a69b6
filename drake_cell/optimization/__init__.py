"""Energy-optimal timing (Eq. 22): the solution, the timing program on Drake's MathematicalProgram
(SNOPT or IPOPT), the starts and the public optimize(), and the cycle-time sweep (Figs. 2, 7).
"""

from drake_cell.optimization.cycle_time_sweep import SweepRange, SweepResult, sweep, write_sweep_csv
from drake_cell.optimization.solution import Solution, Status
from drake_cell.optimization.solve import initial_guesses, optimize
from drake_cell.optimization.timing_program import TimingProblem

__all__ = [
    "Solution",
    "Status",
    "SweepRange",
    "SweepResult",
    "TimingProblem",
    "initial_guesses",
    "optimize",
    "sweep",
    "write_sweep_csv",
]

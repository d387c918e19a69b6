"""From a decision vector to what the cell does: the motion (434 or free form, and the table's double-S),
the energy per cycle with exact gradients (Eqs. 5, 18, 21), the peaks and joint ranges against their limits,
and the exact evaluation of one timing.
"""

from drake_cell.pipeline.energy import CellEnergy, cell_energy
from drake_cell.pipeline.evaluation import Evaluation, evaluate
from drake_cell.pipeline.motion import Motion, fit_motion
from drake_cell.pipeline.peaks import segment_peaks
from drake_cell.pipeline.ranges import joint_range

__all__ = [
    "CellEnergy",
    "Evaluation",
    "Motion",
    "cell_energy",
    "evaluate",
    "fit_motion",
    "joint_range",
    "segment_peaks",
]

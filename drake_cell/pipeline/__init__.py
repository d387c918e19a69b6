"""From a decision vector to what the cell does: the motion (434 or free form, and the table's double-S),
the energy per cycle with exact gradients (Eqs. 5, 18, 21), the peaks and joint ranges against their limits,
and the exact evaluation of one timing.
"""

from typing import TYPE_CHECKING

from drake_cell.lazy import lazy_exports

if TYPE_CHECKING:  # what a type checker sees of the lazy names below
    from drake_cell.pipeline.energy import CellEnergy, cell_energy
    from drake_cell.pipeline.evaluation import Evaluation, evaluate
    from drake_cell.pipeline.motion import Motion, fit_motion
    from drake_cell.pipeline.peaks import segment_peaks
    from drake_cell.pipeline.ranges import joint_range

_EXPORTS = {
    "CellEnergy": "drake_cell.pipeline.energy",
    "Evaluation": "drake_cell.pipeline.evaluation",
    "Motion": "drake_cell.pipeline.motion",
    "cell_energy": "drake_cell.pipeline.energy",
    "evaluate": "drake_cell.pipeline.evaluation",
    "fit_motion": "drake_cell.pipeline.motion",
    "joint_range": "drake_cell.pipeline.ranges",
    "segment_peaks": "drake_cell.pipeline.peaks",
}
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
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

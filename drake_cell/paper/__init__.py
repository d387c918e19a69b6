"""The paper's study (Boscariol & Richiedei 2019) and what goes beyond it: the published numbers, one case
end to end, the claims of the text, the calibration of what the paper leaves out, the layout co-design, the
free form against the 434, ``drake-cell reproduce`` and its report.
"""

from typing import TYPE_CHECKING

from drake_cell.lazy import lazy_exports

# The study's process pool (`reproduce --workers`): two processes keep two cores busy; more workers than cores
# only wait. Here, not in reproduce, so that the command line's options need not import the study.
DEFAULT_WORKERS = 2

if TYPE_CHECKING:  # what a type checker sees of the lazy names below
    from drake_cell.paper.beyond434 import FreeFormComparison, compare_free_form
    from drake_cell.paper.calibrate import Fit
    from drake_cell.paper.claims import Claim, all_claims
    from drake_cell.paper.layout import LayoutGrid, LayoutResult
    from drake_cell.paper.published import PAPER_OPTIMA
    from drake_cell.paper.report import write_outputs
    from drake_cell.paper.study import CaseResult, run_case

_EXPORTS = {
    "CaseResult": "drake_cell.paper.study",
    "Claim": "drake_cell.paper.claims",
    "Fit": "drake_cell.paper.calibrate",
    "FreeFormComparison": "drake_cell.paper.beyond434",
    "LayoutGrid": "drake_cell.paper.layout",
    "LayoutResult": "drake_cell.paper.layout",
    "PAPER_OPTIMA": "drake_cell.paper.published",
    "all_claims": "drake_cell.paper.claims",
    "compare_free_form": "drake_cell.paper.beyond434",
    "run_case": "drake_cell.paper.study",
    "write_outputs": "drake_cell.paper.report",
}
__all__ = [
    "CaseResult",
    "Claim",
    "Fit",
    "FreeFormComparison",
    "LayoutGrid",
    "LayoutResult",
    "PAPER_OPTIMA",
    "all_claims",
    "compare_free_form",
    "run_case",
    "write_outputs",
]
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

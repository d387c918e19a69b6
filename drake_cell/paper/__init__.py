"""The paper's study (Boscariol & Richiedei 2019) and what goes beyond it: the published numbers, one case
end to end, the claims of the text, the calibration of what the paper leaves out, the layout co-design, the
free form against the 434, ``drake-cell reproduce`` and its report.
"""

from drake_cell.paper.beyond434 import FreeFormComparison, compare_free_form
from drake_cell.paper.calibrate import Fit
from drake_cell.paper.claims import Claim, all_claims
from drake_cell.paper.layout import LayoutGrid, LayoutResult
from drake_cell.paper.published import PAPER_OPTIMA
from drake_cell.paper.report import write_outputs
from drake_cell.paper.study import CaseResult, run_case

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

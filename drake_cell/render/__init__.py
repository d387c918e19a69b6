"""What a person looks at: the paper's figures as PNG, the Meshcat animation as one self-contained HTML
page, and an optimum's motion sampled at a fixed rate for a controller.
"""

from typing import TYPE_CHECKING

from drake_cell.lazy import lazy_exports

if TYPE_CHECKING:  # what a type checker sees of the lazy names below
    from drake_cell.render.animate import export_animation
    from drake_cell.render.export import trajectory_csv
    from drake_cell.render.figures import save_png

_EXPORTS = {
    "export_animation": "drake_cell.render.animate",
    "save_png": "drake_cell.render.figures",
    "trajectory_csv": "drake_cell.render.export",
}
__all__ = [
    "export_animation",
    "save_png",
    "trajectory_csv",
]
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

"""What a person looks at: the paper's figures as PNG, the Meshcat animation as one self-contained HTML
page, and an optimum's motion sampled at a fixed rate for a controller.
"""

from drake_cell.render.animate import export_animation
from drake_cell.render.export import trajectory_csv
from drake_cell.render.figures import save_png

__all__ = ["export_animation", "save_png", "trajectory_csv"]

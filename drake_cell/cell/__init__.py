"""The cell: its preset (typed, validated YAML), the packaged presets, the URDF in a MultibodyPlant with its
dynamics compiled, the arm's kinematics, the drives (Eqs. 1-4), the via plan, and the case model that gathers
the numbers one study case needs.
"""

from drake_cell.cell.case_model import CaseModel, Peaks
from drake_cell.cell.config import CellConfig, load_config
from drake_cell.cell.drives import DriveModel
from drake_cell.cell.kinematics import ScaraKinematics, SerialKinematics
from drake_cell.cell.plant import Cell, RobotDynamics
from drake_cell.cell.presets import MODELS_DIR, PACKAGED_PRESETS, preset_path
from drake_cell.cell.via_plan import ViaPlan

__all__ = [
    "CaseModel",
    "Cell",
    "CellConfig",
    "DriveModel",
    "MODELS_DIR",
    "PACKAGED_PRESETS",
    "Peaks",
    "RobotDynamics",
    "ScaraKinematics",
    "SerialKinematics",
    "ViaPlan",
    "load_config",
    "preset_path",
]

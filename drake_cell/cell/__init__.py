"""The cell: its preset (typed, validated YAML), the packaged presets, the URDF in a MultibodyPlant with its
dynamics compiled, the arm's kinematics, the drives (Eqs. 1-4), the via plan, and the case model that gathers
the numbers one study case needs.
"""

from typing import TYPE_CHECKING

from drake_cell.lazy import lazy_exports

if TYPE_CHECKING:  # what a type checker sees of the lazy names below
    from drake_cell.cell.case_model import CaseModel, Peaks
    from drake_cell.cell.config import CellConfig, load_config
    from drake_cell.cell.drives import DriveModel
    from drake_cell.cell.kinematics import ScaraKinematics, SerialKinematics
    from drake_cell.cell.plant import Cell, RobotDynamics
    from drake_cell.cell.presets import MODELS_DIR, PACKAGED_PRESETS, preset_path
    from drake_cell.cell.via_plan import ViaPlan

_EXPORTS = {
    "CaseModel": "drake_cell.cell.case_model",
    "Cell": "drake_cell.cell.plant",
    "CellConfig": "drake_cell.cell.config",
    "DriveModel": "drake_cell.cell.drives",
    "MODELS_DIR": "drake_cell.cell.presets",
    "PACKAGED_PRESETS": "drake_cell.cell.presets",
    "Peaks": "drake_cell.cell.case_model",
    "RobotDynamics": "drake_cell.cell.plant",
    "ScaraKinematics": "drake_cell.cell.kinematics",
    "SerialKinematics": "drake_cell.cell.kinematics",
    "ViaPlan": "drake_cell.cell.via_plan",
    "load_config": "drake_cell.cell.config",
    "preset_path": "drake_cell.cell.presets",
}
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
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

"""The packaged presets and URDF: the project's top-level models/ folder, installed as drake_cell/models.

pyproject.toml maps the package ``drake_cell.models`` onto models/, so a wheel carries the
files inside the package and an editable install points at the folder itself. The CLI's
preset argument is a path to a YAML or the name of one of these (``paper_literal``).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from drake_cell.errors import PresetError

URDF_NAME = "scara_cell.urdf"


def _models_dir() -> Path:
    """The checkout's models/ when this code runs from a source checkout, else the installed package's.

    The checkout is asked first because there importlib.resources cannot be trusted: run from
    PYTHONPATH, drake_cell.models may be missing or found in another checkout's editable install,
    and on Python 3.11 files() fails on the placeholder that setuptools' editable finder puts in
    the namespace package's path (NotADirectoryError).
    """
    checkout = Path(__file__).resolve().parents[2]
    if (checkout / "pyproject.toml").is_file() and (checkout / "models" / URDF_NAME).is_file():
        return checkout / "models"
    # An installed wheel. drake_cell.models has no __init__.py: files() is a MultiplexedPath, whose
    # joinpath gives a real file's Path.
    return Path(resources.files("drake_cell.models").joinpath(URDF_NAME)).parent  # pyright: ignore[reportArgumentType]


MODELS_DIR = _models_dir()
PACKAGED_PRESETS = tuple(sorted(p.stem for p in MODELS_DIR.glob("*.yaml")))


def preset_path(name_or_path: str | Path) -> Path:
    """A preset file: the user's own YAML at that path, else the packaged preset of that name
    ("paper_literal" or "paper_literal.yaml"); PresetError naming what was expected otherwise."""
    path = Path(name_or_path)
    if path.is_file():
        return path
    if path.name == str(name_or_path):  # a bare name, no folder
        packaged = MODELS_DIR / (path.name if path.suffix == ".yaml" else f"{path.name}.yaml")
        if packaged.is_file():
            return packaged
    raise PresetError(
        f"{name_or_path}: no such preset file, nor a packaged preset "
        f"(expected a preset YAML's path or one of {', '.join(PACKAGED_PRESETS)})"
    )

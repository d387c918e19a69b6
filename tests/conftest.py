"""Shared fixtures: the paper preset, its Cell (plant + compiled dynamics), and modified copies of the preset."""

from __future__ import annotations

import copy
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from pydrake.common.yaml import yaml_dump, yaml_load

from drake_cell.cell.config import CellConfig, load_config
from drake_cell.cell.plant import Cell
from drake_cell.numerics.piecewise import PiecewiseSpline, derivative_basis, locate

REPO = Path(__file__).resolve().parents[1]
# A command's time limit in a test: a guard against a hang, never a speed limit (a loaded machine's `reproduce`
# took over 300 s).
HANG_S = 1200
PRESET = REPO / "models" / "paper_literal.yaml"
URDF = REPO / "models" / "scara_cell.urdf"


@pytest.fixture(scope="session")
def cfg() -> CellConfig:
    return load_config(PRESET)


@pytest.fixture(scope="session")
def cell(cfg: CellConfig) -> Cell:
    c = Cell(cfg)
    c.dynamics  # noqa: B018  (compile the symbolic dynamics once for the whole session)
    return c


@pytest.fixture(scope="session")
def raw_preset() -> dict:
    """The preset as plain YAML data (dicts and lists), with the URDF path made absolute."""
    raw = yaml_load(filename=str(PRESET))
    raw["urdf"] = str(URDF)
    return raw


@pytest.fixture
def write_preset(tmp_path: Path, raw_preset: dict) -> Callable[[Callable[[dict], None] | None, str], Path]:
    """write_preset(edit, name) writes a copy of the preset, changed in place by edit(raw), into tmp_path."""

    def write(edit: Callable[[dict], None] | None = None, name: str = "preset.yaml") -> Path:
        raw = copy.deepcopy(raw_preset)
        if edit is not None:
            edit(raw)
        path = tmp_path / name
        path.write_text(yaml_dump(raw))
        return path

    return write


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20190220)


def evaluate_at(spline: PiecewiseSpline, t: np.ndarray, order: int) -> np.ndarray:
    """d^order q / dt^order at absolute times t: (len(t), nj), straight from the coefficients (the check's own
    evaluation, apart from the pipeline's sampling)."""
    seg, s = locate(spline.breaks, t)
    basis = derivative_basis(s, order, spline.coeffs.shape[1])  # (nc, n)
    return np.einsum("kn,nkj->nj", basis, spline.coeffs[seg]) / spline.durations[seg, None] ** order

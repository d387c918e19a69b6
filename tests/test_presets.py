"""The packaged presets: a preset by name or by path, and an optimum JSON that names its preset absolutely."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from conftest import PRESET, REPO

from drake_cell import cli
from drake_cell.cell.plant import Cell
from drake_cell.cell.presets import MODELS_DIR, PACKAGED_PRESETS, URDF_NAME, preset_path
from drake_cell.errors import DrakeCellError
from drake_cell.render.animate import load_optimum

TIMES = "0.6,0.6,0.6,0.6,0.6"


def test_from_a_checkout_the_models_folder_is_the_top_level_one():
    assert MODELS_DIR == REPO / "models"
    assert {"paper_literal", "paper_calibrated"} <= set(PACKAGED_PRESETS)


@pytest.mark.parametrize("name", ["paper_literal", "paper_literal.yaml"])
def test_a_packaged_preset_by_name_from_any_directory(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert preset_path(name) == MODELS_DIR / "paper_literal.yaml"


def test_a_users_file_comes_before_a_packaged_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "paper_literal.yaml").write_text(PRESET.read_text())
    assert preset_path("paper_literal.yaml") == Path("paper_literal.yaml")
    assert preset_path(str(PRESET)) == PRESET


@pytest.mark.parametrize("arg", ["paper_lateral", "models/paper_literal.yaml", "./paper_literal"])
def test_neither_a_file_nor_a_packaged_name_is_one_line_naming_both(arg, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(DrakeCellError) as info:
        preset_path(arg)
    message = str(info.value)
    assert len(message.splitlines()) == 1
    assert arg in message and "paper_literal" in message and "paper_calibrated" in message


def test_evaluate_takes_a_packaged_preset_name(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["evaluate", "paper_literal", "--segment-times", TIMES, "--via-timing", "paper", "--json"]) == 0
    by_name = json.loads(capsys.readouterr().out)
    assert cli.main(["evaluate", str(PRESET), "--segment-times", TIMES, "--via-timing", "paper", "--json"]) == 0
    assert by_name == json.loads(capsys.readouterr().out)


def test_evaluate_with_an_unknown_preset_exits_2_with_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["evaluate", "paper_lateral", "--segment-times", TIMES, "--via-timing", "paper", "--json"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "paper_lateral" in err


def _optimum_json(preset: str, capsys) -> dict:
    """What `drake-cell optimize --json` prints for the robot alone at T = 3 s, from the working directory."""
    assert cli.main(["optimize", preset, "--robot-only", "--cycle-time", "3", "--json"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("preset", ["paper_literal", "mine.yaml"])
def test_an_optimum_json_names_its_preset_by_absolute_path(preset, tmp_path, monkeypatch, capsys):
    """The optimum's preset is the cell's data, its URDF by absolute path (the JSON then loads from anywhere)."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine.yaml").write_text(PRESET.read_text())
    shutil.copy(MODELS_DIR / URDF_NAME, tmp_path / URDF_NAME)  # the copy's relative URDF, beside it
    folder = MODELS_DIR if preset == "paper_literal" else tmp_path.resolve()
    written = _optimum_json(preset, capsys)
    assert written["status"] == "optimal", written["detail"]
    assert written["preset"]["urdf"] == str(folder / URDF_NAME)
    assert Path(written["preset"]["urdf"]).is_absolute()
    assert written["preset"] == Cell.from_yaml(preset).to_dict()  # the whole preset, as loaded


def test_load_optimum_from_another_directory_keeps_an_absolute_packaged_preset(tmp_path, monkeypatch, capsys):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    monkeypatch.chdir(tmp_path / "a")
    written = _optimum_json("paper_literal", capsys)
    (tmp_path / "a" / "optimum.json").write_text(json.dumps(written))
    monkeypatch.chdir(tmp_path / "b")
    cell, evaluation = load_optimum("../a/optimum.json")
    assert cell.config.urdf_path == MODELS_DIR / URDF_NAME
    assert cell.to_dict() == written["preset"]
    assert evaluation.energy_total_J == written["evaluation"]["energy_J"]["total"]

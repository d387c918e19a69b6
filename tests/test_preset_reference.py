"""docs/presets.md, the preset reference: it names every field of the preset's dataclasses by its dotted path,
and its example presets are the shipped ones."""

from __future__ import annotations

import dataclasses as dc
import re
import typing
from pathlib import Path

import pytest
import yaml

from drake_cell.cell.config import CellConfig, config_from_dict, config_to_dict, load_config
from drake_cell.cell.presets import MODELS_DIR

REFERENCE = Path(__file__).resolve().parents[1] / "docs" / "presets.md"


def preset_paths(schema: type = CellConfig, prefix: str = "") -> list[str]:
    """The dotted path of every field of a preset dataclass, recursively (``motors[i].joint`` for a field of
    a list's items), the containers included; internal fields, which no preset file holds, left out."""
    paths = []
    hints = typing.get_type_hints(schema)
    for f in dc.fields(schema):
        if f.metadata.get("internal"):
            continue
        path = f"{prefix}{f.name}"
        paths.append(path)
        kind = hints[f.name]
        if dc.is_dataclass(kind):
            paths += preset_paths(kind, f"{path}.")
        elif typing.get_origin(kind) is list:
            (item,) = typing.get_args(kind)
            if dc.is_dataclass(item):
                paths += preset_paths(item, f"{path}[i].")
    return paths


def test_the_walk_reaches_every_section():
    paths = preset_paths()
    assert {"payload_kg", "motors[i].peak_torque_Nm", "linear_unit.workpiece_offset_m", "numerics.rest_speed"} <= set(
        paths
    )
    assert "source_dir" not in paths and len(paths) == len(set(paths))


@pytest.mark.parametrize("path", preset_paths())
def test_the_reference_names_the_field(path):
    assert f"`{path}`" in REFERENCE.read_text(), f"docs/presets.md does not document `{path}`"


@pytest.mark.parametrize("name", ["paper_literal", "irb120_rail"])
def test_an_example_is_the_shipped_preset(name):
    """Each YAML example of the reference loads, and is the shipped preset it says it is, value for value."""
    examples = [yaml.safe_load(block) for block in re.findall(r"```yaml\n(.*?)```", REFERENCE.read_text(), re.S)]
    (example,) = [e for e in examples if e.get("name") == name]
    assert config_to_dict(config_from_dict(example, MODELS_DIR)) == config_to_dict(
        load_config(MODELS_DIR / f"{name}.yaml")
    )

"""The preset loader: the paper preset loads with the paper's numbers; each broken copy fails with a
one-line DrakeCellError naming the field."""

from __future__ import annotations

import pytest
from conftest import PRESET

from drake_cell.cell.config import load_config
from drake_cell.errors import DrakeCellError


def test_paper_preset_loads_with_table_values(cfg):
    assert cfg.name == "paper_literal"
    assert cfg.urdf_path.is_file()
    assert [m.joint for m in cfg.motors] == ["j1", "j2", "j3"]
    # paper Table 1
    assert [m.resistance_ohm for m in cfg.motors] == [3.0, 3.0, 3.5]
    assert [m.peak_torque_Nm for m in cfg.motors] == [2.5, 2.5, 1.5]
    assert [m.peak_power_W for m in cfg.motors] == [75.0, 75.0, 50.0]
    assert all(m.torque_constant_Nm_per_A == 0.6 and m.back_emf_Vs_per_rad == 0.6 for m in cfg.motors)
    assert all(m.viscous_friction_Nms_per_rad == 1e-3 and m.coulomb_friction_Nm == 2e-3 for m in cfg.motors)
    # paper Table 2, docs/design.md
    lu = cfg.linear_unit
    assert (lu.viscous_friction_Ns_per_m, lu.coulomb_friction_N) == (1e-3, 2e-2)
    assert (lu.back_emf_Vs_per_m, lu.force_constant_N_per_A, lu.stroke_m) == (3.1, 3.12, 0.8)
    # paper Table 3
    assert cfg.task.via_points_m == [
        [0.6, 0.2, 0.0], [0.6, 0.2, 0.2], [0.6, 0.2, 0.3], [-0.2, 0.4, 0.3], [-0.2, 0.4, 0.2], [-0.2, 0.4, 0.0],
    ]  # fmt: skip
    assert cfg.task.elbow_sign == 1.0 and cfg.gravity_m_per_s2 == 9.81 and cfg.payload_kg == 0.0


def test_a_copy_with_an_absolute_urdf_loads(write_preset):
    cfg = load_config(write_preset())
    assert cfg.urdf_path.is_file()


def _delete(path):
    def edit(raw):
        *head, last = path
        d = raw
        for k in head:
            d = d[k]
        del d[last]

    return edit


def _set(path, value):
    def edit(raw):
        *head, last = path
        d = raw
        for k in head:
            d = d[k]
        d[last] = value

    return edit


BROKEN = [
    ("missing", _delete(["linear_unit", "resistance_ohm"]), ["linear_unit.resistance_ohm", "missing"]),
    ("missing_top", _delete(["numerics"]), ["numerics", "missing"]),
    ("unknown_key", _set(["linear_unit", "colour"], "blue"), ["linear_unit", "colour"]),
    ("unknown_top", _set(["wheels"], 4), ["wheels"]),
    ("unknown_in_list", _set(["motors", 1, "brake"], 1.0), ["motors[1]", "brake"]),
    ("string_for_number", _set(["motors", 0, "resistance_ohm"], "three"), ["motors[0].resistance_ohm", "number"]),
    ("string_for_int", _set(["numerics", "quadrature_nodes_per_piece"], "16"),
     ["numerics.quadrature_nodes_per_piece"]),
    ("bool_for_number", _set(["motors", 0, "resistance_ohm"], True), ["motors[0].resistance_ohm", "number"]),
    ("nan", _set(["gravity_m_per_s2"], float("nan")), ["gravity_m_per_s2", "finite"]),
    ("negative_resistance", _set(["motors", 1, "resistance_ohm"], -1.0), ["motors[1].resistance_ohm", "-1"]),
    ("negative_lu_resistance", _set(["linear_unit", "resistance_ohm"], -3.0), ["linear_unit.resistance_ohm"]),
    ("negative_payload", _set(["payload_kg"], -0.5), ["payload_kg", "-0.5"]),
    ("zero_torque_constant", _set(["motors", 2, "torque_constant_Nm_per_A"], 0.0),
     ["motors[2].torque_constant_Nm_per_A"]),
    ("zero_force_constant", _set(["linear_unit", "force_constant_N_per_A"], 0.0),
     ["linear_unit.force_constant_N_per_A"]),
    ("one_via_point", _set(["task", "via_points_m"], [[0.6, 0.2, 0.0]]), ["task.via_points_m", "2"]),
    ("two_coordinates", _set(["task", "via_points_m"], [[0.6, 0.2], [0.6, 0.2, 0.1]]), ["task.via_points_m[0]"]),
    ("bad_elbow", _set(["task", "elbow_sign"], 0.5), ["task.elbow_sign"]),
    ("two_motors", lambda raw: raw["motors"].pop(), ["motors"]),
    ("one_node", _set(["numerics", "quadrature_nodes_per_piece"], 1), ["numerics.quadrature_nodes_per_piece"]),
    ("a_billion_nodes", _set(["numerics", "quadrature_nodes_per_piece"], 10**9),
     ["numerics.quadrature_nodes_per_piece", "2 to 64"]),
    ("65_solver_nodes", _set(["numerics", "solver_nodes_per_segment"], 65),
     ["numerics.solver_nodes_per_segment", "2 to 64"]),
    ("float_nodes", _set(["numerics", "solver_nodes_per_segment"], 1e30), ["numerics.solver_nodes_per_segment"]),
    ("tiny_min_segment", _set(["numerics", "min_segment_time_s"], 1e-300), ["numerics.min_segment_time_s"]),
    ("no_urdf", _set(["urdf"], "/nonexistent/robot.urdf"), ["urdf", "/nonexistent/robot.urdf"]),
]  # fmt: skip


@pytest.mark.parametrize("edit, words", [pytest.param(e, w, id=i) for i, e, w in BROKEN])
def test_broken_preset_fails_naming_the_field(write_preset, edit, words):
    path = write_preset(edit)
    with pytest.raises(DrakeCellError) as info:
        load_config(path)
    msg = str(info.value)
    print(msg)
    assert msg and "\n" not in msg, "the message must be one line"
    for w in words:
        assert w in msg


def test_missing_file_and_bad_yaml(tmp_path):
    with pytest.raises(DrakeCellError, match="no such preset file") as info:
        load_config(tmp_path / "nope.yaml")
    assert "\n" not in str(info.value)
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n  motors: {\n")
    with pytest.raises(DrakeCellError) as info:
        load_config(bad)
    assert "\n" not in str(info.value) and "bad.yaml" in str(info.value)


def test_relative_urdf_is_relative_to_the_yaml(tmp_path):
    """The preset's `urdf:` is resolved beside the YAML file, not the working directory."""
    (tmp_path / "copy.yaml").write_text(PRESET.read_text())
    with pytest.raises(DrakeCellError, match="urdf"):
        load_config(tmp_path / "copy.yaml")  # no URDF beside the copy


def test_integer_for_a_float_is_accepted(write_preset):
    """`resistance_ohm: 3` is a number: it loads as 3.0."""
    cfg = load_config(write_preset(_set(["motors", 0, "resistance_ohm"], 3)))
    assert cfg.motors[0].resistance_ohm == 3.0 and isinstance(cfg.motors[0].resistance_ohm, float)


@pytest.mark.parametrize(
    "text, message",
    [
        ("a: &x [1, 2]\nb: *x\n", "line 1: a YAML anchor or alias (&, *); write the value out"),
        ("payload_kg: 1.0\npayload_kg: 2.0\n", "line 2: the key 'payload_kg' twice in one mapping"),
        ("task:\n  elbow_sign: 1\n  elbow_sign: -1\n", "line 3: the key 'elbow_sign' twice in one mapping"),
        ("x: [{a: 1}, {a: 2}]\n", "unknown key 'x'"),  # the same key in two mappings is no repeat
    ],
)
def test_a_preset_file_is_plain_yaml(tmp_path, text, message):
    """Aliases expand (a 700-byte "billion laughs" ran to gigabytes) and a repeated key silently takes the last
    value: both are refused, with the line, before the preset is read."""
    path = tmp_path / "p.yaml"
    path.write_text(text)
    with pytest.raises(DrakeCellError) as e:
        load_config(path)
    assert message in str(e.value) and "\n" not in str(e.value), str(e.value)


def test_a_billion_laughs_is_refused_at_once(tmp_path):
    lines = ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    lines += [
        f"{k}: &{k} [*{p},*{p},*{p},*{p},*{p},*{p},*{p},*{p},*{p}]" for p, k in zip("abcdefgh", "bcdefghi", strict=True)
    ]
    path = tmp_path / "bomb.yaml"
    path.write_text("\n".join(["unknown_key:", *("  " + line for line in lines)]) + "\n")
    with pytest.raises(DrakeCellError, match="line 2: a YAML anchor or alias"):
        load_config(path)


def test_a_huge_preset_file_is_refused_before_it_is_read(tmp_path):
    path = tmp_path / "huge.yaml"
    path.write_text("# padding\n" * 200_000)
    with pytest.raises(DrakeCellError, match="MB, expected a preset of at most 1 MB"):
        load_config(path)


@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_no_number_of_a_preset_is_nan_or_infinite(cell, value):
    with pytest.raises(DrakeCellError, match="task.tool_rpy\\[0\\]: expected a finite number"):
        cell.with_changes({"task.tool_rpy": [value, 0.0, 0.0]})
    with pytest.raises(DrakeCellError, match="robot.ik_seed\\[1\\]: expected a finite number"):
        cell.with_changes({"robot.ik_seed": [0.0, value, 0.0]})

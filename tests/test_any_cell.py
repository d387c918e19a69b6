"""Any cell from its URDF: placements honoured (base, rail, workpiece frame, joint axes and origins, tool offset),
names from the preset only, structure checked at load. Each check against an independent computation: the plant's
own forward kinematics, or the paper preset with its via-points moved by hand."""

from __future__ import annotations

import copy
import math
import xml.etree.ElementTree as ET
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from drake_cell import Case, Cell, DrakeCellError, Timing, evaluate, optimize
from drake_cell.cell.case_model import CaseModel
from drake_cell.cli import main

REPO = Path(__file__).resolve().parents[1]
URDF = REPO / "models" / "scara_cell.urdf"
TIMING = Timing((0.4, 0.16, 1.84, 0.18, 0.41), 1.0)  # within reach with the synchronized via timing
CASES = [
    Case(via_timing="paper"),
    Case(drives="per-drive", via_timing="paper"),
    Case(robot_only=True, via_timing="paper"),
    Case(via_timing="synchronized"),
    Case(drives="per-drive", via_timing="synchronized"),
]


def cell_with(raw_preset: dict, tmp_path: Path, edit_urdf: Callable | None = None, edit_preset: Callable | None = None):
    """The paper's cell with its URDF edited by edit_urdf(root) and its preset by edit_preset(data)."""
    root = ET.parse(URDF).getroot()
    if edit_urdf is not None:
        edit_urdf(root)
    path = tmp_path / f"cell_{len(list(tmp_path.glob('*.urdf')))}.urdf"
    ET.register_namespace("drake", "http://drake.mit.edu")
    path.write_text(ET.tostring(root, encoding="unicode"))
    data = copy.deepcopy(raw_preset)
    data["urdf"] = str(path)
    if edit_preset is not None:
        edit_preset(data)
    return Cell.from_dict(data)


def joint(root, name: str):
    return next(j for j in root.iter("joint") if j.get("name") == name)


def set_origin(element, X: RigidTransform) -> None:
    origin = element.find("origin")
    if origin is None:
        origin = ET.SubElement(element, "origin")
    origin.set("xyz", " ".join(repr(float(v)) for v in X.translation()))
    origin.set("rpy", " ".join(repr(float(v)) for v in RollPitchYaw(X.rotation()).vector()))


def origin_of(element) -> RigidTransform:
    origin = element.find("origin")
    xyz = [float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()]
    rpy = [float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()]
    return RigidTransform(RollPitchYaw(rpy), xyz)


def energies(cell: Cell) -> np.ndarray:
    return np.array([evaluate(cell, case, TIMING).energy_total_J for case in CASES])


@pytest.fixture(scope="module")
def paper_energies(cell) -> np.ndarray:
    return energies(cell)


def test_moving_the_whole_cell_changes_no_energy(raw_preset, tmp_path, paper_energies):
    """The robot's base and the rail moved together by a turn about z and a translation."""
    X = RigidTransform(RotationMatrix.MakeZRotation(0.4), [0.3, -0.2, 0.15])

    def move(root):
        for j in root.findall("joint"):
            if j.find("parent").get("link") == "world":
                set_origin(j, X @ origin_of(j))

    moved = cell_with(raw_preset, tmp_path, move)
    np.testing.assert_allclose(moved.X_WB.translation(), [0.3, -0.2, 0.15], atol=1e-15)
    np.testing.assert_allclose(energies(moved), paper_energies, rtol=1e-9)


def test_renaming_every_joint_and_link_changes_nothing(raw_preset, tmp_path, paper_energies):
    def rename(root):
        for tag in ("link", "joint"):
            for e in root.findall(tag):
                if e.get("name") and e.get("name") != "world":
                    e.set("name", f"my_{e.get('name')}")
        for tag in ("parent", "child"):
            for e in root.iter(tag):
                if e.get("link") != "world":
                    e.set("link", f"my_{e.get('link')}")
        for t in root.iter("transmission"):
            t.find("joint").set("name", f"my_{t.find('joint').get('name')}")

    def rename_preset(data):
        for entry in (*data["motors"], *data["joint_limits"], data["linear_unit"]):
            entry["joint"] = f"my_{entry['joint']}"
        data["robot"]["tool_frame"] = f"my_{data['robot']['tool_frame']}"
        data["linear_unit"]["workpiece_frame"] = f"my_{data['linear_unit']['workpiece_frame']}"

    renamed = cell_with(raw_preset, tmp_path, rename, rename_preset)
    assert renamed.joint_names == ("my_j1", "my_j2", "my_j3")
    np.testing.assert_array_equal(energies(renamed), paper_energies)


@pytest.mark.parametrize("d", [(0.05, -0.04, 0.0), (-0.03, 0.02, 0.01)])
def test_moving_the_workpiece_frame_is_moving_the_via_points(raw_preset, tmp_path, d):
    """The table's frame offset by d from the robot base gives the paper preset with its via-points shifted by d."""
    offset = cell_with(raw_preset, tmp_path, lambda root: set_origin(joint(root, "j4"), RigidTransform(list(d))))

    def shift(data):
        data["task"]["via_points_m"] = [list(np.add(p, d)) for p in data["task"]["via_points_m"]]

    shifted = cell_with(raw_preset, tmp_path, edit_preset=shift)
    np.testing.assert_allclose(energies(offset), energies(shifted), rtol=1e-9)

    def offset_in_preset(data):  # the preset's own knob for the same placement
        data["linear_unit"]["workpiece_offset_m"] = list(d)

    np.testing.assert_allclose(
        energies(cell_with(raw_preset, tmp_path, edit_preset=offset_in_preset)), energies(shifted), rtol=1e-9
    )
    assert not np.allclose(energies(offset), energies(cell_with(raw_preset, tmp_path)), rtol=1e-6)  # it matters


def flange_and_flipped_quill(root):
    """The quill's axis 0 0 -1 (its joint turned), j3's origin 0.2 m up, a tool flange offset from link3."""
    j3 = joint(root, "j3")
    j3.find("axis").set("xyz", "0 0 -1")
    set_origin(j3, RigidTransform([0.35, 0.0, 0.2]))
    for limit in j3.iter("limit"):
        limit.set("lower", "-0.25")
        limit.set("upper", "0.3")
    ET.SubElement(root, "link", name="flange")
    weld = ET.SubElement(root, "joint", name="flange_weld", type="fixed")
    ET.SubElement(weld, "parent", link="link3")
    ET.SubElement(weld, "child", link="flange")
    ET.SubElement(weld, "origin", xyz="0.02 -0.01 -0.05")


def mounted_base(root):
    """The robot's base on a pedestal away from the world origin, turned about z."""
    set_origin(joint(root, "base_weld"), RigidTransform(RotationMatrix.MakeZRotation(-0.3), [0.05, 0.08, 0.0]))


@pytest.mark.parametrize("edit", [flange_and_flipped_quill, mounted_base])
def test_analytic_ik_puts_the_tool_frame_on_the_point_in_the_plants_kinematics(raw_preset, tmp_path, rng, edit):
    def tool(data):
        if edit is flange_and_flipped_quill:
            data["robot"]["tool_frame"] = "flange"

    cell = cell_with(raw_preset, tmp_path, edit, tool)
    k = cell.kinematics
    L1, L2 = k.link_lengths
    r = rng.uniform(abs(L1 - L2) + 1e-3, L1 + L2 - 1e-3, 100)
    phi = rng.uniform(-np.pi, np.pi, 100)
    p_S = np.stack([r * np.cos(phi), r * np.sin(phi), rng.uniform(-0.05, 0.25, 100)], -1)
    p_W = k.p_WO + p_S @ k.R_WS.T
    q = k.inverse(p_W, 1.0)
    np.testing.assert_allclose(cell.tool_positions(q), p_W, atol=1e-12)
    solution = optimize(cell, Case(robot_only=True, via_timing="paper"), cycle_time=3.0)
    assert solution.success, solution.detail
    t = solution.timing.via_times_s.tolist()
    p = cell.tool_positions(solution.robot_trajectory.vector_values(t).T)
    np.testing.assert_allclose(cell.in_workpiece_frame(p, np.zeros(len(t))), cell.config.task.via_points_m, atol=1e-9)


@pytest.mark.parametrize("preset", ["paper_literal", "paper_calibrated", "scara_layout", "irb120_rail"])
@pytest.mark.parametrize("drives", ["regenerative", "per-drive"])
def test_every_shipped_cell_passes_every_via_point_at_its_synchronized_optimum(preset, drives):
    cell = Cell.from_yaml(preset)
    case = Case(via_timing="synchronized", drives=drives)
    solution = optimize(cell, case, cycle_time_range=(2.0, 7.0))
    assert solution.success, solution.detail
    model = CaseModel.build(cell, case)
    t = solution.timing.via_times_s.tolist()
    q4 = model.plan.table_positions(model.vector(solution.timing))[0]
    np.testing.assert_allclose(solution.table_trajectory.vector_values(t)[0], q4, atol=1e-12)
    p_W = cell.tool_positions(solution.robot_trajectory.vector_values(t).T)  # the plant's forward kinematics
    np.testing.assert_allclose(cell.in_workpiece_frame(p_W, q4), cell.config.task.via_points_m, atol=1e-9)


def test_the_layout_cell_runs_from_the_command_line(tmp_path, capsys):
    assert main(["optimize", "scara_layout", "--cycle-time", "3"]) == 0
    assert (
        main(["sweep", "scara_layout", "--from", "3", "--to", "2.8", "--step", "0.1", "-o", str(tmp_path / "s.csv")])
        == 0
    )
    out = capsys.readouterr().out
    assert "optimal" in out and "3 cycle times" in out


def _set(element_path: tuple, attribute: str, value: str):
    def edit(root):
        kind, name, child = element_path
        element = next(e for e in root.iter(kind) if e.get("name") == name)
        target = (
            element
            if child is None
            else element.find(child)
            if child != "inertia"
            else element.find("inertial/inertia")
        )
        target.set(attribute, value)

    return edit


def _rename_motor(i: int, name: str):
    def edit(data):
        data["motors"][i]["joint"] = data["joint_limits"][i]["joint"] = name

    return edit


def _preset(path: tuple, value):
    def edit(data):
        node = data
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value

    return edit


@pytest.mark.parametrize(
    "edit_urdf, edit_preset, message",
    [
        (
            None,
            _preset(("linear_unit", "joint"), "j1"),
            "linear_unit.joint: joint 'j1' is revolute, expected prismatic",
        ),
        (None, _preset(("linear_unit", "joint"), "j3"), "linear_unit.joint: joint 'j3' is also a robot drive"),
        (None, _rename_motor(1, "J2"), "motors[1].joint: no joint named 'J2' in the URDF (its joints: base_weld, j1"),
        (None, _rename_motor(1, "j2 "), "motors[1].joint: no joint named 'j2 '"),
        (None, _preset(("motors", 1, "joint"), "J2"), "motors[1].joint: no joint named 'J2' in the URDF"),
        (None, _preset(("joint_limits", 1, "joint"), "J2"), "joint_limits[1].joint: no joint named 'J2' in the URDF"),
        (None, _preset(("joint_limits", 1, "joint"), "j1"), "joint_limits[1].joint: 'j1' is not motors[1].joint 'j2'"),
        (None, _preset(("robot", "tool_frame"), "link_3"), "robot.tool_frame: no link or frame named 'link_3'"),
        (None, _preset(("robot", "tool_frame"), "link2"), "robot.tool_frame: 'link2' is on 'link2', expected the"),
        (None, _preset(("linear_unit", "workpiece_frame"), "link1"), "linear_unit.workpiece_frame: 'link1' is on"),
        (None, _preset(("linear_unit", "stroke_m"), 1.5), "linear_unit.stroke_m: the table's travel 0 .. 1.5 m"),
        (_set(("joint", "j2", "axis"), "xyz", "0 0 0"), None, "Joint 'j2' axis is zero"),
        (_set(("link", "link1", "inertia"), "ixx", "5"), None, "link 'link1': its inertia (ixx, iyy, izz, ixy, ixz"),
        (_set(("link", "link2", "inertial/mass"), "value", "nan"), None, "expected finite numbers"),
        (
            _set(("link", "link2", "inertial/origin"), "xyz", "0.175 1e300 0"),  # found by `make fuzz`: a traceback
            None,
            "link 'link2': its inertia about its frame is not finite (centre of mass at (0.175, 1e+300, 0) m)",
        ),
        (
            _set(("link", "link2", "inertial/mass"), "value", "-3"),
            None,
            "link 'link2': expected a mass >= 0, got -3 kg",
        ),
        (
            _set(("link", "link2", "inertial/mass"), "value", "0"),
            None,
            "link 'link2': expected a positive mass with its non-zero",
        ),
        (_set(("joint", "j3", "limit"), "lower", "0.5"), None, "joint 'j3': its lower limit 0.5 is above"),
        (_set(("joint", "j1", "limit"), "upper", "inf"), None, "expected finite numbers"),
        (
            _set(("joint", "j1", None), "type", "prismatic"),
            None,
            "via-point 1 at [0.6, 0.2, 0.0] m is out of the robot",
        ),
        (
            _set(("link", "link1", "inertial/mass"), "value", "text"),
            None,
            "Expected single value for attribute 'value'",
        ),
    ],
)
def test_a_urdf_that_does_not_fit_its_roles_is_one_line(raw_preset, tmp_path, edit_urdf, edit_preset, message):
    with pytest.raises(DrakeCellError) as e:
        CaseModel.build(cell_with(raw_preset, tmp_path, edit_urdf, edit_preset), Case(via_timing="paper"))
    text = str(e.value)
    print(text)
    assert "\n" not in text and message in text


@pytest.mark.parametrize(
    "attribute, value, message",
    [
        ("gear_ratio", "-30", "positive drake:gear_ratio"),
        ("gear_ratio", "0", "positive drake:gear_ratio"),
        ("rotor_inertia", "-1e-4", "drake:rotor_inertia >= 0"),
    ],
)
def test_impossible_drives_are_rejected(raw_preset, tmp_path, attribute, value, message):
    def edit(root):
        actuator = next(a for a in root.iter("actuator") if a.get("name") == "j2_motor")
        actuator.find(f"{{http://drake.mit.edu}}{attribute}").set("value", value)

    with pytest.raises(DrakeCellError, match=message):
        cell_with(raw_preset, tmp_path, edit)


def test_a_via_point_above_the_quills_stroke_is_rejected(cell):
    with pytest.raises(DrakeCellError, match=r"task.via_points_m\[2\]: its height needs j3 = 0.5 m"):
        cell.with_changes({"task.via_points_m[2]": [0.6, 0.2, 0.5]})


def test_paper_timing_split_and_base_frame_via_points(cell, tmp_path):
    """Which via-points the paper timing reaches with the table at its start is the preset's; a via-point in the
    robot base frame stays put while the table moves."""
    home = [0.4, -0.3, 0.3]
    changed = cell.with_changes(
        {
            "task.via_points_m": [*cell.config.task.via_points_m, home],
            "task.via_point_frames": ["workpiece"] * 6 + ["robot_base"],
            "task.via_points_at_table_start": 4,
        }
    )
    model = CaseModel.build(changed, Case(via_timing="paper"))
    x = model.vector(Timing((0.5,) * 6))
    q4, _ = model.plan.table_positions(x)
    np.testing.assert_array_equal(q4, [0.0, 0.0, 0.0, 0.0, 0.8, 0.8, 0.8])
    p_W, _ = model.plan.world_positions(x)
    np.testing.assert_allclose(p_W[-1], home, atol=1e-15)  # the base frame is the world here; the table moved
    np.testing.assert_allclose(p_W[4], np.add(cell.config.task.via_points_m[4], [0.8, 0.0, 0.0]), atol=1e-15)
    np.testing.assert_allclose(p_W[3], cell.config.task.via_points_m[3], atol=1e-15)
    assert math.isfinite(evaluate(changed, Case(via_timing="paper"), Timing((0.5,) * 6)).energy_total_J)

"""The user's task by default: the via-points reached (the synchronized via timing, every miss reported), the
tool's orientation in the workpiece frame, and the IK within the joint limits on a branch it names."""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yaml
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from drake_cell import Case, Cell, DrakeCellError, Solution, Timing, cli, evaluate, optimize
from drake_cell.cell.case_model import CaseModel
from drake_cell.cell.presets import MODELS_DIR
from drake_cell.cli import build_parser, format_solution
from drake_cell.errors import PresetError, TaskError
from drake_cell.optimization.solve import initial_guesses, task_cycle_time_range
from drake_cell.optimization.timing_program import TimingProblem

SIX_AXIS_TIMING = Timing((0.7, 0.5, 2.0, 0.6, 0.7), 1.5)  # s: irb120_rail's task within every limit


def test_the_default_via_timing_does_the_task():
    """Case(), the CLI and the API default to the synchronized via timing; the paper's stays available by name."""
    assert Case().via_timing == "synchronized"
    args = build_parser().parse_args(["optimize", "paper_literal", "--cycle-time", "3"])
    assert args.via_timing == "synchronized"
    paper = build_parser().parse_args(["optimize", "x", "--cycle-time", "3", "--via-timing", "paper"])
    assert paper.via_timing == "paper"


def test_every_optimum_reports_its_via_point_misses_and_says_a_large_one_in_words():
    """The synchronized optimum passes every via-point (in the workpiece frame, by the plant's forward kinematics);
    the paper's via timing misses them by the table's offset, which the text output says."""
    cell = Cell.from_yaml("paper_literal")
    synchronized = optimize(cell, Case(), cycle_time=3.0)
    paper = optimize(cell, Case(via_timing="paper"), cycle_time=3.0)
    assert synchronized.success and paper.success
    assert synchronized.evaluation.max_via_point_miss_m < 1e-9
    print(f"paper's via timing: largest miss {1e3 * paper.evaluation.max_via_point_miss_m:.1f} mm")
    assert paper.evaluation.max_via_point_miss_m > 0.05
    assert "does not reach via-point(s)" in format_solution(paper)
    assert "does not reach" not in format_solution(synchronized)
    assert f"IK branch {synchronized.branch}" in format_solution(synchronized)


def test_optimize_takes_the_least_energy_of_the_branches_and_names_it():
    """The SCARA's two elbows, each within the joint limits: optimize's answer is the least energy of the two
    solved alone, on the branch it names."""
    cell = Cell.from_yaml("paper_literal")
    each = {b: optimize(cell, Case(), cycle_time=3.0, branch=b) for b in ("elbow+", "elbow-")}
    best = optimize(cell, Case(), cycle_time=3.0)
    print({b: round(s.energy_total_J, 4) for b, s in each.items()}, best.branch)
    assert all(s.success for s in each.values())
    assert best.energy_total_J == min(s.energy_total_J for s in each.values())
    assert best.branch == min(each, key=lambda b: each[b].energy_total_J)
    assert np.sign(best.evaluation.branch.q[:, 1]).tolist() == [1.0 if best.branch == "elbow+" else -1.0] * 6


def test_an_unknown_branch_names_the_branches_there_are():
    with pytest.raises(DrakeCellError, match=r"branch 'B1': expected one of elbow\+, elbow-"):
        optimize(Cell.from_yaml("paper_literal"), Case(), cycle_time=3.0, branch="B1")


def test_a_via_point_no_branch_reaches_within_the_limits_is_one_line_naming_it():
    """0.12 m from the SCARA's axis the elbow must bend 2.97 rad, beyond j2's +-2.9 on either side."""
    cell = Cell.from_yaml("paper_literal").with_changes({"task.via_points_m[2]": [0.12, 0.0, 0.3]})
    with pytest.raises(TaskError, match=r"^via-point 3: j2 at 2\.97\d*, beyond its URDF limits -2\.9 \.\. 2\.9"):
        optimize(cell, Case(robot_only=True), cycle_time=3.0)


def test_the_ik_seed_is_checked_against_the_joint_limits():
    with pytest.raises(PresetError, match=r"robot\.ik_seed\[3\]: 3\.5 is beyond joint_4's URDF limits"):
        Cell.from_yaml("irb120_rail").with_changes({"robot.ik_seed": [0.0, 0.3, 0.3, 3.5, 1.0, 0.0]})


def test_the_six_axis_optimum_does_not_depend_on_the_ik_seed():
    """irb120_rail with its shipped seed and with none (robot.ik_seed: []): the same branch and optimum, every
    via-point within the joint limits (the seedless IK once put joint_4 at -3.1416 against +-2.79)."""
    shipped = Cell.from_yaml("irb120_rail")
    seedless = shipped.with_changes({"robot.ik_seed": []})
    a, b = (optimize(c, Case(), cycle_time=4.5) for c in (shipped, seedless))
    assert a.success and b.success, (a.detail, b.detail)
    assert b.energy_total_J == pytest.approx(a.energy_total_J, rel=1e-9)
    np.testing.assert_allclose(b.evaluation.branch.q, a.evaluation.branch.q, atol=1e-9)
    lower, upper = shipped.position_limits
    assert np.all(a.evaluation.branch.q >= lower) and np.all(a.evaluation.branch.q <= upper)


def test_the_ik_follows_its_branch_whatever_was_solved_before():
    """A timing evaluated in a fresh model and after a free-cycle-time solve on the same cell: the same energy
    (the 6-axis IK once started from whatever the process solved last)."""
    cell = Cell.from_yaml("irb120_rail")
    before = evaluate(cell, Case(), SIX_AXIS_TIMING)
    optimize(cell, Case(), cycle_time_range=(2.0, 7.0))
    after = evaluate(cell, Case(), SIX_AXIS_TIMING)
    assert after.energy_total_J == pytest.approx(before.energy_total_J, rel=1e-12)


def _turned_cell(tmp_path, tool_rpy: list[float], X: RigidTransform) -> Cell:
    """irb120_rail with every joint on the world moved by X (the whole cell moved and turned) and the tool's
    orientation ``tool_rpy`` (in the workpiece frame)."""
    ET.register_namespace("drake", "http://drake.mit.edu")  # the actuators' drake:gear_ratio, written back as such
    root = ET.parse(MODELS_DIR / "irb120_rail.urdf").getroot()
    for joint in root.iter("joint"):
        parent = joint.find("parent")
        if parent is None or parent.get("link") != "world":
            continue
        origin = joint.find("origin")
        if origin is None:
            origin = ET.SubElement(joint, "origin")
        xyz = [float(v) for v in origin.get("xyz", "0 0 0").split()]
        rpy = [float(v) for v in origin.get("rpy", "0 0 0").split()]
        X_new = X @ RigidTransform(RollPitchYaw(rpy), xyz)
        origin.set("xyz", " ".join(repr(float(v)) for v in X_new.translation()))
        origin.set("rpy", " ".join(repr(float(v)) for v in RollPitchYaw(X_new.rotation()).vector()))
    urdf = tmp_path / "turned.urdf"
    ET.ElementTree(root).write(urdf)
    data = yaml.safe_load((MODELS_DIR / "irb120_rail.yaml").read_text())
    data["urdf"] = str(urdf)
    data["task"]["tool_rpy"] = tool_rpy
    return Cell.from_dict(data)


def test_a_tilted_tool_turns_with_the_whole_cell(tmp_path):
    """The whole cell moved and turned about the vertical (gravity unchanged): the same energy and peaks at a
    timing, with a tilted tool given in the workpiece frame: its orientation in the world turns with the cell."""
    tilted = [np.pi, 0.25, 0.4]
    home = _turned_cell(tmp_path, tilted, RigidTransform())
    turned = _turned_cell(tmp_path, tilted, RigidTransform(RotationMatrix.MakeZRotation(0.7), [0.3, -0.2, 0.1]))
    a, b = (evaluate(c, Case(), SIX_AXIS_TIMING) for c in (home, turned))
    print(f"home {a.energy_total_J:.9f} J, turned {b.energy_total_J:.9f} J")
    assert b.energy_total_J == pytest.approx(a.energy_total_J, rel=1e-9)
    np.testing.assert_allclose(b.peaks.stacked(), a.peaks.stacked(), rtol=1e-7, atol=1e-12)
    assert max(a.via_point_miss_m.max(), b.via_point_miss_m.max()) < 1e-9
    R_WTool = CaseModel.build(turned, Case()).plan.kinematics.R_WTool
    expected = RotationMatrix.MakeZRotation(0.7) @ RotationMatrix(RollPitchYaw(tilted))
    np.testing.assert_allclose(R_WTool.matrix(), expected.matrix(), atol=1e-12)


def test_a_free_cycle_time_at_the_end_of_its_range_is_flagged():
    """paper_literal's synchronized optimum lies below 3.5 s: searched in [3.5, 7] s it ends at 3.5 s, flagged
    at the lower bound in the solution, its JSON and its text; a forged flag is refused."""
    cell = Cell.from_yaml("paper_literal")
    low = optimize(cell, Case(), cycle_time_range=(3.5, 7.0))
    free = optimize(cell, Case(), cycle_time_range=(2.0, 7.0))
    assert low.success and free.success
    print(f"T* in [2, 7] s: {free.timing.cycle_time_s:.4f} s; in [3.5, 7] s: {low.timing.cycle_time_s:.6f} s")
    assert free.timing.cycle_time_s < 3.5 and free.at_bound is None
    assert low.at_bound == "lower" and low.cycle_time_range_s == (3.5, 7.0)
    assert "at its lower bound" in format_solution(low) and "(widen --t-min)" in format_solution(low)
    data = low.to_json()
    assert data["at_bound"] == "lower" and data["cycle_time_range_s"] == [3.5, 7.0]
    assert Solution.from_json(data).to_json() == data
    with pytest.raises(DrakeCellError, match=r"solution.at_bound: None is not where its cycle time lies"):
        Solution.from_json({**data, "at_bound": None})
    assert optimize(cell, Case(), cycle_time=3.0).at_bound is None


@pytest.mark.parametrize(
    "preset, changes, message",
    [
        ("paper_literal", {"task.tool_rpy": [1.0, 2.0, 3.0]}, "task.tool_rpy: a SCARA-type chain's tool keeps its"),
        ("paper_literal", {"robot.ik_seed": [0.1, 0.2, 0.0]}, "robot.ik_seed: a SCARA-type chain's IK is analytic"),
        ("irb120_rail", {"task.elbow_sign": -1.0}, "task.elbow_sign: the elbow of a SCARA-type chain's analytic IK"),
        ("irb120_rail", {"task.tool_rpy": []}, "task.tool_rpy: a 6-joint arm's IK needs the tool's orientation"),
        ("paper_literal", {"motors[0].joint": "j1x"}, "motors[0].joint: no joint named 'j1x' in the URDF"),
    ],
)
def test_a_field_that_does_not_apply_is_an_error_naming_it(preset, changes, message):
    with pytest.raises(PresetError) as info:
        Cell.from_yaml(preset).with_changes(changes)
    assert str(info.value).startswith(message) and "\n" not in str(info.value)


def test_the_fields_of_one_kind_of_arm_may_be_left_out(tmp_path):
    """A SCARA's preset without robot.ik_seed and task.tool_rpy, a 6-axis arm's without task.elbow_sign: the
    same cells (the shipped irb120_rail.yaml has no elbow_sign)."""
    data = yaml.safe_load((MODELS_DIR / "paper_literal.yaml").read_text())
    del data["robot"]["ik_seed"], data["task"]["tool_rpy"]
    data["urdf"] = str(MODELS_DIR / data["urdf"])
    assert Cell.from_dict(data).to_dict() == Cell.from_yaml("paper_literal").to_dict()
    assert "elbow_sign" not in yaml.safe_load((MODELS_DIR / "irb120_rail.yaml").read_text())["task"]
    assert Cell.from_yaml("irb120_rail").config.task.elbow_sign == 1.0


def test_the_free_cycle_times_default_range_is_the_tasks_own(capsys):
    """The chord-length timing scaled to T_f keeps every limit, and 1/1.05 of T_f (the scan's step) does not;
    the range is (T_f / 2, 8 T_f), and `optimize --free-cycle-time` without bounds searches it."""
    cell, case = Cell.from_yaml("paper_literal"), Case()
    lo, hi = task_cycle_time_range(cell, case)
    T_f = 2 * lo
    assert hi == pytest.approx(8 * T_f)
    model = CaseModel.build(cell, case)
    feasible = [
        TimingProblem(model, cycle_time=T).check.violation(initial_guesses(model, T)["chord"])[0] <= 1e-6
        for T in (T_f, T_f / 1.05)
    ]
    assert feasible == [True, False]
    assert cli.main(["optimize", "paper_literal", "--free-cycle-time", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["cycle_time_range_s"] == [lo, hi]


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"name": ""}, "name: expected a cell name of 1 to 200 printable characters, got ''"),
        ({"name": "cell\nsecond line"}, "name: expected a cell name of 1 to 200 printable characters"),
        ({"link_mass_distribution.com_shift_fraction": 100.0}, "com_shift_fraction: expected a value from -1 to 1"),
    ],
)
def test_a_name_or_a_mass_distribution_out_of_its_bounds_is_one_line(changes, message):
    with pytest.raises(PresetError, match=re.escape(message)):
        Cell.from_yaml("paper_literal").with_changes(changes)

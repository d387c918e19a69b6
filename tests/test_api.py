"""The public Python API: the nouns exported, every way of building a cell validated, the Solution a frozen
result whose JSON round-trips exactly, its trajectories the motion that was evaluated, the quickstart example."""

from __future__ import annotations

import dataclasses as dc
import json
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import drake_cell
from drake_cell import Case, Cell, DrakeCellError, Solution, Status, Timing, evaluate, optimize, sweep
from drake_cell.cell.case_model import CaseModel

REPO = Path(__file__).resolve().parents[1]


def test_package_exports_its_nouns_and_a_version():
    for name in ("Cell", "Case", "Timing", "Solution", "Status", "optimize", "sweep", "evaluate", "DrakeCellError"):
        assert name in drake_cell.__all__ and hasattr(drake_cell, name)
    assert isinstance(drake_cell.__version__, str) and drake_cell.__version__[0].isdigit()
    assert issubclass(DrakeCellError, ValueError)


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"payload_kg": -5.0}, "payload_kg: expected a value >= 0, got -5.0"),
        ({"task.elbow_sign": 0.3}, "task.elbow_sign: expected +1 or -1 (the elbow's branch), got 0.3"),
        ({"motors[1].torque_constant_Nm_per_A": 0.0}, "motors[1].torque_constant_Nm_per_A: expected a positive value"),
        ({"linear_unit.stroke_m": "long"}, "linear_unit.stroke_m: expected a number, got 'long'"),
        ({"no_such_field": 1.0}, "no_such_field: no field 'no_such_field'"),
    ],
)
def test_every_way_of_building_a_cell_gives_the_same_one_line_error(cell, raw_preset, write_preset, changes, message):
    with pytest.raises(DrakeCellError, match=None) as changed:
        cell.with_changes(changes)
    assert str(changed.value).startswith(message) and "\n" not in str(changed.value)
    if "no_such" in message:
        return
    ((path, value),) = changes.items()
    data = json.loads(json.dumps(raw_preset))
    node, *rest = path.replace("[", ".").replace("]", "").split(".")
    target = data
    keys = [node, *rest]
    for k in keys[:-1]:
        target = target[int(k)] if k.isdigit() else target[k]
    target[int(keys[-1]) if keys[-1].isdigit() else keys[-1]] = value
    with pytest.raises(DrakeCellError) as from_dict:
        Cell.from_dict(data)
    preset = write_preset(lambda raw: raw.update(data))
    with pytest.raises(DrakeCellError) as from_file:
        Cell.from_yaml(preset)
    assert str(from_dict.value) == str(from_file.value) == str(changed.value)


def test_a_config_changed_in_code_is_validated_and_the_cell_keeps_its_own_copy(cell):
    cfg = cell.config
    cfg.payload_kg = -1.0
    with pytest.raises(DrakeCellError, match="payload_kg"):
        Cell(cfg)
    assert cell.config.payload_kg == 0.0  # changing the copy changed nothing
    heavier = cell.with_changes(payload_kg=1.0)
    assert heavier.config.payload_kg == 1.0 and cell.config.payload_kg == 0.0


@pytest.fixture(scope="module")
def solved(cell) -> Solution:
    return optimize(cell, Case(via_timing="paper"), cycle_time=3.0)


def test_solution_is_frozen_typed_and_round_trips_exactly(solved):
    assert solved.status is Status.OPTIMAL and solved.success
    assert isinstance(solved.timing, Timing) and solved.timing.cycle_time_s == pytest.approx(3.0, abs=1e-9)
    with pytest.raises(dc.FrozenInstanceError):
        solved.status = Status.FAILED
    data = solved.to_json()
    back = Solution.from_json(json.loads(json.dumps(data)))
    assert back.to_json() == data
    assert pickle.loads(pickle.dumps(solved)).to_json() == data
    t = np.linspace(0.0, 3.0, 301).tolist()
    assert np.array_equal(back.robot_trajectory.vector_values(t), solved.robot_trajectory.vector_values(t))
    assert np.array_equal(back.table_trajectory.vector_values(t), solved.table_trajectory.vector_values(t))
    e = solved.evaluation
    assert solved.energy_total_J == pytest.approx(sum(solved.energy_per_motor_J.values()) + solved.energy_table_J)
    assert set(solved.energy_per_motor_J) == set(e.joint_names)
    assert np.all(solved.peaks.motor_torque_Nm <= solved.limits.motor_torque_Nm * (1 + 1e-6))


def test_trajectories_pass_the_via_points_and_move_the_table_by_its_stroke(cell, solved):
    model = CaseModel.build(cell, solved.case, branch=solved.evaluation.branch)
    t_via = solved.timing.via_times_s.tolist()
    q_via = solved.robot_trajectory.vector_values(t_via).T
    assert np.allclose(q_via, model.fixed_targets, atol=1e-12)
    p_W = cell.tool_positions(q_via)  # the plant's forward kinematics
    q4 = model.plan.table_positions(model.vector(solved.timing))[0]
    assert np.allclose(cell.in_workpiece_frame(p_W, q4), cell.config.task.via_points_m, atol=1e-9)
    table = solved.table_trajectory
    T = solved.timing.cycle_time_s
    assert table.value(0.0)[0, 0] == pytest.approx(0.0, abs=1e-12)
    assert table.value(T)[0, 0] == pytest.approx(model.plan.stroke_m, abs=1e-12)
    h = 1e-6  # the velocity is the derivative of the position
    for s in (0.3, 1.5, 2.8):
        fd = (table.value(s + h)[0, 0] - table.value(s - h)[0, 0]) / (2 * h)
        assert table.EvalDerivative(s, 1)[0, 0] == pytest.approx(fd, rel=1e-7)


def test_a_failed_solve_has_no_result_and_says_why(cell):
    failed = optimize(
        cell, Case(robot_only=True, via_timing="paper"), cycle_time=0.3
    )  # far below what the torques allow
    assert failed.status is not Status.OPTIMAL and failed.evaluation is None
    with pytest.raises(DrakeCellError, match="no result: the solve ended"):
        _ = failed.energy_total_J
    assert Solution.from_json(json.loads(failed.dumps())).to_json() == failed.to_json()


def test_evaluate_takes_a_typed_timing(cell):
    e = evaluate(cell, Case(via_timing="paper"), Timing((0.6,) * 5))
    assert e.accel_time_s == pytest.approx(1.0)  # T / 3 by default
    with pytest.raises(DrakeCellError, match="segment times: expected 5 values"):
        evaluate(cell, Case(via_timing="paper"), Timing((0.6,) * 4))


def test_quickstart_example_runs_and_writes_the_trajectory_at_1_kHz(tmp_path):
    out = tmp_path / "q.csv"
    run = subprocess.run(
        [sys.executable, str(REPO / "examples" / "quickstart.py"), str(out)], capture_output=True, text=True
    )
    assert run.returncode == 0, run.stderr
    assert "T = 3 s: optimal" in run.stdout and "free T: optimal" in run.stdout
    assert len((REPO / "examples" / "quickstart.py").read_text().splitlines()) <= 45
    header = out.read_text().splitlines()[0]
    assert header == "t_s,j1,j2,j3"
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    assert np.allclose(np.diff(data[:, 0]), 1e-3) and data[-1, 0] == pytest.approx(3.0)
    heavier = Cell.from_yaml("paper_literal").with_changes(payload_kg=1.0)
    solution = optimize(heavier, Case(robot_only=False, drives="regenerative"), cycle_time=3.0)  # the example's
    assert np.allclose(data[:, 1:], solution.robot_trajectory.vector_values(data[:, 0].tolist()).T, atol=1e-15)


def _field(data: dict, path: tuple, value) -> dict:
    """A copy of the JSON data with the entry at ``path`` set to value (or removed, for ...)."""
    data = json.loads(json.dumps(data))
    node = data
    for key in path[:-1]:
        node = node[key]
    if value is ...:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return data


@pytest.mark.parametrize(
    "path, value, message",
    [
        (("status",), "great", "solution.status: expected one of optimal, infeasible, failed"),
        (("status",), "failed", "solution.evaluation: expected an evaluation exactly when the status is optimal"),
        (("evaluation",), None, "solution.evaluation: expected an evaluation exactly when the status is optimal"),
        (("max_violation",), 1e9, "solution.max_violation: an optimal solution violates no constraint"),
        (("max_violation",), None, "solution.max_violation: an optimal solution violates no constraint"),
        (("max_violation",), -1.0, "solution.max_violation: expected a finite number >= 0"),
        (("evaluations",), float("inf"), "solution.evaluations: expected a whole number >= 0"),  # 1e400 reads as inf
        (("evaluations",), True, "solution.evaluations: expected a whole number >= 0"),
        (("evaluations",), 2.5, "solution.evaluations: expected a whole number >= 0"),
        (("solve_time_s",), "fast", "solution.solve_time_s: expected a finite number >= 0"),
        (("trajectory",), "bogus", "solution.trajectory: expected one of 434, bspline"),
        (("detail",), 3, "solution.detail: expected text"),
        (("preset",), [1], "solution.preset: expected the cell's preset as an object"),
        (("status",), ..., "solution: missing field 'status'"),
        (("extra",), 1, "solution: unknown field 'extra'"),
        (("case", "drives"), "solar", "drives 'solar'"),
    ],
)
def test_solution_json_is_checked_field_by_field(solved, path, value, message):
    """A solution file is an input like any other: each malformed field is a DrakeCellError naming it."""
    with pytest.raises(DrakeCellError) as e:
        Solution.from_json(_field(solved.to_json(), path, value))
    assert str(e.value).startswith(message) and "\n" not in str(e.value), str(e.value)


def test_a_failed_solution_round_trips_without_an_evaluation(cell):
    failed = optimize(cell, Case(robot_only=True, via_timing="paper"), cycle_time=0.8)
    assert failed.status is not Status.OPTIMAL and failed.evaluation is None
    assert Solution.from_json(json.loads(failed.dumps())).to_json() == failed.to_json()


def test_error_kinds_can_be_told_apart_and_are_all_drake_cell_errors(cell):
    from drake_cell.errors import InfeasibleError, PresetError

    with pytest.raises(PresetError):
        cell.with_changes(payload_kg=-1.0)
    with pytest.raises(InfeasibleError, match="cycle time 0.1 s: expected at least"):
        optimize(cell, Case(via_timing="paper"), cycle_time=0.1)
    assert issubclass(PresetError, DrakeCellError) and issubclass(InfeasibleError, DrakeCellError)


def test_an_unreachable_via_point_is_a_task_error(cell):
    from drake_cell.errors import TaskError

    far = [[5.0, 0.0, 0.3], *cell.config.task.via_points_m[1:]]
    with pytest.raises(TaskError, match="out of the robot's reach"):
        evaluate(
            cell.with_changes({"task.via_points_m": far}), Case(robot_only=True, via_timing="paper"), Timing((0.6,) * 5)
        )


def test_no_motion_beyond_the_limits_is_exported_for_a_controller(cell, tmp_path, capsys):
    """A hand-made timing beyond the drives' limits, evaluated (as analysis may), is refused by the export, and
    a solution file forged from it by `drake-cell trajectory`: one line, exit code 2, nothing written."""
    from drake_cell.cli import main
    from drake_cell.render.export import trajectory_csv

    beyond = evaluate(cell, Case(robot_only=True, via_timing="paper"), Timing((0.6,) * 5))
    assert beyond.limit_excess()[0] > 0.5  # j1's power: 143 W against 75 W
    with pytest.raises(DrakeCellError, match="exceeds a limit \\(peak motor power of j1: 143.4 W against 75\\)"):
        trajectory_csv(cell, beyond, 100.0)
    real = optimize(cell, Case(robot_only=True, via_timing="paper"), cycle_time=3.0)
    forged = {**real.to_json(), "timing": beyond.timing.to_json(), "evaluation": beyond.to_json()}
    path = tmp_path / "forged.json"
    path.write_text(json.dumps(forged))
    out = tmp_path / "t.csv"
    assert main(["trajectory", str(path), "--rate", "1000", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "exceeds a limit (peak motor power of j1" in err, err
    assert not out.exists()
    path.write_text(real.dumps())
    assert main(["trajectory", str(path), "--rate", "1000", "-o", str(out)]) == 0  # the real optimum goes
    assert out.stat().st_size > 0


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"cycle_time": "3"}, "cycle time: expected a positive time of at most 10000 s, got '3'"),
        ({"cycle_time": True}, "cycle time: expected a positive time"),
        ({"cycle_time": float("nan")}, "cycle time: expected a positive time"),
        ({"cycle_time_range": (2.0,)}, "cycle time range: expected two times (lower, upper) in s, got (2.0,)"),
        ({"cycle_time_range": (2.0, "7")}, "cycle time range: expected 0 < lower < upper"),
        ({"cycle_time_range": (7.0, 2.0)}, "cycle time range: expected 0 < lower < upper"),
        ({}, "optimize: give either cycle_time or cycle_time_range"),
        ({"cycle_time": 3.0, "cycle_time_range": (2.0, 7.0)}, "optimize: give either cycle_time or cycle_time_range"),
        ({"cycle_time": 3.0, "solver": "gurobi"}, "solver 'gurobi': expected one of snopt, ipopt"),
    ],
)
def test_optimize_checks_its_arguments_with_one_line(cell, kwargs, message):
    with pytest.raises(DrakeCellError) as e:
        optimize(cell, Case(via_timing="paper"), **kwargs)
    assert str(e.value).startswith(message) and "\n" not in str(e.value), str(e.value)


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda cell: evaluate(cell, Case(via_timing="paper"), (0.6,) * 5), "timing: expected Timing, got tuple"),
        (
            lambda cell: evaluate("paper_literal", Case(via_timing="paper"), Timing((0.6,) * 5)),
            "cell: expected Cell, got str",
        ),
        (lambda cell: evaluate(cell, None, Timing((0.6,) * 5)), "case: expected Case, got NoneType"),
        (
            lambda cell: evaluate(cell, Case(via_timing="paper"), Timing((0.6,) * 5), bspline="curve"),
            "bspline: expected",
        ),
        (lambda cell: optimize(None, Case(via_timing="paper"), cycle_time=3.0), "cell: expected Cell, got NoneType"),
        (lambda cell: optimize(cell, "redundant", cycle_time=3.0), "case: expected Case, got str"),
        (
            lambda cell: optimize(cell, Case(via_timing="paper"), cycle_time=3.0, starts=[]),
            "starts: expected Mapping, got list",
        ),
        (
            lambda cell: optimize(cell, Case(via_timing="paper"), cycle_time=3.0, starts={}),
            "starts: expected at least one start",
        ),
        (
            lambda cell: optimize(cell, Case(via_timing="paper"), cycle_time=3.0, starts={"a": (0.6,) * 5}),
            "starts['a']: expected Timing",
        ),
        (
            lambda cell: sweep(cell, Case(via_timing="paper"), (7.0, 2.0, 0.1)),
            "sweep_range: expected SweepRange, got tuple",
        ),
        (lambda cell: Cell({"name": "x"}), "config: expected CellConfig, got dict"),
        (lambda cell: Cell.from_yaml(None), "path: expected str or Path, got NoneType"),
        (lambda cell: Cell.from_dict("paper_literal"), "data: expected dict, got str"),
        (lambda cell: cell.with_changes({123: 1}), "changes: a dotted path: expected str, got int"),
        (lambda cell: cell.with_changes([("payload_kg", 1.0)]), "changes: expected Mapping, got list"),
        (lambda cell: Timing((0.6,) * 5, True), "timing: expected numbers in s"),
        (lambda cell: Case(robot_only="yes", via_timing="paper"), "case.robot_only: expected true or false"),
        (
            lambda cell: Case(drives=None, via_timing="paper"),
            "drives 'None': expected one of regenerative, per-drive, shared-bus",
        ),
        (lambda cell: Case(via_timing="later"), "via timing 'later': expected one of paper, synchronized"),
    ],
)
def test_the_python_api_checks_its_arguments_with_the_clis_one_line_errors(cell, call, message):
    """What a notebook passes by mistake: each a DrakeCellError naming the argument, never Python's own error from
    deep inside (it was `'tuple' object has no attribute 'check'`, numpy's TypeError, an unpacking error)."""
    with pytest.raises(DrakeCellError) as e:
        call(cell)
    assert str(e.value).startswith(message) and "\n" not in str(e.value), str(e.value)

"""Every output of a cell with any number of joints (issue 27, item 6), on the 6-axis irb120_rail: the sweep CSV
(its header from the cell's joint names, every row as wide, infeasible ones too), the figures (a panel per joint,
in the joint's own units), the trajectory export (a column per joint and quantity) and the report's joint table."""

from __future__ import annotations

import csv
import dataclasses as dc

import numpy as np
import pytest
from matplotlib.image import imread

from drake_cell.case import Case, Drives
from drake_cell.cell.case_model import CaseModel
from drake_cell.cell.plant import Cell
from drake_cell.errors import DrakeCellError
from drake_cell.optimization.cycle_time_sweep import (
    SweepRange,
    SweepResult,
    csv_fields,
    sweep,
    sweep_csv,
    write_sweep_csv,
)
from drake_cell.paper.report import joint_ranges_head
from drake_cell.pipeline.evaluation import profiles
from drake_cell.render import figures
from drake_cell.render.export import trajectory_csv

# 1 s and 0.7 s are feasible for the redundant cell, 0.4 s is not (its sweep ends there); the robot alone ends at
# 0.7 s already.
SWEEP_RANGE = SweepRange(1.0, 0.4, 0.3)
CASES = {
    "redundant": Case(drives=Drives.PER_DRIVE, via_timing="paper"),
    "robot_only": Case(robot_only=True, drives=Drives.PER_DRIVE, via_timing="paper"),
}
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def arm() -> Cell:
    return Cell.from_yaml("irb120_rail")


@pytest.fixture(scope="module")
def sweeps(arm: Cell) -> dict[str, SweepResult]:
    return {config: sweep(arm, case, SWEEP_RANGE) for config, case in CASES.items()}


@pytest.fixture(scope="module")
def optima(arm: Cell, sweeps: dict[str, SweepResult]) -> figures.Optima:
    """Each configuration's optimum at the sweep's longest cycle time, with its model."""
    return {config: (CaseModel.build(arm, CASES[config]), sweeps[config].feasible[0][1]) for config in CASES}


def _rows(text: str) -> list[list[str]]:
    return list(csv.reader(text.splitlines()))


def test_the_sweep_reaches_an_infeasible_cycle_time(sweeps):
    for result in sweeps.values():
        assert result.feasible and result.stopped_at_s is not None
        assert not result.solutions[-1].success and result.solutions[-1].evaluation is None


def test_sweep_csv_has_a_column_per_motor_and_every_row_its_width(tmp_path, arm, sweeps):
    path = tmp_path / "sweep.csv"
    write_sweep_csv(sweeps, path)
    with path.open(newline="") as f:
        header, *rows = list(csv.reader(f))
    energy_columns = [f"energy_{name}_J" for name in arm.joint_names]
    assert len(arm.joint_names) == 6
    assert tuple(header) == csv_fields(arm.joint_names)
    assert [h for h in header if h.startswith("energy_") and h[7:-2] in arm.joint_names] == energy_columns
    assert len(rows) == sum(len(r.solutions) for r in sweeps.values())
    assert [len(row) for row in rows] == [len(header)] * len(rows)
    with path.open(newline="") as f:
        by_name = list(csv.DictReader(f))
    solutions = [(c, T, s) for c, r in sweeps.items() for T, s in zip(r.cycle_times_s, r.solutions, strict=True)]
    for row, (config, T, solution) in zip(by_name, solutions, strict=True):
        assert None not in row  # no value beyond the header
        assert row["configuration"] == config and float(row["cycle_time_s"]) == pytest.approx(T)
        assert row["status"] == solution.status.value and row["solver"] == solution.solver
        assert len(row["segment_times_s"].split()) == len(solution.timing.segment_times_s)
        if solution.success:
            energies = [float(row[k]) for k in energy_columns]
            np.testing.assert_allclose(energies, solution.evaluation.energy_per_motor_J, rtol=1e-8)
            assert energies == pytest.approx(list(solution.energy_per_motor_J.values()), rel=1e-8)
            assert float(row["energy_robot_J"]) == pytest.approx(sum(energies), rel=1e-8)
            assert float(row["energy_total_J"]) == pytest.approx(solution.energy_total_J, rel=1e-8)
            assert (row["accel_time_s"] != "") == (config == "redundant")
        else:
            assert [row[k] for k in ("energy_total_J", *energy_columns, "accel_time_s")] == [""] * 8


def test_sweep_csv_of_a_scara_keeps_its_columns():
    """The 3-joint presets' joints are j1..j3: their CSV's header is the one written before any number of joints."""
    assert csv_fields(("j1", "j2", "j3")) == (
        "configuration", "cycle_time_s", "status", "energy_total_J", "energy_robot_J", "energy_table_J",
        "energy_j1_J", "energy_j2_J", "energy_j3_J", "accel_time_s", "accel_ratio", "segment_times_s",
        "solver", "start", "max_violation", "binding",
    )  # fmt: skip


def test_sweep_csv_rows_of_a_failed_sweep_alone_take_the_joints_from_the_preset(sweeps):
    """A sweep whose only point failed (no evaluation) still names the cell's joints, from the solution's preset."""
    failed = sweeps["redundant"]
    only = SweepResult((failed.solutions[-1],), (failed.cycle_times_s[-1],))
    header, row = _rows(sweep_csv({"redundant": only}))
    assert len(header) == len(row) == len(csv_fields(("joint",) * 6))
    assert header[6:12] == [f"energy_joint_{j}_J" for j in range(1, 7)]


def test_sweep_csv_of_cells_with_other_joints_is_an_error(sweeps):
    failed = sweeps["robot_only"].solutions[-1]
    preset = failed.preset
    assert preset is not None
    three = dc.replace(failed, preset={**preset, "motors": preset["motors"][:3]})
    other = SweepResult((three,), (sweeps["robot_only"].cycle_times_s[-1],))
    with pytest.raises(DrakeCellError, match="different robot joints"):
        sweep_csv({"six": sweeps["redundant"], "three": other})


def _check_png(path) -> None:
    data = path.read_bytes()
    assert data.startswith(PNG_SIGNATURE) and len(data) > 10_000
    assert imread(path).ndim == 3


def test_every_figure_renders(tmp_path, sweeps, optima):
    written = [
        figures.plot_energy_vs_cycle_time(sweeps, tmp_path / "energy.png", "irb120_rail"),
        figures.plot_joint_profiles(optima, "speed", tmp_path / "speed.png", "irb120_rail"),
        figures.plot_joint_profiles(optima, "acceleration", tmp_path / "acceleration.png", "irb120_rail"),
        figures.plot_path(optima, tmp_path / "path.png", "irb120_rail"),
        figures.plot_motor_power(optima, tmp_path / "power.png", "irb120_rail", regenerative=False),
    ]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in written)
    for path in written:
        _check_png(path)


@pytest.mark.parametrize("quantity, key, unit", [("speed", "qd", "rad/s"), ("acceleration", "qdd", "rad/s$^2$")])
def test_joint_profiles_have_a_panel_per_joint_in_its_units(arm, optima, quantity, key, unit):
    fig = figures.joint_profiles_figure(optima, quantity, "x")
    try:
        axes = fig.axes
        assert len(axes) == len(arm.joint_names) + 1  # and the linear unit's
        for ax, name in zip(axes, [*arm.joint_names, "linear unit"], strict=True):
            assert name in [t.get_text() for t in ax.texts]  # the panel's title
        labels = [ax.get_ylabel() for ax in axes]
        assert all(label.endswith(f"[{unit}]") for label in labels[:-1])  # every axis of the IRB 120 is revolute
        assert labels[-1].endswith(f"[{unit.replace('rad', 'm')}]")
        for config, (model, solution) in optima.items():
            expected = profiles(model, solution.evaluation, figures.plot_times(solution))[key]
            for j in range(len(arm.joint_names)):
                (line,) = [x for x in axes[j].lines if x.get_gid() == f"{quantity}:{config}:{j + 1}"]
                np.testing.assert_array_equal(line.get_ydata(), expected[:, j])
        assert [x.get_gid() for x in axes[-1].lines if x.get_gid()] == [f"{quantity}:redundant:7"]
    finally:
        figures.plt.close(fig)


def test_motor_power_has_a_panel_per_motor_and_their_braking_energy(arm, optima):
    fig = figures.motor_power_figure(optima, "x", regenerative=False)
    nj = len(arm.joint_names)
    try:
        assert len(fig.axes) == nj + 1
        for config, (model, solution) in optima.items():
            t = figures.plot_times(solution)
            P = figures.power_profiles(model, solution, t)
            assert P.shape == (len(t), nj + 1)
            burnt = figures.dissipated_energy_J(t, P[:, :nj])
            for j, ax in enumerate(fig.axes[:nj]):
                assert [c.get_gid() for c in ax.collections] == [f"dissipated:{c}:{j + 1}" for c in optima]
                assert ax.get_ylabel() == f"$P_{{{j + 1}}}$ [W]"
                (text,) = [x.get_text() for x in ax.texts if x.get_text().startswith("dissipated:")]
                assert f"{burnt[j]:.2f} J ({figures.STYLE[config]['label']})" in text
            assert not fig.axes[nj].collections  # the linear unit's energy counts its regeneration
    finally:
        figures.plt.close(fig)


def test_trajectory_export_has_a_column_per_joint_and_quantity(tmp_path, arm, optima):
    _, solution = optima["redundant"]
    evaluation = solution.evaluation
    path = tmp_path / "trajectory.csv"
    path.write_text(trajectory_csv(arm, evaluation, 100.0))
    with path.open(newline="") as f:
        header, *rows = list(csv.reader(f))
    joints = [*arm.joint_names, arm.table_joint.name()]
    assert len(header) == 1 + 3 * (len(arm.joint_names) + 1) == 22
    assert header[: 1 + len(joints)] == ["t [s]", *(f"q {j} [{'m' if j == 'rail' else 'rad'}]" for j in joints)]
    assert header[-1] == "qdd rail [m/s^2]"
    assert [len(row) for row in rows] == [len(header)] * len(rows)
    data = np.array(rows, dtype=float)
    assert data[0, 0] == 0.0 and data[-1, 0] == pytest.approx(evaluation.cycle_time_s)
    np.testing.assert_allclose(data[0, 1 : len(joints)], evaluation.via_q[0], atol=1e-9)


def test_report_joint_table_has_a_column_per_joint(arm):
    head = joint_ranges_head(arm)
    assert head[-2] == (
        "| preset | drives | configuration | joint_1 [rad] | joint_2 [rad] | joint_3 [rad] | joint_4 [rad] "
        "| joint_5 [rad] | joint_6 [rad] |"
    )
    assert head[-1] == "| --- " * 9 + "|"
    lo, hi = arm.position_limits
    assert f"joint_6 {lo[5]:g} .. {hi[5]:g} rad (the quill's" in head[3]


def test_report_joint_table_of_the_paper_presets_reads_as_before():
    """For the 3-joint SCARA presets the joint-range section is word for word the one written for j1..j3 alone."""
    cell = Cell.from_yaml("paper_literal")
    limits = cell.position_limits
    units = ("rad", "rad", "m")
    assert joint_ranges_head(cell) == [
        "",
        "## Joint ranges at the optima",
        "",
        "Lowest .. highest position of each joint over the cycle (exact: at the segment ends and where its "
        "velocity changes sign). Eq. 22, like the paper, has no position constraint; the URDF's limits are "
        + ", ".join(f"j{j + 1} {limits[0, j]:g} .. {limits[1, j]:g} {units[j]}" for j in range(3))
        + " (the quill's stroke is assumed, not from the paper). A joint beyond them is in bold.",
        "",
        "| preset | drives | configuration | j1 [rad] | j2 [rad] | j3 [m] |",
        "| --- | --- | --- | --- | --- | --- |",
    ]

"""The paper's figures: valid PNGs written atomically, and the data they draw checked against
independent computations (hand-written forward kinematics, the pipeline's exact energy
quadrature, the integral of the plotted acceleration).
"""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.image import imread

from drake_cell.case import Case, Drives
from drake_cell.cell.case_model import CaseModel
from drake_cell.optimization.cycle_time_sweep import SweepRange, sweep_model
from drake_cell.optimization.solve import optimize_model
from drake_cell.paper.layout import LayoutPlan, LayoutResult, Optimum
from drake_cell.pipeline.energy import cell_energy, table_energy_of
from drake_cell.pipeline.evaluation import evaluate_vector, profiles
from drake_cell.pipeline.motion import fit_motion
from drake_cell.render import figures

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def models(cell):
    """Both configurations, regenerative and not (same motion model; only the energy differs)."""
    return {
        (cfg, regen): CaseModel.build(
            cell,
            Case(
                robot_only=cfg == "robot_only",
                drives=Drives.REGENERATIVE if regen else Drives.PER_DRIVE,
                via_timing="paper",
            ),
        )
        for cfg in figures.CONFIGS
        for regen in (True, False)
    }


@pytest.fixture(scope="module")
def optima(models):
    """Regenerative optima (fast to solve): robot alone at T = 3 s, redundant cell at T = 2.5 s."""
    times = {"robot_only": 3.0, "redundant": 2.5}
    out = {}
    for cfg, T in times.items():
        model = models[(cfg, True)]
        rec = optimize_model(model, cycle_time=T)
        assert rec.success, rec.detail
        out[cfg] = (model, rec)
    return out


@pytest.fixture(scope="module")
def sweeps(models):
    rng = SweepRange(3.5, 2.5, 0.5)
    return {cfg: sweep_model(models[(cfg, True)], rng, progress=False) for cfg in figures.CONFIGS}


def _gid(fig, gid):
    """The one artist with this gid in any of the figure's axes."""
    found = [a for ax in fig.axes for a in (*ax.lines, *ax.collections) if a.get_gid() == gid]
    assert len(found) == 1, f"{gid}: {len(found)} artists"
    return found[0]


def _check_png(path, builder):
    """A real PNG of the builder's figure size at figures.DPI, and nothing else left in its folder."""
    fig = builder()
    w, h = fig.get_size_inches() * figures.DPI
    figures.plt.close(fig)
    data = path.read_bytes()
    assert data.startswith(PNG_SIGNATURE)
    assert len(data) > 10_000
    img = imread(path)
    assert img.shape[:2] == (round(h), round(w))
    assert sorted(p.name for p in path.parent.iterdir()) == [path.name]  # no temporary file left behind


def test_energy_vs_cycle_time(tmp_path, sweeps):
    out = figures.plot_energy_vs_cycle_time(sweeps, tmp_path / "fig2.png", "Energy vs cycle time")
    assert out == tmp_path / "fig2.png"
    _check_png(out, lambda: figures.energy_vs_cycle_time_figure(sweeps, "x"))
    fig = figures.energy_vs_cycle_time_figure(sweeps, "x")
    try:
        for cfg, result in sweeps.items():
            feasible = sorted(result.feasible, key=lambda p: p[0])
            assert len(feasible) >= 2
            T, E = _gid(fig, f"energy:{cfg}").get_data()
            np.testing.assert_allclose(T, [p[0] for p in feasible])
            np.testing.assert_allclose(E, [p[1].evaluation.energy_total_J for p in feasible])
            best_T, best = result.best()
            labels = [t.get_text() for t in fig.axes[0].texts]
            assert f"E* = {best.evaluation.energy_total_J:.2f} J at T = {best_T:.2f} s" in labels
    finally:
        figures.plt.close(fig)


def test_energy_vs_cycle_time_marks_the_free_cycle_time_optimum(sweeps, optima):
    """Given the free-cycle-time optima, the figure marks them (their T to the ms), not the sweep's grid point."""
    free = {cfg: rec for cfg, (_, rec) in optima.items()}
    fig = figures.energy_vs_cycle_time_figure(sweeps, "x", free)
    try:
        labels = [t.get_text() for t in fig.axes[0].texts]
        for rec in free.values():
            e = rec.evaluation
            assert f"E* = {e.energy_total_J:.2f} J at T = {e.cycle_time_s:.3f} s" in labels
    finally:
        figures.plt.close(fig)


@pytest.mark.parametrize("quantity", ["speed", "acceleration"])
def test_joint_profiles_write_a_png(tmp_path, optima, quantity):
    out = figures.plot_joint_profiles(optima, quantity, tmp_path / f"{quantity}.png", f"Joint {quantity}")
    _check_png(out, lambda: figures.joint_profiles_figure(optima, quantity, "x"))


def test_plotted_speed_is_the_integral_of_the_plotted_acceleration(optima):
    speed = figures.joint_profiles_figure(optima, "speed", "x")
    accel = figures.joint_profiles_figure(optima, "acceleration", "x")
    try:
        assert len(speed.axes) == 4  # joints 1-3 and the linear unit (the redundant cell is there)
        for cfg in optima:
            for j in range(1, 5 if cfg == "redundant" else 4):
                t, v = _gid(speed, f"speed:{cfg}:{j}").get_data()
                t2, a = _gid(accel, f"acceleration:{cfg}:{j}").get_data()
                np.testing.assert_array_equal(t, t2)
                assert t[0] == 0.0 and t[-1] == pytest.approx(optima[cfg][1].evaluation.cycle_time_s)
                integral = v[0] + np.concatenate([[0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * np.diff(t))])
                assert np.max(np.abs(integral - v)) < 1e-3 * np.max(np.abs(v)) + 1e-9, (cfg, j)
        # the table's dotted lines at t_a and T - t_a
        rec = optima["redundant"][1]
        ta, T = rec.evaluation.accel_time_s, rec.evaluation.cycle_time_s
        xs = sorted(line.get_xdata()[0] for line in speed.axes[3].lines if line.get_linestyle() == ":")
        np.testing.assert_allclose(xs, [ta, T - ta])
    finally:
        figures.plt.close(speed)
        figures.plt.close(accel)


def test_robot_alone_has_no_table_panel(optima):
    fig = figures.joint_profiles_figure({"robot_only": optima["robot_only"]}, "speed", "x")
    try:
        assert len(fig.axes) == 3
    finally:
        figures.plt.close(fig)


def _table_frame_path(model, rec, t):
    """p_TE by hand: SCARA forward kinematics minus the table's displacement along world X, of the motion
    re-fitted to the solution's timing."""
    prof = profiles(model, evaluate_vector(model, model.vector(rec.timing)), t)
    q1, q2, q3 = prof["q"].T
    L1, L2 = 0.45, 0.35  # paper Table 1
    x = L1 * np.cos(q1) + L2 * np.cos(q1 + q2) - prof["q4"]  # the table slides along +X (docs/design.md)
    y = L1 * np.sin(q1) + L2 * np.sin(q1 + q2)
    return np.column_stack([x, y, q3])


def test_path(tmp_path, optima):
    out = figures.plot_path(optima, tmp_path / "fig5.png", "End-effector path")
    _check_png(out, lambda: figures.path_figure(optima, "x"))
    fig = figures.path_figure(optima, "x")
    try:
        for cfg, (model, rec) in optima.items():
            x, y = _gid(fig, f"path:{cfg}:xy").get_data()
            x2, z = _gid(fig, f"path:{cfg}:xz").get_data()
            np.testing.assert_array_equal(x, x2)
            plotted = np.column_stack([x, y, z])
            T = rec.evaluation.cycle_time_s
            t_via = np.concatenate([[0.0], np.cumsum(rec.evaluation.segment_times_s)])
            expected = _table_frame_path(model, rec, np.union1d(np.linspace(0.0, T, figures.SAMPLES), t_via))
            np.testing.assert_allclose(plotted, expected, atol=1e-12)
            p_TV = np.asarray(model.cell.config.task.via_points_m)
            miss = np.linalg.norm(plotted[:, None, :] - p_TV[None], axis=-1).min(axis=0)  # (N,) m
            if cfg == "robot_only":  # the spline interpolates every via-point
                assert np.all(miss < 1e-3), miss
            else:  # paper via timing: only the first and last are touched (paper, Fig. 5 text)
                assert np.all(miss[[0, -1]] < 1e-3), miss
                assert np.all(miss[1:-1] > 0.01), miss
        p_T = np.asarray(optima["robot_only"][0].cell.config.task.via_points_m)
        for ax, cols in zip(fig.axes, ([0, 1], [0, 2]), strict=True):  # the numbered via-point markers
            (marks,) = [line for line in ax.lines if line.get_gid() == "via-points"]
            np.testing.assert_array_equal(np.column_stack(marks.get_data()), p_T[:, cols])
    finally:
        figures.plt.close(fig)


def _polygon_area(fill) -> float:
    """Total area enclosed by the polygons of a fill_between collection (shoelace), in data units."""
    area = 0.0
    for path in fill.get_paths():
        x, y = path.vertices.T
        area += 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    return area


@pytest.mark.parametrize("regenerative", [True, False])
def test_motor_power_writes_a_png(tmp_path, optima, regenerative):
    out = figures.plot_motor_power(optima, tmp_path / "power.png", "Motor power", regenerative)
    _check_png(out, lambda: figures.motor_power_figure(optima, "x", regenerative))


def test_shaded_area_is_the_energy_a_non_regenerative_drive_loses(optima, models):
    """The grey area of motor j = E_j(non-regen) - E_j(regen), each by the pipeline's exact quadrature."""
    shaded = figures.motor_power_figure(optima, "x", regenerative=False)
    plain = figures.motor_power_figure(optima, "x", regenerative=True)
    try:
        assert not [c for ax in plain.axes for c in ax.collections if str(c.get_gid()).startswith("dissipated")]
        for cfg, (model, rec) in optima.items():
            x = model.vector(rec.timing)
            burn, regen = models[(cfg, False)], models[(cfg, True)]
            lost = cell_energy(burn, fit_motion(burn, x)).per_motor - cell_energy(regen, fit_motion(regen, x)).per_motor
            assert np.all(lost >= 0) and lost.sum() > 0.1
            for j in range(3):
                area = _polygon_area(_gid(shaded, f"dissipated:{cfg}:{j + 1}"))
                assert area == pytest.approx(lost[j], rel=5e-3, abs=2e-3), (cfg, j)
            # the plotted power is the pipeline's; the table's is zero for the robot alone
            t, P4 = _gid(shaded, f"power:{cfg}:4").get_data()
            if cfg == "robot_only":
                assert np.all(P4 == 0)
            else:
                assert np.trapezoid(P4, t) == pytest.approx(table_energy_of(model, x)[0], rel=1e-4)
    finally:
        figures.plt.close(shaded)
        figures.plt.close(plain)


def test_failed_render_leaves_nothing(tmp_path, optima):
    with pytest.raises(ValueError, match="quantity"):
        figures.plot_joint_profiles(optima, "jerk", tmp_path / "x.png", "x")
    with pytest.raises(ValueError, match="unknown configuration"):
        figures.plot_path({"robot": optima["robot_only"]}, tmp_path / "x.png", "x")
    assert list(tmp_path.iterdir()) == []


def test_motor_power_labels_hide_no_data(optima):
    """Each motor panel's "dissipated" label lies clear of every plotted point (curves and shaded regions, in
    display coordinates), outside its panel, and clear of the legend."""
    fig = figures.motor_power_figure(optima, "x", regenerative=False)
    try:
        renderer = fig.canvas.get_renderer()
        legend = fig.legends[0].get_window_extent(renderer)
        for ax in fig.axes[:3]:
            (label,) = [t for t in ax.texts if t.get_text().startswith("dissipated:")]
            box = label.get_window_extent(renderer)
            points = [line.get_xydata() for line in ax.lines]
            points += [path.vertices for c in ax.collections for path in c.get_paths()]
            xy = ax.transData.transform(np.concatenate(points))
            inside = (xy[:, 0] >= box.x0) & (xy[:, 0] <= box.x1) & (xy[:, 1] >= box.y0) & (xy[:, 1] <= box.y1)
            assert not inside.any(), xy[inside]
            assert box.y0 >= ax.get_window_extent(renderer).y1
            assert not box.overlaps(legend)
    finally:
        figures.plt.close(fig)


def _synthetic_layout(rng) -> LayoutResult:
    """A 5 x 4 x 3 layout study with random energies and a few placements without an optimum."""
    nx, ny, nh = 5, 4, 3
    E = 12.0 + 6.0 * rng.random((nx, ny, nh))
    E[0, 0, :] = np.nan  # no stroke reaches
    E[1, 2, 1] = np.nan
    Er = 18.0 + 6.0 * rng.random((nx, ny))
    Er[4, :] = np.nan

    def optimum(e):
        return Optimum("unreachable") if np.isnan(e) else Optimum("optimal", float(e), 2.5)

    plan = LayoutPlan("paper_calibrated", Drives.REGENERATIVE, np.linspace(-1.0, 0.2, nx), np.linspace(-0.9, 0.3, ny),
                      np.linspace(0.4, 1.0, nh), np.array([-0.19, -0.22, 0.0]), 0.8)  # fmt: skip
    return LayoutResult(
        plan,
        [[[optimum(E[i, j, k]) for k in range(nh)] for j in range(ny)] for i in range(nx)],
        [[optimum(Er[i, j]) for j in range(ny)] for i in range(nx)],
        Optimum("optimal", 14.0, 2.3),
        Optimum("optimal", 20.0, 3.0),
    )


def _cell_centre(mesh, flat_index: int) -> np.ndarray:
    """The centre of a QuadMesh's cell (row-major over its (ny, nx) data), from its corner coordinates."""
    corners = mesh.get_coordinates()  # (ny + 1, nx + 1, 2)
    j, i = np.unravel_index(flat_index, (corners.shape[0] - 1, corners.shape[1] - 1))
    return corners[j : j + 2, i : i + 2].reshape(-1, 2).mean(axis=0)


def test_layout_heat_maps_star_the_least_of_their_grid_data(tmp_path, rng):
    """Each panel's star is on the cell of its data's least value; the redundant cell's data is the least over
    the strokes of every placement (grey where none), the robot alone's its energies."""
    result = _synthetic_layout(rng)
    out = figures.plot_layout(result, tmp_path / "layout.png")
    _check_png(out, lambda: figures.layout_figure(result))
    fig = figures.layout_figure(result)
    try:
        E = result.energy_J()
        least = np.full(E.shape[:2], np.nan)  # the least over the strokes, by hand
        for i, j in np.ndindex(*least.shape):
            finite = E[i, j][np.isfinite(E[i, j])]
            least[i, j] = finite.min() if finite.size else np.nan
        for gid, star, expected in (
            ("layout:redundant", "layout:best", least),
            ("layout:robot_only", "layout:robot_only:best", result.robot_only_energy_J()),
        ):
            mesh = _gid(fig, gid)
            data = np.ma.filled(mesh.get_array().astype(float), np.nan).reshape(len(result.plan.y_m), -1)
            np.testing.assert_array_equal(data, expected.T)
            np.testing.assert_allclose(np.ravel(_gid(fig, star).get_data()), _cell_centre(mesh, np.nanargmin(data)))
        i, j, k = result.best()
        assert E[i, j, k] == np.nanmin(E)
        assert np.ravel(_gid(fig, "layout:best").get_data()).tolist() == [result.plan.x_m[i], result.plan.y_m[j]]
    finally:
        figures.plt.close(fig)

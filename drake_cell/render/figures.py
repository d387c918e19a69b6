"""The paper's figures as PNG: energy against cycle time (Figs. 2, 7), joint speed and
acceleration (Figs. 3-4, 8-9), the end-effector path (Fig. 5), motor power (Figs. 6, 10).

Every figure compares the two configurations of one study case with the paper's
conventions: the redundant cell (robot + linear unit) solid, the robot alone dashed.
``optima`` maps "robot_only" / "redundant" to (Evaluator, Solution); either may be
absent. Each ``plot_*`` renders with the Agg backend and writes the PNG atomically
(drake_cell.output.write_atomic); each ``*_figure`` builds the same figure and returns it
open, for a caller (or a test) that wants to inspect or restyle it, and must close it.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from drake_cell.cell.case_model import CaseModel  # noqa: E402
from drake_cell.optimization.cycle_time_sweep import SweepResult  # noqa: E402
from drake_cell.optimization.solution import Solution  # noqa: E402
from drake_cell.output import write_atomic  # noqa: E402
from drake_cell.pipeline.evaluation import profiles  # noqa: E402
from drake_cell.render.export import joint_units  # noqa: E402

DPI = 110
SAMPLES = 600
CONFIGS = ("redundant", "robot_only")  # drawing order: the redundant cell first, under the dashes
FAMILIES = ("434", "bspline")  # or the trajectory families of one configuration overlaid (beyond the 434)
STYLE: dict[str, dict[str, Any]] = {  # Line2D's keyword arguments
    "redundant": {"color": "C0", "linestyle": "-", "label": "redundant cell"},
    "robot_only": {"color": "C1", "linestyle": "--", "label": "robot alone"},
    "434": {"color": "C2", "linestyle": "-", "label": "434 spline"},
    "bspline": {"color": "C3", "linestyle": "--", "label": "free-form B-spline"},
}
SHADE = {"color": "0.55", "alpha": 0.45, "linewidth": 0, "zorder": 1}
SHADE_LABEL = "dissipated (not regenerated)"
TABLE_NAME = "linear unit"  # the table's panel (the robot's are named by their joints)
QUANTITIES = {  # a joint profile: its keys in profiles() (robot, table), its symbol, its unit after the position's
    "speed": ("qd", "q4d", r"\dot{q}", "/s"),
    "acceleration": ("qdd", "q4dd", r"\ddot{q}", "/s$^2$"),
}
Optima = Mapping[str, tuple[CaseModel, Solution]]


# ---- helpers ----------------------------------------------------------------------
def save_png(fig: Figure, path: str | Path) -> Path:
    """Renders ``fig`` to PNG in memory, closes it, and writes the bytes atomically to ``path``."""
    try:
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=DPI)
    finally:
        plt.close(fig)
    return write_atomic(path, buf.getvalue())


def _new_figure(
    width: float, height: float, nrows: int = 1, ncols: int = 1, top: float = 0.45, **kw
) -> tuple[Figure, Any]:
    """A figure with fixed margins in inches (a layout engine would double the render time); its Axes, or an
    array of them (as plt.subplots)."""
    fig, axes = plt.subplots(nrows, ncols, figsize=(width, height), **kw)
    fig.subplots_adjust(
        left=0.85 / width, right=1 - 0.2 / width, bottom=0.5 / height, top=1 - top / height, hspace=0.32, wspace=0.2
    )
    return fig, axes


def _panel_title(ax, text: str, loc: str = "right", fontsize: float = 9) -> None:
    """A panel's name just above its top edge (ax.set_title would cost a tight-bbox pass per draw)."""
    x = {"left": 0.0, "center": 0.5, "right": 1.0}[loc]
    ax.text(x, 1.015, text, transform=ax.transAxes, ha=loc, va="bottom", fontsize=fontsize)


def _top_legend(fig, handles, y_in: float = 0.42) -> None:
    """One legend for all panels, centred under the title (y_in inches from the top edge)."""
    h = fig.get_figheight()
    fig.legend(
        handles=handles,
        loc="upper center",
        bbox_to_anchor=(0.5, 1 - y_in / h),
        ncols=len(handles),
        fontsize=8.5,
        frameon=False,
    )


def _present(optima: Mapping[str, object]) -> list[str]:
    order = FAMILIES if set(optima) & set(FAMILIES) else CONFIGS
    keys = [k for k in order if k in optima]
    unknown = set(optima) - set(order)
    if unknown:
        raise ValueError(f"optima: unknown configuration {sorted(unknown)}; expected {', '.join(order)}")
    if not keys:
        raise ValueError("optima: nothing to plot")
    return keys


def _joints(optima: Optima, keys: Sequence[str]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The robot joints' names of the optima's cell, and the units of position (rad or m) of those joints and
    of the linear unit; ValueError unless every optimum is of the same robot joints."""
    cells = [optima[k][0].cell for k in keys]
    names = sorted({c.joint_names for c in cells})
    if len(names) > 1:
        raise ValueError(f"optima: of cells with different robot joints ({'; '.join(', '.join(n) for n in names)})")
    cell = cells[0]
    return cell.joint_names, joint_units([*cell.robot_joints, cell.table_joint])


def _cycle(rec: Solution) -> float:
    if rec.evaluation is None:
        raise ValueError(f"solve record '{rec.status}' has no evaluation to plot")
    return rec.evaluation.cycle_time_s


def via_times(rec: Solution) -> np.ndarray:
    """The times (s) at which the robot's spline passes its via-points: 0, T_1, T_1 + T_2, ..., T."""
    assert rec.evaluation is not None  # a successful record
    return np.concatenate([[0.0], np.cumsum(rec.evaluation.segment_times_s)])


def plot_times(rec: Solution, with_vias: bool = False) -> np.ndarray:
    """SAMPLES uniform times over the record's own cycle [0, T] (and, if asked, its via-point times)."""
    t = np.linspace(0.0, _cycle(rec), SAMPLES)
    return np.union1d(t, via_times(rec)) if with_vias else t


def path_in_table_frame(model: CaseModel, rec: Solution, t: np.ndarray) -> np.ndarray:
    """p_TE (n, 3): the tool frame's origin in the workpiece frame T, by the plant's forward kinematics."""
    assert rec.evaluation is not None  # a successful record
    prof = profiles(model, rec.evaluation, t)
    return model.cell.in_workpiece_frame(model.cell.tool_positions(prof["q"]), prof["q4"])


def via_points_in_table_frame(model: CaseModel) -> np.ndarray:
    """The via-points (N, 3) in the workpiece frame with the table at its start."""
    return model.cell.in_workpiece_frame(model.plan.p_WV0, np.zeros(model.num_via))


def power_profiles(model: CaseModel, rec: Solution, t: np.ndarray) -> np.ndarray:
    """Electric power (n, nj + 1) of the robot's motors (Eq. 4) and of the linear unit (Eq. 7; zero for the robot
    alone)."""
    assert rec.evaluation is not None  # a successful record
    prof = profiles(model, rec.evaluation, t)
    return np.column_stack([prof["motor_power"], prof["table_power"]])


def dissipated_energy_J(t: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Integral of max(-P, 0) over t per column (trapezoid): the braking energy a non-regenerative drive burns."""
    neg = np.maximum(-np.asarray(P, dtype=float), 0.0)
    dt = np.diff(t)[:, None] if neg.ndim == 2 else np.diff(t)
    return np.sum(0.5 * (neg[1:] + neg[:-1]) * dt, axis=0)


def _legend_handles(keys, extra=()):
    return [Line2D([], [], lw=1.6, **STYLE[k]) for k in keys] + list(extra)


# ---- Fig. 2 / 7 -------------------------------------------------------------------
def energy_vs_cycle_time_figure(
    sweeps: Mapping[str, SweepResult], title: str, free: Mapping[str, Solution] | None = None
) -> Figure:
    """Total energy [J] against cycle time T [s] of each configuration's feasible optima, least energy marked:
    the free-cycle-time optimum where given (``free``, successful records), else the sweep's lowest point."""
    keys = _present(sweeps)
    fig, ax = _new_figure(7.0, 4.4, top=0.35)
    marks = {}
    for k in keys:
        pts = sweeps[k].feasible
        if not pts:
            continue
        T = np.array([p[0] for p in pts])
        E = np.array([p[1].energy_total_J for p in pts])
        order = np.argsort(T)
        ax.plot(T[order], E[order], lw=1.8, marker=".", ms=4, gid=f"energy:{k}", **STYLE[k])
        if free is not None and k in free and free[k].success:
            marks[k] = (_cycle(free[k]), free[k].energy_total_J, 3)
        else:
            i = int(np.argmin(E))
            marks[k] = (T[i], E[i], 2)
    lowest = min(marks, key=lambda k: marks[k][1]) if marks else None
    for k, (Tm, Em, digits) in marks.items():
        ax.plot(Tm, Em, marker="o", ms=8, mfc="white", mec=STYLE[k]["color"], mew=2, zorder=4)
        ax.annotate(
            f"E* = {Em:.2f} J at T = {Tm:.{digits}f} s",
            (Tm, Em),
            xytext=(12, -30) if k == lowest else (12, 22),
            textcoords="offset points",
            color=STYLE[k]["color"],
            fontsize=9,
            bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none", "alpha": 0.85},
            arrowprops={"arrowstyle": "-", "color": STYLE[k]["color"], "lw": 0.8},
        )
    ax.set_xlabel("cycle time T [s]")
    ax.set_ylabel("total energy per cycle [J]")
    fig.suptitle(title, y=1 - 0.1 / fig.get_figheight(), va="top")
    ax.grid(True, alpha=0.35)
    ax.margins(x=0.04, y=0.18)
    ax.legend(handles=_legend_handles(keys), loc="upper right")
    return fig


def plot_energy_vs_cycle_time(
    sweeps: dict[str, SweepResult], path, title: str, free: Mapping[str, Solution] | None = None
) -> Path:
    """Fig. 2 / 7: total energy against cycle time for both configurations, as a PNG at ``path``."""
    return save_png(energy_vs_cycle_time_figure(sweeps, title, free), path)


# ---- Figs. 3-4 / 8-9 --------------------------------------------------------------
def joint_profiles_figure(optima: Optima, quantity: str, title: str) -> Figure:
    """Joint speed or acceleration of every robot joint, a panel each named by its joint, in its units (rad or m
    per s, per s^2); and of the linear unit, for the redundant cell."""
    if quantity not in QUANTITIES:
        raise ValueError(f"quantity '{quantity}': expected one of {', '.join(QUANTITIES)}")
    keys = _present(optima)
    robot_key, table_key, symbol, per = QUANTITIES[quantity]
    names, units = _joints(optima, keys)
    nj = len(names)
    n = nj + 1 if "redundant" in optima else nj
    fig, grid = _new_figure(7.0, 1.85 * n + 1.0, n, 1, top=0.75, sharex=True, squeeze=False)
    axes = grid[:, 0]
    for k in keys:
        model, rec = optima[k]
        t = plot_times(rec)
        assert rec.evaluation is not None  # sample_times checked it
        prof = profiles(model, rec.evaluation, t)
        for j in range(nj):
            axes[j].plot(t, prof[robot_key][:, j], lw=1.6, gid=f"{quantity}:{k}:{j + 1}", **STYLE[k])
        if n > nj and k == "redundant":
            table = axes[nj]
            table.plot(t, prof[table_key], lw=1.6, gid=f"{quantity}:{k}:{nj + 1}", **STYLE[k])
            T, ta = _cycle(rec), rec.evaluation.accel_time_s
            assert ta is not None  # the redundant cell's table moves
            for tv, name in ((ta, "$t_a$"), (T - ta, "$T - t_a$")):
                table.axvline(tv, color="0.3", ls=":", lw=1.1)
                table.annotate(
                    name, (tv, 1.0), xycoords=("data", "axes fraction"), xytext=(3, -12), textcoords="offset points"
                )
    panels = zip(axes, (*names, TABLE_NAME)[:n], units[:n], strict=True)
    for j, (ax, name, unit) in enumerate(panels):
        ax.set_ylabel(f"${symbol}_{{{j + 1}}}$ [{unit}{per}]")
        _panel_title(ax, name)
        ax.axhline(0.0, color="0.6", lw=0.6, zorder=0)
        ax.grid(True, alpha=0.35)
    axes[-1].set_xlabel("time t [s]")
    axes[-1].set_xlim(0.0, max(_cycle(optima[k][1]) for k in keys))
    _top_legend(fig, _legend_handles(keys))
    fig.suptitle(title, y=1 - 0.1 / fig.get_figheight(), va="top")
    return fig


def plot_joint_profiles(optima, quantity: str, path, title: str) -> Path:
    """Figs. 3/4 and 8/9: joint speed ("speed") or acceleration ("acceleration") against time, as a PNG."""
    return save_png(joint_profiles_figure(optima, quantity, title), path)


# ---- Fig. 5 -----------------------------------------------------------------------
def _label_vias(ax, pts2: np.ndarray, dx: float) -> None:
    """Numbered via-point markers; points that coincide in this view share one label ("1,2,3")."""
    ax.plot(pts2[:, 0], pts2[:, 1], "o", ms=7, mfc="white", mec="k", mew=1.3, zorder=5, gid="via-points")
    groups: list[tuple[np.ndarray, list[int]]] = []
    for i, p in enumerate(pts2):
        for g in groups:
            if np.linalg.norm(g[0] - p) < 1e-6:
                g[1].append(i + 1)
                break
        else:
            groups.append((p, [i + 1]))
    for p, ids in groups:
        ax.annotate(
            ",".join(map(str, ids)),
            p,
            xytext=(dx, 5),
            textcoords="offset points",
            fontsize=9,
            fontweight="bold",
            zorder=6,
        )


def path_figure(optima: Optima, title: str) -> Figure:
    """The end-effector path in the workpiece frame: top view X-Y and side view X-Z, with the via-points."""
    keys = _present(optima)
    fig, (top, side) = _new_figure(10.0, 4.8, 1, 2, top=0.95)
    p_T = None
    for k in keys:
        model, rec = optima[k]
        p = path_in_table_frame(model, rec, plot_times(rec, with_vias=True))
        top.plot(p[:, 0], p[:, 1], lw=1.7, gid=f"path:{k}:xy", **STYLE[k])
        side.plot(p[:, 0], p[:, 2], lw=1.7, gid=f"path:{k}:xz", **STYLE[k])
        p_T = via_points_in_table_frame(model)
    assert p_T is not None  # _present gave at least one key
    _label_vias(top, p_T[:, [0, 1]], 6)
    _label_vias(side, p_T[:, [0, 2]], 6)
    top.set_aspect("equal", adjustable="datalim")
    top.set(xlabel="X [m]", ylabel="Y [m]")
    side.set(xlabel="X [m]", ylabel="Z [m]")
    _panel_title(top, "top view (X-Y)", "center", 10.5)
    _panel_title(side, "side view (X-Z)", "center", 10.5)
    for ax in (top, side):
        ax.grid(True, alpha=0.35)
        ax.margins(0.08)
    via = Line2D([], [], ls="", marker="o", mfc="white", mec="k", label="via-points (table frame)")
    _top_legend(fig, _legend_handles(keys, [via]))
    fig.suptitle(title, y=1 - 0.1 / fig.get_figheight(), va="top")
    return fig


def plot_path(optima, path, title: str) -> Path:
    """Fig. 5: the end-effector path in the table frame, top and side views, as a PNG at ``path``."""
    return save_png(path_figure(optima, title), path)


# ---- Fig. 6 / 10 ------------------------------------------------------------------
def motor_power_figure(optima: Optima, title: str, regenerative: bool) -> Figure:
    """Electric power of every robot joint's motor, a panel each, and of the linear unit; without regeneration,
    the braking energy shaded.

    The shading (gid "dissipated:<config>:<motor>") covers the robot's motors, whose energy
    (Eq. 5) counts only max(P, 0) without regeneration; the linear unit's energy is Eq. 21's
    closed-form integral of P in both cases, so its panel is not shaded.
    """
    keys = _present(optima)
    names, _ = _joints(optima, keys)
    nj = len(names)
    fig, axes = _new_figure(7.0, 2.0 * (nj + 1) + 0.5, nj + 1, 1, top=0.88, sharex=True)
    burnt: dict[str, np.ndarray] = {}
    for k in keys:
        model, rec = optima[k]
        t = plot_times(rec)
        P = power_profiles(model, rec, t)
        for j in range(nj + 1):
            axes[j].plot(t, P[:, j], lw=1.5, zorder=3, gid=f"power:{k}:{j + 1}", **STYLE[k])
        if not regenerative:
            burnt[k] = dissipated_energy_J(t, P[:, :nj])
            for j in range(nj):
                axes[j].fill_between(
                    t, P[:, j], 0.0, where=P[:, j] < 0, interpolate=True, gid=f"dissipated:{k}:{j + 1}", **SHADE
                )
    for j, (ax, name) in enumerate(zip(axes, (*(f"motor of {joint}" for joint in names), TABLE_NAME), strict=True)):
        ax.set_ylabel(f"$P_{{{j + 1}}}$ [W]")
        _panel_title(ax, name)
        ax.axhline(0.0, color="0.4", lw=0.7, zorder=2)
        ax.grid(True, alpha=0.35)
        if j < nj and burnt:  # in the panel's title line, above the data
            text = "dissipated: " + ", ".join(f"{burnt[k][j]:.2f} J ({STYLE[k]['label']})" for k in burnt)
            _panel_title(ax, text, "left", 8)
    axes[-1].set_xlabel("time t [s]")
    axes[-1].set_xlim(0.0, max(_cycle(optima[k][1]) for k in keys))
    extra = [] if regenerative else [Patch(facecolor=SHADE["color"], alpha=SHADE["alpha"])]
    handles = _legend_handles(keys, extra)
    if extra:
        handles[-1].set_label(SHADE_LABEL)
    _top_legend(fig, handles)
    fig.suptitle(title, y=1 - 0.1 / fig.get_figheight(), va="top")
    return fig


def plot_motor_power(optima, path, title: str, regenerative: bool) -> Path:
    """Figs. 6 / 10: motor electric power against time, negative power shaded without regeneration."""
    return save_png(motor_power_figure(optima, title, regenerative), path)


# ---- beyond the paper: the layout study ----------------------------------------------
UNSOLVED_COLOR = "0.85"
COLOR_SPAN = 1.5  # a heat map's colours span its least energy to this many times it (the rest saturates)


def _heat_map(fig, ax, result, E: np.ndarray, gid: str, label: str):
    """E (nx, ny) over the x-y offsets as colour, nan cells grey; the preset's own layout marked."""
    plan = result.plan
    ax.set_facecolor(UNSOLVED_COLOR)
    finite = E[np.isfinite(E)]
    lo = finite.min() if finite.size else 0.0
    hi = min(finite.max(), COLOR_SPAN * lo) if finite.size else 1.0
    mesh = ax.pcolormesh(
        plan.x_m, plan.y_m, np.ma.masked_invalid(E.T), shading="nearest", cmap="viridis", vmin=lo, vmax=hi, gid=gid
    )
    extend = "max" if finite.size and finite.max() > hi else "neither"
    fig.colorbar(mesh, ax=ax, label=label, fraction=0.05, pad=0.02, extend=extend)
    ax.plot(*plan.preset_offset_m[:2], "o", ms=9, mfc="none", mec="white", mew=2, gid=f"{gid}:preset")
    ax.set(xlabel="workpiece frame offset x [m]", ylabel="offset y [m]", aspect="equal")


def layout_figure(result) -> Figure:
    """The layout study as two heat maps over the workpiece frame's x-y offset: the redundant cell's least energy
    over the cycle time and the stroke (best stroke per cell printed on small grids), the robot alone's beside
    it; each panel's least energy starred, the preset's own layout circled."""
    plan = result.plan
    fig, (red, alone) = _new_figure(12.5, 5.6, 1, 2, top=1.0)
    fig.subplots_adjust(right=1 - 0.9 / 12.5, wspace=0.3)
    E = result.energy_J()
    least = result.least_over_stroke()
    _heat_map(fig, red, result, least, "layout:redundant", "least energy [J]")
    _heat_map(fig, alone, result, result.robot_only_energy_J(), "layout:robot_only", "least energy [J]")
    if least.size <= 100:  # the stroke of each cell's least energy
        k = np.argmin(np.where(np.isfinite(E), E, np.inf), axis=2)
        for i, j in zip(*np.nonzero(np.isfinite(least)), strict=True):
            red.text(plan.x_m[i], plan.y_m[j], f"{plan.stroke_m[k[i, j]]:.2g}", ha="center", va="center",
                     fontsize=7, color="white")  # fmt: skip
    best = result.best()
    if best is not None:
        i, j, k = best
        red.plot(plan.x_m[i], plan.y_m[j], "*", ms=16, mfc="red", mec="white", gid="layout:best")
        _panel_title(red, f"redundant cell: least {E[best]:.2f} J at H = {plan.stroke_m[k]:.2g} m (*)", "left")
    alone_best = result.best_robot_only()
    if alone_best is not None:
        i, j = alone_best
        Ea = result.robot_only_energy_J()[alone_best]
        alone.plot(plan.x_m[i], plan.y_m[j], "*", ms=16, mfc="red", mec="white", gid="layout:robot_only:best")
        _panel_title(alone, f"robot alone: least {Ea:.2f} J (*)", "left")
    handles = [
        Line2D([], [], ls="", marker="*", ms=12, mfc="red", mec="white", label="least energy of the panel"),
        Line2D([], [], ls="", marker="o", ms=8, mfc="none", mec="0.3", mew=2, label="the preset's own layout"),
        Patch(facecolor=UNSOLVED_COLOR, label="no optimum (out of reach, infeasible or failed)"),
    ]
    _top_legend(fig, handles)
    drives = plan.drives.words
    fig.suptitle(
        f"Least energy over the layout, synchronized via timing ({Path(plan.preset).stem}, {drives} drives)",
        y=1 - 0.1 / fig.get_figheight(),
        va="top",
    )
    return fig


def plot_layout(result, path) -> Path:
    """The layout study's heat maps as a PNG at ``path``."""
    return save_png(layout_figure(result), path)

"""Layout co-design, beyond the paper: where the workpiece frame sits relative to the robot's base, and the stroke H.

For each placement of a grid (the preset's ``linear_unit.workpiece_offset_m``, x and y: the workpiece frame's
origin moved from the URDF's placement along the frame's own axes) and each stroke H, the least energy of the
redundant cell over the cycle time with the synchronized via timing (the task really done in the workpiece
frame); beside it, the robot alone at each placement (its table stands still: H does not matter). The grid
spans the offsets at which the robot may reach the task (:func:`reachable_box`); :func:`solve_column` is a unit
of work for a process pool.
"""

from __future__ import annotations

import csv
import dataclasses as dc
import io
import re
from collections.abc import Sequence
from pathlib import Path
from typing import cast

import numpy as np

from drake_cell.case import Case, Drives
from drake_cell.cell.case_model import CaseModel
from drake_cell.cell.plant import Cell
from drake_cell.cell.via_plan import ViaPlan
from drake_cell.errors import DrakeCellError
from drake_cell.optimization.cycle_time_sweep import SweepRange
from drake_cell.optimization.solve import best_of_starts, default_starts, fallback_starts
from drake_cell.optimization.timing_program import TimingProblem
from drake_cell.output import write_atomic

UNREACHABLE = "unreachable"  # no solve: a via-point out of the robot's reach whatever the timing
REACH_STEP = 10  # the reachable box is found on a grid of the robot's reach / REACH_STEP
TABLE_SAMPLES = 11  # positions of the table along its stroke at which a via-point may be reached


# The layout grid's size: each placement is a solve of a second or two, so 10,000 placements are hours of two
# cores; a larger grid is a typo.
MAX_PLACEMENTS = 10_000


@dc.dataclass(frozen=True)
class LayoutGrid:
    """nx x ny placements spanning the reachable offsets, and nh strokes from half the preset's stroke to the
    rail's travel."""

    nx: int = 6
    ny: int = 6
    nh: int = 4

    def __post_init__(self):
        if min(self.nx, self.ny, self.nh) < 1:
            raise DrakeCellError(f"layout grid: expected at least 1 point per axis, got {self}")
        if self.nx * self.ny * self.nh > MAX_PLACEMENTS:
            raise DrakeCellError(
                f"layout grid {self}: {self.nx * self.ny * self.nh} placements, expected at most {MAX_PLACEMENTS}"
            )

    def __str__(self) -> str:
        return f"{self.nx}x{self.ny}x{self.nh}"

    @classmethod
    def parse(cls, text: str) -> LayoutGrid:
        """A grid from 'NXxNYxNH', e.g. '9x9x4'."""
        m = re.fullmatch(r"\s*(\d+)\s*x\s*(\d+)\s*x\s*(\d+)\s*", text)
        if not m:
            raise DrakeCellError(f"layout grid '{text}': expected NXxNYxNH, e.g. 9x9x4")
        return cls(*(int(g) for g in m.groups()))

    def strokes(self, cell: Cell) -> np.ndarray:
        """The strokes H (m): from half the preset's to the rail's upper limit."""
        H = cell.config.linear_unit.stroke_m
        return np.linspace(H / 2, cell.table_joint.position_upper_limits()[0], self.nh)


DEFAULT_GRID = LayoutGrid()


def placed_cell(cell: Cell, offset_xy: tuple[float, float], stroke_m: float) -> Cell:
    """The cell with the workpiece frame's offset (x, y) m (its z kept) and a table stroke of H m."""
    z = cell.config.linear_unit.workpiece_offset_m[2]
    return cell.with_changes(
        {
            "linear_unit.workpiece_offset_m": [float(offset_xy[0]), float(offset_xy[1]), z],
            "linear_unit.stroke_m": float(stroke_m),
        }
    )


def might_reach(plan: ViaPlan, shifts_W: np.ndarray, stroke_m: float) -> np.ndarray:
    """Whether the synchronized via timing may reach every via-point with the workpiece frame shifted by each
    of shifts_W (n, 3) in the world and a stroke H, (n,) bool: the first via-point with the table at its start,
    the last at its end, each other one at some table position on the stroke. A necessary condition, checked
    before a solve."""
    q4 = np.linspace(0.0, stroke_m, TABLE_SAMPLES)
    moved = plan.on_table[:, None] * plan.axis_W  # (N, 3)
    p = (
        plan.p_WV0[None, None]
        + plan.on_table[None, None, :, None] * shifts_W[:, None, None]
        + q4[None, :, None, None] * moved[None, None]
    )  # (n, samples, N, 3)
    excess, _ = plan.kinematics.reach_excess(p.reshape(-1, 3))
    ok = excess.reshape(p.shape[:3]) <= 0
    return ok[:, 0, 0] & ok[:, -1, -1] & ok[:, :, 1:-1].any(axis=1).all(axis=1)  # pyright: ignore[reportArgumentType]  # any: (n, N - 2)


def reachable_box(cell: Cell, strokes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The ranges (2,) of the workpiece frame's x and y offsets at which :func:`might_reach` holds for some
    stroke, searched on a grid (through the preset's own offset) of the robot's reach / REACH_STEP about the
    offset that centres the task on the robot's base."""
    plan = CaseModel.build(cell, Case(via_timing="synchronized")).plan
    R = cell.X_WT0.rotation().matrix()  # the offset is along the workpiece frame's axes
    r = plan.kinematics.reach_scale_m
    on = plan.p_WV0[plan.on_table]
    o = np.asarray(cell.config.linear_unit.workpiece_offset_m, dtype=float)
    centre = o + R.T @ (cell.X_WB.translation() - on.mean(axis=0))
    half = r + strokes.max() + np.linalg.norm(on - on.mean(axis=0), axis=1).max()
    step = r / REACH_STEP
    x, y = (
        o[i]
        + step * np.arange(np.floor((centre[i] - o[i] - half) / step), np.ceil((centre[i] - o[i] + half) / step) + 1)
        for i in range(2)
    )
    d = np.stack(np.meshgrid(x, y, indexing="ij"), axis=-1).reshape(-1, 2)
    shifts = (np.column_stack([d, np.full(len(d), o[2])]) - o) @ R.T
    ok = np.any([might_reach(plan, shifts, H) for H in strokes], axis=0)
    if not ok.any():
        raise DrakeCellError("layout: the robot reaches the task at no placement of the workpiece frame")
    return np.array([d[ok, 0].min(), d[ok, 0].max()]), np.array([d[ok, 1].min(), d[ok, 1].max()])


@dc.dataclass(frozen=True)
class Optimum:
    """A placement's free-cycle-time optimum: its status, energy (J) and cycle time (s) (nan unless optimal), and
    which end of the cycle-time range it lies at (Solution.at_bound; None inside it)."""

    status: str
    energy_J: float = np.nan
    cycle_time_s: float = np.nan
    at_bound: str | None = None


def least_energy(
    model: CaseModel, sweep_range: SweepRange, neighbours: Sequence[np.ndarray] = ()
) -> tuple[Optimum, np.ndarray | None]:
    """The free-cycle-time optimum of a placed cell and its decision vector (None unless optimal), from the chord
    and centripetal guesses at the first of optimize's default start times (a quarter into the range), and from
    the optima of its ``neighbours`` (decision vectors of the neighbouring placements). Where a guess fails, the
    placement is one where the start matters (near the edge of the reach, where the guesses' via-points leave
    it): there optimize's other starts follow too (solve.fallback_starts). (There, both guesses may also end on
    the same local optimum far above the neighbours': paper_calibrated, regenerative, offset (-0.479, -0.432) m,
    H = 0.8 m: 24.86 J at 3.75 s from both, 16.15 J at 2.61 s from a neighbour's optimum.)"""
    lo, hi = sweep_range.t_to, sweep_range.t_from
    problem = TimingProblem(model, cycle_time_range=(lo, hi))
    # The first two of optimize's starts, by their names: the fallback's spread of starts then skips them.
    first = [problem.solve(x0, "snopt", name) for name, x0 in list(default_starts(model, None, (lo, hi)).items())[:2]]
    starts = {f"neighbour {k + 1}": x for k, x in enumerate(neighbours)}
    if not all(s.success for s in first):
        starts.update(fallback_starts(problem, first, "snopt"))
    s = best_of_starts(problem, starts, solved=first)
    if not s.success:
        return Optimum(s.status.value), None
    assert s.evaluation is not None  # a successful solve
    e = s.evaluation
    return Optimum(s.status.value, e.energy_total_J, e.cycle_time_s, s.at_bound), model.vector(s.timing)


def solve_column(
    preset: str, drives: Drives, x: float, ys: np.ndarray, strokes: np.ndarray | list[float], sweep_range: SweepRange
) -> tuple[list[list[Optimum]], list[Optimum]]:
    """The redundant cell's optima at the placements (x, y) for each y and stroke, (ny, nh), and the robot
    alone's, (ny,) (a unit of work for a process pool). A placement's neighbours (least_energy) are the last
    optima at the previous y with the same stroke and at the previous stroke with the same y."""
    cell = Cell.from_yaml(preset)
    redundant, robot = [], []
    below: dict[int, np.ndarray] = {}  # per stroke, the last optimum along y
    robot_below: list[np.ndarray] = []
    for y in ys:
        row, left = [], None
        for h, H in enumerate(strokes):
            model = CaseModel.build(placed_cell(cell, (x, y), H), Case(drives=drives, via_timing="synchronized"))
            if not might_reach(model.plan, np.zeros((1, 3)), H)[0]:
                row.append(Optimum(UNREACHABLE))
                continue
            near = [v for v in (below.get(h), left) if v is not None]
            optimum, x_opt = least_energy(model, sweep_range, near)
            row.append(optimum)
            if x_opt is not None:
                below[h] = left = x_opt
        redundant.append(row)
        try:  # the robot alone's via-points are fixed: out of reach is found by building its model
            alone = CaseModel.build(
                placed_cell(cell, (x, y), cell.config.linear_unit.stroke_m),
                Case(robot_only=True, drives=drives, via_timing="paper"),
            )
        except DrakeCellError:
            robot.append(Optimum(UNREACHABLE))
            continue
        optimum, x_opt = least_energy(alone, sweep_range, robot_below[-1:])
        robot.append(optimum)
        if x_opt is not None:
            robot_below.append(x_opt)
    return redundant, robot


@dc.dataclass(frozen=True)
class LayoutPlan:
    """The grid of a layout study: the preset and drives, the x and y offsets and the strokes (m), and the
    preset's own offset and stroke."""

    preset: str
    drives: Drives
    x_m: np.ndarray
    y_m: np.ndarray
    stroke_m: np.ndarray
    preset_offset_m: np.ndarray  # (3,)
    preset_stroke_m: float

    @classmethod
    def of(cls, preset: str, drives: Drives, grid: LayoutGrid) -> LayoutPlan:
        """The grid over the reachable offsets of a preset (its cell built here, once)."""
        cell = Cell.from_yaml(preset)
        strokes = grid.strokes(cell)
        (x0, x1), (y0, y1) = reachable_box(cell, strokes)
        lu = cell.config.linear_unit
        return cls(
            preset,
            drives,
            np.linspace(x0, x1, grid.nx),
            np.linspace(y0, y1, grid.ny),
            strokes,
            np.asarray(lu.workpiece_offset_m, dtype=float),
            lu.stroke_m,
        )

    def units(self) -> Sequence[tuple[str, Drives, float, np.ndarray, np.ndarray | list[float]]]:
        """The arguments of :func:`solve_column` (but the sweep range) of each column, then of the preset's own
        layout."""
        own = (
            self.preset,
            self.drives,
            self.preset_offset_m[0],
            self.preset_offset_m[1:2],
            [self.preset_stroke_m],
        )
        return [(self.preset, self.drives, x, self.y_m, self.stroke_m) for x in self.x_m] + [own]

    def result(self, columns: list) -> LayoutResult:
        """The study from the results of :meth:`units`, in order."""
        (own_redundant, own_robot) = columns[-1]
        return LayoutResult(
            self, [c[0] for c in columns[:-1]], [c[1] for c in columns[:-1]], own_redundant[0][0], own_robot[0]
        )


@dc.dataclass(frozen=True)
class LayoutResult:
    """The layout study: its plan, the redundant cell's optima (nx, ny, nh), the robot alone's (nx, ny), and
    both at the preset's own layout."""

    plan: LayoutPlan
    redundant: list[list[list[Optimum]]]
    robot_only: list[list[Optimum]]
    preset_redundant: Optimum
    preset_robot_only: Optimum

    def energy_J(self) -> np.ndarray:
        """The redundant cell's least energy (nx, ny, nh), nan where none."""
        return np.array([[[o.energy_J for o in row] for row in col] for col in self.redundant])

    def robot_only_energy_J(self) -> np.ndarray:
        """The robot alone's least energy (nx, ny), nan where none."""
        return np.array([[o.energy_J for o in col] for col in self.robot_only])

    def least_over_stroke(self) -> np.ndarray:
        """The redundant cell's least energy over the strokes (nx, ny), nan where none."""
        E = self.energy_J()
        return np.where(np.isfinite(E).any(axis=2), np.min(np.where(np.isfinite(E), E, np.inf), axis=2), np.nan)

    def best(self) -> tuple[int, int, int] | None:
        """The grid indices (i, j, k) of the redundant cell's least energy (None if no optimum)."""
        return cast("tuple[int, int, int] | None", _argmin(self.energy_J()))  # energy_J is (nx, ny, nh)

    def best_robot_only(self) -> tuple[int, int] | None:
        """The grid indices (i, j) of the robot alone's least energy (None if no optimum)."""
        return cast("tuple[int, int] | None", _argmin(self.robot_only_energy_J()))  # (nx, ny)

    def at_bound_count(self) -> int:
        """How many of the redundant cell's optima lie at an end of the cycle-time range."""
        return sum(o.at_bound is not None for col in self.redundant for row in col for o in row)

    def status_counts(self) -> dict[str, int]:
        """How many of the redundant cell's grid points ended in each status."""
        statuses = [o.status for col in self.redundant for row in col for o in row]
        return {s: statuses.count(s) for s in sorted(set(statuses))}


def _argmin(E: np.ndarray) -> tuple[int, ...] | None:
    if not np.isfinite(E).any():
        return None
    return tuple(int(v) for v in np.unravel_index(np.nanargmin(E), E.shape))


def layout_csv(result: LayoutResult) -> str:
    """Every grid point as CSV: configuration, x and y offsets, stroke, status, energy, cycle time, and the end of
    the cycle-time range an optimum lies at (empty inside it)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(("configuration", "x_m", "y_m", "stroke_m", "status", "energy_J", "cycle_time_s", "at_bound"))
    plan = result.plan
    for i, x in enumerate(plan.x_m):
        for j, y in enumerate(plan.y_m):
            for k, H in enumerate(plan.stroke_m):
                o = result.redundant[i][j][k]
                w.writerow(
                    (
                        "redundant",
                        f"{x:.6g}",
                        f"{y:.6g}",
                        f"{H:.6g}",
                        o.status,
                        f"{o.energy_J:.9g}",
                        f"{o.cycle_time_s:.6g}",
                        o.at_bound or "",
                    )
                )
            o = result.robot_only[i][j]
            w.writerow(
                (
                    "robot_only",
                    f"{x:.6g}",
                    f"{y:.6g}",
                    "",
                    o.status,
                    f"{o.energy_J:.9g}",
                    f"{o.cycle_time_s:.6g}",
                    o.at_bound or "",
                )  # fmt: skip
            )
    return buf.getvalue()


def write_layout(result: LayoutResult, folder: Path) -> None:
    """layout.csv and the heat map layout.png into ``folder``."""
    from drake_cell.render import figures

    write_atomic(Path(folder) / "layout.csv", layout_csv(result))
    figures.plot_layout(result, Path(folder) / "layout.png")

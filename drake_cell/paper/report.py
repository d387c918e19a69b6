"""results/summary.json, results/REPORT.md and results/index.html from a reproduce run.

Every number in the report is read from the run's results (the same values as
summary.json); nothing is typed in but the paper's own published numbers.
"""

from __future__ import annotations

import html
import json
import math
from collections.abc import Sequence
from pathlib import Path

from drake_cell.cell.config import get_field, load_config
from drake_cell.cell.plant import Cell
from drake_cell.optimization.solution import Solution
from drake_cell.output import write_atomic, write_json
from drake_cell.paper.calibrate import UNKNOWNS
from drake_cell.paper.claims import all_claims
from drake_cell.paper.layout import LayoutResult, Optimum
from drake_cell.paper.published import PAPER_OPTIMA
from drake_cell.paper.study import CASES, CONFIGS, CaseResult
from drake_cell.render.export import joint_units

CONFIG_NAMES = {"robot_only": "robot alone", "redundant": "redundant cell"}
FIGURES = (
    ("energy_vs_cycle_time.png", "Energy against cycle time (Fig. 2 / 7)"),
    ("joint_speed.png", "Joint speeds of the optima (Fig. 3 / 8)"),
    ("joint_acceleration.png", "Joint accelerations of the optima (Fig. 4 / 9)"),
    ("path.png", "End-effector path in the workpiece frame (Fig. 5)"),
    ("motor_power.png", "Motor power of the optima (Fig. 6 / 10)"),
)
TYPOS = (
    ("Eq. 7 (and Eq. 10)", "f_v and F_c where f_v^2 and F_c^2 belong (R/k_t^2 (f_v qd + F_c)^2 expanded)",
     "with Table 2's f_v = 1e-3 and F_c = 0.02 both terms are below 1e-4 J: no visible change"),
    ("Eqs. 11-12", "the integral of qd (and qdd) where the integral of its square is meant",
     "notation only: Eq. 13 uses the squares"),
    ("Eq. 19", "the deceleration phase's cosine measured from 0, not from T - t_a",
     "as printed the table does not stop at H at T; measured from T - t_a it does (tested)"),
    ("Eq. 21", "the acceleration term lacks pi^2, and the F_c term an F_c^2",
     "the table's acceleration energy is pi^2 = 9.87 times the printed one (see the printed-Eq. 21 rows)"),
    ("Table 1", "peak motor torque in N", "a torque: N m"),
)  # fmt: skip


def _entry(rec) -> dict:
    if not rec.success:
        return {"status": rec.status.value, "detail": rec.detail, "energy_J": None, "cycle_time_s": None}
    e = rec.evaluation
    return {
        "status": rec.status.value,
        "energy_J": e.energy_total_J,
        "cycle_time_s": e.cycle_time_s,
        "at_bound": rec.at_bound,
        "energy_robot_J": e.energy_robot_J,
        "energy_table_J": e.energy_table_J,
        "accel_ratio": None if e.accel_time_s is None else e.accel_time_s / e.cycle_time_s,
        "joint_range": {"min": e.joint_range[0].tolist(), "max": e.joint_range[1].tolist()},
        "beyond_position_limits": e.outside_position_limits.tolist(),
    }


def _cycle_time(entry: dict) -> str:
    """An optimum's cycle time (s, 3 decimals) in a table, and where it ends at its range's bound, which."""
    at = entry.get("at_bound")
    return _num(entry["cycle_time_s"], 3) + (f" (at the range's {at} bound)" if at else "")


def _identified(relative_error: float) -> str:
    """How well a fit identifies an unknown whose standard error is this fraction of its range."""
    if relative_error < 0.1:
        return f"identified (+- {100 * relative_error:.0f} % of its range)"
    if relative_error < 0.3:
        return f"weakly identified (+- {100 * relative_error:.0f} % of its range)"
    return f"not identified (+- {100 * relative_error:.0f} % of its range)"


def _pct(ours: float | None, paper: float) -> str:
    """The relative difference in % to one decimal (one that rounds to zero reads +0.0, never -0.0)."""
    return "n/a" if ours is None else f"{round(100 * (ours / paper - 1), 1) + 0.0:+.1f} %"


def _num(v: float | None, digits: int) -> str:
    return "n/a" if v is None else f"{v:.{digits}f}"


VARIANTS: dict[str | None, str] = {
    "printed_eq21": " (printed Eq. 21)",
    "synchronized": " (synchronized)",
}  # redundant-cell rows


def headline_rows(summary: dict, preset: str, variant: str | None = None) -> list[str]:
    """Markdown rows of the headline table: paper, ours and the relative difference; a variant (a key of
    VARIANTS) gives the redundant cell's rows with the printed Eq. 21 or the synchronized via timing."""
    rows = []
    numbers = {
        None: lambda: summary[preset],
        "printed_eq21": lambda: summary["printed_eq21"][preset],
        "synchronized": lambda: summary[preset]["synchronized"],
    }[variant]()
    for (case, config), (E, T) in PAPER_OPTIMA.items():
        if variant and config != "redundant":
            continue
        s = numbers[case][config]
        label = f"{preset}{VARIANTS.get(variant, '')}"
        rows.append(
            f"| {label} | {CASES[case].words} | {CONFIG_NAMES[config]} | {E:g} | {_num(s['energy_J'], 2)} | "
            f"{_pct(s['energy_J'], E)} | {T:g} | {_cycle_time(s)} | {_pct(s['cycle_time_s'], T)} |"
        )
    return rows


def _claims(results: dict[str, CaseResult]) -> list:
    """The claims of the text on the results of both cases (with one via timing)."""
    return all_claims(
        {c: r.sweeps for c, r in results.items()},
        {c: r.optima for c, r in results.items()},
        {c: r.table_regenerated_J for c, r in results.items()},
    )


def _claims_json(claims: list) -> list[dict]:
    return [{"key": k.key, "claim": k.text, "holds": bool(k.holds), "numbers": k.numbers} for k in claims]


def _misses(result: CaseResult) -> list[float] | None:
    return None if result.via_miss_mm is None else result.via_miss_mm.tolist()


def write_outputs(
    out: Path,
    results: dict[tuple[str, str], CaseResult],
    printed: dict,
    wall_s: float,
    layout: LayoutResult | None = None,
    shared_bus: dict[str, dict[str, Solution]] | None = None,
) -> dict:
    """summary.json, REPORT.md and index.html of a reproduce run (with the synchronized via timing where the
    results have it, the layout study and the shared DC bus's optima per preset and configuration if given)."""
    presets = sorted({p for p, _ in results}, key=lambda p: p != "paper_calibrated")
    summary: dict = {}
    claims, synchronized_claims = {}, {}
    for p in presets:
        summary[p] = {c: {g: _entry(results[(p, c)].optima[g]) for g in CONFIGS} for c in CASES}
        for c in CASES:
            for g in CONFIGS:
                summary[p][c][g]["within_position_limits"] = _entry(results[(p, c)].within_limits[g])
        claims[p] = _claims({c: results[(p, c)] for c in CASES})
        summary.setdefault("claims", {})[p] = _claims_json(claims[p])
        summary[p]["paper_timing_via_miss_mm"] = {c: _misses(results[(p, c)]) for c in CASES}
        sync = {c: r for c in CASES if (r := results[(p, c)].synchronized) is not None}
        if len(sync) == len(CASES):
            summary[p]["synchronized"] = {c: {"redundant": _entry(r.optima["redundant"])} for c, r in sync.items()}
            summary[p]["synchronized_via_miss_mm"] = {c: _misses(r) for c, r in sync.items()}
            synchronized_claims[p] = _claims(sync)
            summary.setdefault("claims_synchronized", {})[p] = _claims_json(synchronized_claims[p])
        if shared_bus and p in shared_bus:
            summary[p]["shared_bus"] = {g: _entry(shared_bus[p][g]) for g in CONFIGS}
    if printed:
        summary["printed_eq21"] = {
            "paper_literal": {c: {"redundant": _entry(v["redundant"])} for c, v in printed.items()}
        }
    if layout is not None:
        summary["layout"] = layout_summary(layout)
    summary["reproduce_wall_s"] = wall_s
    write_json(out / "summary.json", summary)
    write_atomic(out / "REPORT.md", report_markdown(summary, results, claims, presets, synchronized_claims))
    write_atomic(out / "index.html", index_html(results, presets, layout is not None, tuple(shared_bus or ())))
    return summary


def _optimum_json(o: Optimum) -> dict:
    return {
        "status": o.status,
        "energy_J": _finite(o.energy_J),
        "cycle_time_s": _finite(o.cycle_time_s),
        "at_bound": o.at_bound,
    }


def _finite(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def layout_summary(layout: LayoutResult) -> dict:
    """The layout study as plain data: the grid, every optimum, the least energies and the preset's own layout."""
    plan = layout.plan
    out = {
        "preset": Path(plan.preset).stem,
        "drives": plan.drives.value,
        "via_timing": "synchronized",
        "x_m": plan.x_m.tolist(),
        "y_m": plan.y_m.tolist(),
        "stroke_m": plan.stroke_m.tolist(),
        "redundant": [[[_optimum_json(o) for o in row] for row in col] for col in layout.redundant],
        "robot_only": [[_optimum_json(o) for o in col] for col in layout.robot_only],
        "status_counts": layout.status_counts(),
        "at_bound_count": layout.at_bound_count(),
        "preset_layout": {
            "x_m": float(plan.preset_offset_m[0]),
            "y_m": float(plan.preset_offset_m[1]),
            "stroke_m": plan.preset_stroke_m,
            "redundant": _optimum_json(layout.preset_redundant),
            "robot_only": _optimum_json(layout.preset_robot_only),
        },
        "best": None,
        "best_robot_only": None,
    }
    best = layout.best()
    if best is not None:
        i, j, k = best
        o = layout.redundant[i][j][k]
        out["best"] = {
            "x_m": float(plan.x_m[i]),
            "y_m": float(plan.y_m[j]),
            "stroke_m": float(plan.stroke_m[k]),
            **_optimum_json(o),
            "robot_only": _optimum_json(layout.robot_only[i][j]),
            "saving_vs_preset_layout": _finite(1 - o.energy_J / layout.preset_redundant.energy_J),
        }
    alone = layout.best_robot_only()
    if alone is not None:
        i, j = alone
        out["best_robot_only"] = {
            "x_m": float(plan.x_m[i]),
            "y_m": float(plan.y_m[j]),
            **_optimum_json(layout.robot_only[i][j]),
        }
    return out


def _mm(v: float) -> str:
    """A position to 3 decimals (mrad or mm), without a sign on zero."""
    return f"{round(v, 3) + 0.0:.3f}"


def joint_ranges_head(cell: Cell) -> list[str]:
    """The joint ranges' section up to its table's rows: its title, its text with the URDF's limits of the cell's
    robot joints, and the table's header, a column per joint named by the joint, in its unit (rad or m)."""
    names, units = cell.joint_names, joint_units(cell.robot_joints)
    limits = zip(names, *cell.position_limits, units, strict=True)
    columns = " | ".join(f"{name} [{unit}]" for name, unit in zip(names, units, strict=True))
    return [
        "",
        "## Joint ranges at the optima",
        "",
        "Lowest .. highest position of each joint over the cycle (exact: at the segment ends and where its "
        "velocity changes sign). Eq. 22, like the paper, has no position constraint; the URDF's limits are "
        + ", ".join(f"{name} {lo:g} .. {hi:g} {unit}" for name, lo, hi, unit in limits)
        + " (the quill's stroke is assumed, not from the paper). A joint beyond them is in bold.",
        "",
        f"| preset | drives | configuration | {columns} |",
        "| --- " * (3 + len(names)) + "|",
    ]


def joint_range_rows(summary: dict, preset: str, units: Sequence[str]) -> list[str]:
    """Markdown rows of the joint ranges at the optima, each joint's beyond its URDF limits in bold (in its unit
    of ``units``, rad or m)."""
    rows = []
    for case in CASES:
        for config in CONFIGS:
            s = summary[preset][case][config]
            if s["status"] != "optimal":
                continue
            lo, hi, beyond = s["joint_range"]["min"], s["joint_range"]["max"], s["beyond_position_limits"]
            cells = [
                f"**{_mm(a)} .. {_mm(b)} ({d:.3f} {u} beyond)**" if d > 0 else f"{_mm(a)} .. {_mm(b)}"
                for a, b, d, u in zip(lo, hi, beyond, units, strict=True)
            ]
            rows.append(f"| {preset} | {CASES[case].words} | {CONFIG_NAMES[config]} | " + " | ".join(cells) + " |")
    return rows


def within_limits_rows(summary: dict, preset: str) -> list[str]:
    """Markdown rows of the optima within the position limits beside the paper's problem's."""
    rows = []
    for case in CASES:
        for config in CONFIGS:
            s = summary[preset][case][config]
            w = s["within_position_limits"]
            rows.append(
                f"| {preset} | {CASES[case].words} | {CONFIG_NAMES[config]} | {_num(s['energy_J'], 2)} | "
                f"{_cycle_time(s)} | {_num(w['energy_J'], 2)} | {_cycle_time(w)} | "
                f"{_pct(w['energy_J'], s['energy_J']) if s['energy_J'] else 'n/a'} |"
            )
    return rows


MET_MM = 0.5  # a via-point the tool passes within this distance counts as met


def _listing(numbers: Sequence[object]) -> str:
    """1, 2 and 3."""
    words = [str(k) for k in numbers]
    return " and ".join([", ".join(words[:-1]), words[-1]]) if len(words) > 1 else "".join(words)


def via_miss_section(summary: dict, presets: list[str]) -> list[str]:
    """The paper's via timing in the workpiece frame: how far the redundant cell's tool passes from each
    via-point at its time, the synchronized via timing's largest miss, and what they mean for a pick and place."""
    rows = [(p, c) for p in presets for c in CASES if summary[p]["paper_timing_via_miss_mm"][c] is not None]
    if not rows:
        return []
    sync = all("synchronized" in summary[p] for p in presets)
    n = len(summary[rows[0][0]]["paper_timing_via_miss_mm"][rows[0][1]])
    lines = [
        "",
        "## The task in the workpiece frame",
        "",
        "How far the redundant cell's tool frame is, by the plant's forward kinematics, from each via-point at "
        "that via-point's time (the via-points ride on the table, in the workpiece frame), at the free-cycle-time "
        "optimum with the paper's via timing"
        + (", and the largest over all via-points with the synchronized one" if sync else "")
        + ":",
        "",
        "| preset | drives | "
        + " | ".join(f"via {k + 1} [mm]" for k in range(n))
        + (" | synchronized: largest [mm] |" if sync else " |"),
        "| --- | --- | " + " | ".join("---" for _ in range(n)) + (" | --- |" if sync else " |"),
    ]
    for p, c in rows:
        miss = summary[p]["paper_timing_via_miss_mm"][c]
        cells = " | ".join(f"{m:.1f}" for m in miss)
        extra = ""
        if sync:
            s = summary[p]["synchronized_via_miss_mm"][c]
            extra = " | n/a |" if s is None else f" | {max(s):.2g} |"
        lines.append(f"| {p} | {CASES[c].words} | {cells}" + (extra or " |"))
    misses = [summary[p]["paper_timing_via_miss_mm"][c] for p, c in rows]
    met = [k + 1 for k in range(n) if all(m[k] <= MET_MM for m in misses)]
    missed = [k + 1 for k in range(n) if k + 1 not in met]
    if not missed:
        return lines
    worst = max(max(m) for m in misses)
    least = min(min(m[k - 1] for k in missed) for m in misses)
    text = (
        f"With the paper's via timing the redundant cell meets via-points {_listing(met) or 'none'} "
        f"(within {MET_MM:g} mm) and passes {least:.0f} to {worst:.0f} mm away from where via-points "
        f"{_listing(missed)} are on the workpiece. In the paper's task the first and the last via-points are the "
        "pick and the place on the workpiece, the ones between them the way up from the one and down onto the "
        f"other: at the optimum the part leaves its seat and reaches the next one swept up to {worst:.0f} mm "
        "sideways, through whatever stands beside the seats (fixtures, neighbouring parts), so the paper's "
        "optimum is not a pick and place the cell could run as it is."
    )
    if sync:
        energy = {p: {c: summary[p][c]["redundant"]["energy_J"] for c in CASES} for p in presets}
        synced = {p: {c: summary[p]["synchronized"][c]["redundant"]["energy_J"] for c in CASES} for p in presets}
        costs = [f"{p}, {CASES[c].words}: {_pct(synced[p][c], energy[p][c])}" for p, c in rows]
        largest = max(max(summary[p]["synchronized_via_miss_mm"][c] or [0.0]) for p, c in rows)
        text += (
            f" The synchronized via timing passes every via-point (largest miss {largest:.2g} mm), for this much "
            "more energy at the redundant cell's optimum: " + "; ".join(costs) + "."
        )
    return lines + ["", text]


def _span(values: list[float], fmt: str) -> str:
    """'a' or 'a to b' (lowest to highest)."""
    lo, hi = fmt.format(min(values)), fmt.format(max(values))
    return lo if lo == hi else f"{lo} to {hi}"


def drives_section(summary: dict, presets: list[str]) -> list[str]:
    """The three kinds of drive side by side at their free-cycle-time optima (the paper's via timing), and what
    the shared DC bus saves against per-drive braking resistors and leaves against full regeneration."""
    presets = [p for p in presets if "shared_bus" in summary[p]]
    if not presets:
        return []
    kinds = ("regen", "shared_bus", "non_regen")
    lines = [
        "",
        "## Three kinds of drive: a shared DC bus (beyond the paper)",
        "",
        "The free-cycle-time optima (via timing `paper`) with regenerative drives, non-regenerative drives on a "
        "shared DC bus (`--drives shared-bus`: one axis's braking feeds the others before the braking resistor, "
        "E = the integral of max(sum of every drive's power, the table's included, 0)) and per-drive braking "
        "resistors (the paper's non-regenerative case: each robot drive burns its own braking energy; the "
        "table's energy is Eq. 21, which credits its braking). The bus's optima are in "
        "`<preset>/shared_bus/`.",
        "",
        "| preset | configuration | regenerative E [J] | T [s] | shared bus E [J] | T [s] | per-drive E [J] | T [s] "
        "| bus against per-drive | bus against regenerative |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    saved, left, recovered = [], [], []
    for p in presets:
        for g in CONFIGS:
            e = {k: summary[p][k][g] for k in kinds}
            E = {k: e[k]["energy_J"] for k in kinds}
            cells = " | ".join(f"{_num(E[k], 2)} | {_cycle_time(e[k])}" for k in kinds)
            lines.append(
                f"| {p} | {CONFIG_NAMES[g]} | {cells} | {_pct(E['shared_bus'], E['non_regen'])} | "
                f"{_pct(E['shared_bus'], E['regen'])} |"
            )
            if None not in E.values():
                saved.append(100 * (1 - E["shared_bus"] / E["non_regen"]))
                left.append(100 * (E["shared_bus"] / E["regen"] - 1))
                recovered.append(100 * (E["non_regen"] - E["shared_bus"]) / (E["non_regen"] - E["regen"]))
    if not saved:
        return lines
    return lines + [
        "",
        f"On the shared bus the optimum needs {_span(saved, '{:.1f}')} % less energy than with per-drive braking "
        f"resistors and still {_span(left, '{:.1f}')} % more than with fully regenerative drives: the bus "
        f"recovers {_span(recovered, '{:.0f}')} % of what the braking resistors lose against regeneration (what "
        "one axis brakes while no other draws still goes to the resistor).",
    ]


def layout_section(layout: dict) -> list[str]:
    """The layout study: the heat maps, the grid, the best placement and what it saves against the preset's own."""
    x, y, H = layout["x_m"], layout["y_m"], layout["stroke_m"]
    spacing = " x ".join(f"{(v[-1] - v[0]) / (len(v) - 1):.3f}" if len(v) > 1 else "-" for v in (x, y))
    counts = ", ".join(f"{n} {status}" for status, n in layout["status_counts"].items())
    own = layout["preset_layout"]
    lines = [
        "",
        "## Where to put the workpiece: layout co-design (beyond the paper)",
        "",
        "![Least energy over the workpiece frame's placement](layout/layout.png)",
        "",
        f"The redundant cell's least energy over the cycle time ({layout['preset']}, {layout['drives']} drives, "
        f"synchronized via timing: the task done in the workpiece frame) at each placement of the workpiece frame "
        f"(`linear_unit.workpiece_offset_m`) on a {len(x)} x {len(y)} grid of x-y offsets, {x[0]:.3f} .. "
        f"{x[-1]:.3f} m by {y[0]:.3f} .. {y[-1]:.3f} m (spacing {spacing} m: the box of the offsets at which the "
        f"robot may reach the task), and each stroke H in {', '.join(f'{h:.3g}' for h in H)} m; beside it the robot "
        f"alone at each placement. Each point is one free-cycle-time solve (the chord and centripetal starts at "
        f"one cycle time; where one of them fails, from its neighbours' optima in the grid too) after a reach "
        f"check; of the redundant cell's {sum(layout['status_counts'].values())} "
        f"points: {counts}; of its optima {layout['at_bound_count']} at an end of the cycle-time range "
        f"(layout.csv's at_bound). Every point is in [layout/layout.csv](layout/layout.csv); `drake-cell reproduce "
        "--layout-grid NXxNYxNH` runs a denser grid.",
        "",
    ]
    best, ref = layout["best"], own["redundant"]
    if best is None:
        return lines + ["No placement of the grid has an optimum."]
    energies = [o["energy_J"] for col in layout["redundant"] for row in col for o in row if o["energy_J"] is not None]
    lines += [
        f"The grid's optima range from {min(energies):.2f} to {max(energies):.2f} J. Each is one local solve on the "
        "preset's elbow branch, each revolute joint turning the short way from one via-point to the next.",
        "",
    ]
    text = (
        f"Best placement of the grid: offset ({best['x_m']:.3f}, {best['y_m']:.3f}) m, H = {best['stroke_m']:.3g} m: "
        f"{best['energy_J']:.2f} J at T = {best['cycle_time_s']:.3f} s"
    )
    if ref["energy_J"] is not None:
        text += (
            f", against {ref['energy_J']:.2f} J at T = {ref['cycle_time_s']:.3f} s at the preset's own layout "
            f"(offset ({own['x_m']:.3f}, {own['y_m']:.3f}) m, H = {own['stroke_m']:.3g} m, the same solve): "
            f"{100 * best['saving_vs_preset_layout']:.1f} % less energy"
        )
    alone, alone_best, alone_own = best["robot_only"], layout["best_robot_only"], own["robot_only"]
    needs = [f"{alone['energy_J']:.2f} J there"] if alone["energy_J"] is not None else []
    if alone_own["energy_J"] is not None:
        needs.append(f"{alone_own['energy_J']:.2f} J at the preset's layout")
    if alone_best is not None:
        needs.append(
            f"{alone_best['energy_J']:.2f} J at its own best placement of the grid "
            f"({alone_best['x_m']:.3f}, {alone_best['y_m']:.3f}) m"
        )
    text += ". The robot alone " + (
        "" if alone["energy_J"] is not None else f"has no optimum there ({alone['status']}); it "
    )
    text += f"needs {_listing(needs)}." if needs else "has no optimum on the grid."
    return lines + [text, ""]


def report_markdown(
    summary: dict, results: dict, claims: dict, presets: list[str], synchronized_claims: dict | None = None
) -> str:
    lines = [
        "# drake-cell: reproduction of Boscariol & Richiedei (2019)",
        "",
        f"Produced by `make reproduce` (`drake-cell reproduce`) in {summary['reproduce_wall_s']:.1f} s wall time. "
        "Every number below was printed by this run into `summary.json`; the paper's are its published ones.",
        "",
        "## The eight headline numbers",
        "",
        "Least energy over the cycle time (free-cycle-time optimum, via timing `paper`) and its cycle time. "
        "The table's energy is the corrected Eq. 21 unless marked."
        + (
            " Rows marked (synchronized): the redundant cell with the synchronized via timing (each via-point "
            "reached where the table is at its time: the task done in the workpiece frame); the robot alone's "
            "table stands still, so its optimum is the same with either via timing."
            if any("synchronized" in summary[p] for p in presets)
            else ""
        ),
        "",
        "| preset | drives | configuration | paper E [J] | ours E [J] | diff | paper T [s] | ours T [s] | diff |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for p in presets:
        lines += headline_rows(summary, p)
    for p in presets:
        if "synchronized" in summary[p]:
            lines += headline_rows(summary, p, "synchronized")
    if "printed_eq21" in summary:
        lines += headline_rows(summary, "paper_literal", "printed_eq21")
    lines += ["", "Optimal acceleration time of the table, t_a / T:", ""]
    for p in presets:
        for c in CASES:
            r = summary[p][c]["redundant"].get("accel_ratio")
            lines.append(f"- {p}, {CASES[c].words}: t_a / T = {_num(r, 4)}")
    lines += via_miss_section(summary, presets)
    lines += drives_section(summary, presets)
    cell = Cell.from_yaml(next(r.preset for r in results.values() if any(r.optima[g].success for g in CONFIGS)))
    lines += joint_ranges_head(cell)
    for p in presets:
        lines += joint_range_rows(summary, p, joint_units(cell.robot_joints))
    lines += [
        "",
        "Beyond the paper: the free-cycle-time optima with every joint kept within those limits "
        "(`--position-limits`), against the paper's problem:",
        "",
        "| preset | drives | configuration | E [J] | T [s] | within limits: E [J] | T [s] | energy the limits cost |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for p in presets:
        lines += within_limits_rows(summary, p)
    cal = next((results[k].preset for k in results if k[0] == "paper_calibrated"), None)
    if cal:
        cfg = load_config(cal)
        lines += [
            "",
            "## The calibrated values",
            "",
            "`models/paper_calibrated.yaml`, written by `drake-cell calibrate` (least squares on the relative "
            "errors of the eight numbers above), differs from the literal preset in:",
            "",
        ]
        record = Path(cal).with_suffix(".fit.json")
        fit = json.loads(record.read_text()) if record.is_file() else None
        errors = {u["field"]: u for u in fit["unknowns"]} if fit else {}
        for u in UNKNOWNS:
            value = float(get_field(cfg, u.field))
            e = errors.get(u.field)
            spread = f" +- {e['standard_error']:.2g}" if e else ""
            bound = " **at its bound**" if e and e["at_bound"] else ""
            lines.append(
                f"- `{u.field}` = {value:.4g}{spread}{bound} (bounded to {u.lower:g}..{u.upper:g}: {u.reason})"
            )
        if fit:
            lines += [
                "",
                "The +- is the standard error from the fit's Jacobian (the residuals' variance times (J^T J)^-1). "
                "What the eight numbers identify, by the standard error against each range: "
                + "; ".join(
                    f"`{u['field']}` {_identified(u['standard_error'] / (u['upper'] - u['lower']))}"
                    for u in fit["unknowns"]
                )
                + ". The Jacobian's singular values, each unknown in units of its range, relative to the largest: "
                + ", ".join(f"{v:.3g}" for v in fit["relative_singular_values"])
                + " (the smallest is the combination of unknowns the eight numbers see least)."
                + (" A value at its bound says the unknown that matters is another one." if any(
                    u["at_bound"] for u in fit["unknowns"]) else " No value is at its bound."),
            ]  # fmt: skip
        worst = max(
            abs(summary["paper_calibrated"][c][g]["energy_J"] / E - 1)
            if summary["paper_calibrated"][c][g]["energy_J"]
            else 1.0
            for (c, g), (E, _) in PAPER_OPTIMA.items()
        )
        worst_t = max(
            abs(summary["paper_calibrated"][c][g]["cycle_time_s"] / T - 1)
            if summary["paper_calibrated"][c][g]["cycle_time_s"]
            else 1.0
            for (c, g), (_, T) in PAPER_OPTIMA.items()
        )
        lines += [
            "",
            f"Largest relative difference from the paper after calibration: {100 * worst:.1f} % in energy, "
            f"{100 * worst_t:.1f} % in cycle time (target 10 %).",
        ]
    lines += ["", "## The claims of the text", ""]
    for p in presets:
        for title, verdicts in ((p, claims), (f"{p}, synchronized via timing", synchronized_claims or {})):
            if p not in verdicts:
                continue
            lines += [f"### {title}", "", "| claim | verdict | the numbers |", "| --- | --- | --- |"]
            lines += [
                f"| {k.text} | {'holds' if k.holds else '**does not hold**'} | {k.numbers} |" for k in verdicts[p]
            ]
            lines.append("")
    if "layout" in summary:
        lines += layout_section(summary["layout"])
    lines += [
        "## The paper's typos that the model corrects",
        "",
        "| where | printed | what the correction changes |",
        "| --- | --- | --- |",
    ]
    lines += [f"| {w} | {t} | {c} |" for w, t, c in TYPOS]
    lines += ["", "## Figures", ""]
    for p in presets:
        for c in CASES:
            lines += [f"### {p}, {CASES[c].words} drives", ""]
            lines += [f"![{t}]({p}/{c}/{f})" for f, t in FIGURES]
            lines += ["", f"Animation: [{p}/{c}/animation.html]({p}/{c}/animation.html)", ""]
    return "\n".join(lines) + "\n"


def index_html(results: dict, presets: list[str], layout: bool = False, shared_bus: tuple[str, ...] = ()) -> str:
    """The results folder's index page: the report, the layout study, each case's files and figures, and the
    shared DC bus's optima of the presets ``shared_bus``."""
    items = ['<li><a href="REPORT.md">REPORT.md</a> (the report) and <a href="summary.json">summary.json</a></li>']
    if layout:
        items.append(
            '<li>layout study: <a href="layout/layout.png">heat maps</a>, '
            '<a href="layout/layout.csv">layout.csv</a></li>'
        )
    for p in presets:
        for c in CASES:
            base = f"{p}/{c}"
            figs = " ".join(f'<a href="{base}/{f}">{html.escape(t.split(" (")[0])}</a>' for f, t in FIGURES)
            items.append(
                f'<li>{p}, {CASES[c].words}: <a href="{base}/animation.html">animation</a>, '
                f'<a href="{base}/sweep.csv">sweep.csv</a>; figures: {figs}</li>'
            )
        if p in shared_bus:
            optima = ", ".join(f'<a href="{p}/shared_bus/optimum_{g}.json">{CONFIG_NAMES[g]}</a>' for g in CONFIGS)
            items.append(f"<li>{p}, shared DC bus: the optima of the {optima}</li>")
    return (
        "<!doctype html><html><head><meta charset='utf-8'><title>drake-cell results</title></head><body>"
        "<h1>drake-cell results</h1><ul>" + "".join(items) + "</ul></body></html>\n"
    )

"""results/summary.json, results/REPORT.md and results/index.html from a reproduce run.

Every number in the report is read from the run's results (the same values as
summary.json); nothing is typed in but the paper's own published numbers.
"""

from __future__ import annotations

import html
import json
from pathlib import Path

from drake_cell.calibrate import UNKNOWNS
from drake_cell.claims import all_claims
from drake_cell.config import get_field, load_config
from drake_cell.io import write_atomic, write_json
from drake_cell.paper import PAPER_OPTIMA
from drake_cell.study import CASES, CONFIGS, CaseResult

CONFIG_NAMES = {"robot_only": "robot alone", "redundant": "redundant cell"}
CASE_NAMES = {"regen": "regenerative", "non_regen": "non-regenerative"}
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
        "energy_robot_J": e.energy_robot_J,
        "energy_table_J": e.energy_table_J,
        "accel_ratio": None if e.accel_time_s is None else e.accel_time_s / e.cycle_time_s,
        "joint_range": {"min": e.joint_range[0].tolist(), "max": e.joint_range[1].tolist()},
        "beyond_position_limits": e.outside_position_limits.tolist(),
    }


def _identified(relative_error: float) -> str:
    """How well a fit identifies an unknown whose standard error is this fraction of its range."""
    if relative_error < 0.1:
        return f"identified (+- {100 * relative_error:.0f} % of its range)"
    if relative_error < 0.3:
        return f"weakly identified (+- {100 * relative_error:.0f} % of its range)"
    return f"not identified (+- {100 * relative_error:.0f} % of its range)"


def _pct(ours: float | None, paper: float) -> str:
    return "n/a" if ours is None else f"{100 * (ours / paper - 1):+.1f} %"


def _num(v: float | None, digits: int) -> str:
    return "n/a" if v is None else f"{v:.{digits}f}"


def headline_rows(summary: dict, preset: str, printed: bool = False) -> list[str]:
    """Markdown rows of the headline table: paper, ours and the relative difference."""
    rows = []
    for (case, config), (E, T) in PAPER_OPTIMA.items():
        if printed and config != "redundant":
            continue
        s = (summary["printed_eq21"][preset] if printed else summary[preset])[case][config]
        label = f"{preset}{' (printed Eq. 21)' if printed else ''}"
        rows.append(
            f"| {label} | {CASE_NAMES[case]} | {CONFIG_NAMES[config]} | {E:g} | {_num(s['energy_J'], 2)} | "
            f"{_pct(s['energy_J'], E)} | {T:g} | {_num(s['cycle_time_s'], 3)} | {_pct(s['cycle_time_s'], T)} |"
        )
    return rows


def write_outputs(out: Path, results: dict[tuple[str, str], CaseResult], printed: dict, wall_s: float) -> dict:
    """summary.json, REPORT.md and index.html of a reproduce run."""
    presets = sorted({p for p, _ in results}, key=lambda p: p != "paper_calibrated")
    summary: dict = {}
    claims = {}
    for p in presets:
        summary[p] = {c: {g: _entry(results[(p, c)].optima[g]) for g in CONFIGS} for c in CASES}
        for c in CASES:
            for g in CONFIGS:
                summary[p][c][g]["within_position_limits"] = _entry(results[(p, c)].within_limits[g])
        optima = {c: results[(p, c)].optima for c in CASES}
        sweeps = {c: results[(p, c)].sweeps for c in CASES}
        regenerated = {c: results[(p, c)].table_regenerated_J for c in CASES}
        claims[p] = all_claims(sweeps, optima, regenerated)
        summary.setdefault("claims", {})[p] = [
            {"key": k.key, "claim": k.text, "holds": bool(k.holds), "numbers": k.numbers} for k in claims[p]
        ]
    if printed:
        summary["printed_eq21"] = {
            "paper_literal": {c: {"redundant": _entry(v["redundant"])} for c, v in printed.items()}
        }
    summary["reproduce_wall_s"] = wall_s
    write_json(out / "summary.json", summary)
    write_atomic(out / "REPORT.md", report_markdown(summary, results, claims, presets))
    write_atomic(out / "index.html", index_html(results, presets))
    return summary


JOINT_UNITS = ("rad", "rad", "m")


def _mm(v: float) -> str:
    """A position to 3 decimals (mrad or mm), without a sign on zero."""
    return f"{round(v, 3) + 0.0:.3f}"


def joint_range_rows(summary: dict, preset: str) -> list[str]:
    """Markdown rows of the joint ranges at the optima, each joint's beyond its URDF limits in bold."""
    rows = []
    for case in CASES:
        for config in CONFIGS:
            s = summary[preset][case][config]
            if s["status"] != "optimal":
                continue
            lo, hi, beyond = s["joint_range"]["min"], s["joint_range"]["max"], s["beyond_position_limits"]
            cells = [
                f"**{_mm(a)} .. {_mm(b)} ({d:.3f} {u} beyond)**" if d > 0 else f"{_mm(a)} .. {_mm(b)}"
                for a, b, d, u in zip(lo, hi, beyond, JOINT_UNITS, strict=True)
            ]
            rows.append(f"| {preset} | {CASE_NAMES[case]} | {CONFIG_NAMES[config]} | " + " | ".join(cells) + " |")
    return rows


def within_limits_rows(summary: dict, preset: str) -> list[str]:
    """Markdown rows of the optima within the position limits beside the paper's problem's."""
    rows = []
    for case in CASES:
        for config in CONFIGS:
            s = summary[preset][case][config]
            w = s["within_position_limits"]
            rows.append(
                f"| {preset} | {CASE_NAMES[case]} | {CONFIG_NAMES[config]} | {_num(s['energy_J'], 2)} | "
                f"{_num(s['cycle_time_s'], 3)} | {_num(w['energy_J'], 2)} | {_num(w['cycle_time_s'], 3)} | "
                f"{_pct(w['energy_J'], s['energy_J']) if s['energy_J'] else 'n/a'} |"
            )
    return rows


def report_markdown(summary: dict, results: dict, claims: dict, presets: list[str]) -> str:
    lines = [
        "# drake-cell: reproduction of Boscariol & Richiedei (2019)",
        "",
        f"Produced by `make reproduce` (`drake-cell reproduce`) in {summary['reproduce_wall_s']:.1f} s wall time. "
        "Every number below was printed by this run into `summary.json`; the paper's are its published ones.",
        "",
        "## The eight headline numbers",
        "",
        "Least energy over the cycle time (free-cycle-time optimum, via timing `paper`) and its cycle time. "
        "The table's energy is the corrected Eq. 21 unless marked.",
        "",
        "| preset | drives | configuration | paper E [J] | ours E [J] | diff | paper T [s] | ours T [s] | diff |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for p in presets:
        lines += headline_rows(summary, p)
    if "printed_eq21" in summary:
        lines += headline_rows(summary, "paper_literal", printed=True)
    lines += ["", "Optimal acceleration time of the table, t_a / T:", ""]
    for p in presets:
        for c in CASES:
            r = summary[p][c]["redundant"].get("accel_ratio")
            lines.append(f"- {p}, {CASE_NAMES[c]}: t_a / T = {_num(r, 4)}")
    limits = next(
        r.optima[g].evaluation.position_limits for r in results.values() for g in CONFIGS if r.optima[g].success
    )
    lines += [
        "",
        "## Joint ranges at the optima",
        "",
        "Lowest .. highest position of each joint over the cycle (exact: at the segment ends and where its "
        "velocity changes sign). Eq. 22, like the paper, has no position constraint; the URDF's limits are "
        + ", ".join(f"j{j + 1} {limits[0, j]:g} .. {limits[1, j]:g} {JOINT_UNITS[j]}" for j in range(3))
        + " (the quill's stroke is assumed, not from the paper). A joint beyond them is in bold.",
        "",
        "| preset | drives | configuration | j1 [rad] | j2 [rad] | j3 [m] |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for p in presets:
        lines += joint_range_rows(summary, p)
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
        lines += [f"### {p}", "", "| claim | verdict | the numbers |", "| --- | --- | --- |"]
        lines += [f"| {k.text} | {'holds' if k.holds else '**does not hold**'} | {k.numbers} |" for k in claims[p]]
        lines.append("")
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
            lines += [f"### {p}, {CASE_NAMES[c]} drives", ""]
            lines += [f"![{t}]({p}/{c}/{f})" for f, t in FIGURES]
            lines += ["", f"Animation: [{p}/{c}/animation.html]({p}/{c}/animation.html)", ""]
    return "\n".join(lines) + "\n"


def index_html(results: dict, presets: list[str]) -> str:
    items = ['<li><a href="REPORT.md">REPORT.md</a> (the report) and <a href="summary.json">summary.json</a></li>']
    for p in presets:
        for c in CASES:
            base = f"{p}/{c}"
            figs = " ".join(f'<a href="{base}/{f}">{html.escape(t.split(" (")[0])}</a>' for f, t in FIGURES)
            items.append(
                f'<li>{p}, {CASE_NAMES[c]}: <a href="{base}/animation.html">animation</a>, '
                f'<a href="{base}/sweep.csv">sweep.csv</a>; figures: {figs}</li>'
            )
    return (
        "<!doctype html><html><head><meta charset='utf-8'><title>drake-cell results</title></head><body>"
        "<h1>drake-cell results</h1><ul>" + "".join(items) + "</ul></body></html>\n"
    )

"""`drake-cell calibrate`: identify up to three values the paper does not report.

The values are bounded to physically plausible ranges (each with its reason, below)
and found by least squares on the relative errors of the paper's eight headline
numbers: the least energy and its cycle time for the robot alone and the redundant
cell, with and without regeneration (DESIGN.md). The result is written as
models/paper_calibrated.yaml, a copy of the literal preset with the identified values
(source: identified by drake-cell calibrate) and the residuals.
"""

from __future__ import annotations

import copy
import dataclasses as dc
import re
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from drake_cell.cell import Cell
from drake_cell.config import CellConfig, load_config
from drake_cell.evaluate import Evaluator
from drake_cell.io import write_atomic
from drake_cell.optimize import optimize
from drake_cell.study import CASES, CONFIGS, case_of

# The paper's headline numbers (Section 3.1, 3.2): (energy J, cycle time s) of each optimum.
PAPER_OPTIMA = {
    ("regen", "robot_only"): (20.5, 3.23),
    ("regen", "redundant"): (13.6, 2.25),
    ("non_regen", "robot_only"): (25.9, 3.700),
    ("non_regen", "redundant"): (16.9, 2.442),
}
CYCLE_TIME_RANGE = (1.5, 7.0)  # s: the paper's sweep, widened below its 2 s end


@dc.dataclass(frozen=True)
class Unknown:
    """A value the paper does not report: where it lives in the preset, its plausible range and why."""

    field: str  # dotted path in the preset, e.g. "linear_unit.resistance_ohm"
    lower: float
    upper: float
    reason: str


UNKNOWNS = (
    Unknown("linear_unit.resistance_ohm", 0.5, 10.0,
            "linear motors with k_t of about 3 N/A have windings of roughly 1 to 10 ohm"),
    Unknown("link_mass_distribution.com_shift_fraction", -0.25, 0.3,
            "each link carries the next joint's motor at its far end: COM between 0.25 and 0.8 of the link"),
    Unknown("link_mass_distribution.inertia_scale", 0.5, 3.0,
            "hollow cast links spread their mass: radius of gyration 0.7 to 1.7 times a slender rod's"),
)  # fmt: skip


def set_field(cfg: CellConfig, field: str, value: float) -> None:
    """Sets the preset field at a dotted path, e.g. \"linear_unit.resistance_ohm\"."""
    *path, name = field.split(".")
    obj = cfg
    for p in path:
        obj = getattr(obj, p)
    setattr(obj, name, float(value))


def headline_optima(cfg: CellConfig, starts: dict | None = None, table_formula: str = "corrected") -> dict:
    """The four free-cycle-time optima of a preset: {(case, config): SolveRecord}."""
    cell = Cell(cfg)
    out = {}
    for case, regenerative in CASES.items():
        for config in CONFIGS:
            ev = Evaluator(cell, case_of(config, regenerative, table_formula))
            rec = optimize(ev, cycle_time_range=CYCLE_TIME_RANGE)
            if starts and (case, config) in starts:
                warm = optimize(ev, cycle_time_range=CYCLE_TIME_RANGE, starts={"previous": starts[(case, config)]})
                if warm.success and (not rec.success or warm.evaluation.energy_total_J < rec.evaluation.energy_total_J):
                    rec = warm
            out[(case, config)] = rec
    return out


def relative_errors(optima: dict) -> np.ndarray:
    """(E - E_paper) / E_paper and (T - T_paper) / T_paper of the four optima (8,)."""
    err = []
    for key, (E, T) in PAPER_OPTIMA.items():
        rec = optima[key]
        if not rec.success:
            return np.full(8, 10.0)  # an infeasible guess: far from the paper
        err += [rec.evaluation.energy_total_J / E - 1, rec.evaluation.cycle_time_s / T - 1]
    return np.array(err)


def calibrate(literal: Path, max_evaluations: int = 40, progress=print) -> tuple[CellConfig, np.ndarray, np.ndarray]:
    """Least squares over UNKNOWNS from the literal preset's values; returns (config, values, residuals)."""
    base = load_config(literal)
    warm: dict = {}

    def residuals(v: np.ndarray) -> np.ndarray:
        cfg = copy.deepcopy(base)
        for u, value in zip(UNKNOWNS, v, strict=True):
            set_field(cfg, u.field, value)
        optima = headline_optima(cfg, warm)
        warm.update({k: r.x for k, r in optima.items() if r.success})
        e = relative_errors(optima)
        progress(f"calibrate: {np.round(v, 4).tolist()} -> rms relative error {np.sqrt(np.mean(e**2)):.4f}")
        return e

    x0 = np.array([field_value(base, u.field) for u in UNKNOWNS])
    x0 = np.clip(x0, [u.lower for u in UNKNOWNS], [u.upper for u in UNKNOWNS])
    res = least_squares(
        residuals,
        x0,
        bounds=([u.lower for u in UNKNOWNS], [u.upper for u in UNKNOWNS]),
        diff_step=1e-2,
        max_nfev=max_evaluations,
        x_scale=[u.upper - u.lower for u in UNKNOWNS],
    )
    cfg = copy.deepcopy(base)
    for u, value in zip(UNKNOWNS, res.x, strict=True):
        set_field(cfg, u.field, value)
    return cfg, res.x, residuals(res.x)


def field_value(cfg: CellConfig, field: str) -> float:
    """The preset field at a dotted path."""
    obj = cfg
    for p in field.split("."):
        obj = getattr(obj, p)
    return float(obj)


def calibrated_yaml(literal_text: str, values: np.ndarray, residuals: np.ndarray) -> str:
    """The literal preset's text with the identified values, their source, and the residuals."""
    text = literal_text.replace("name: paper_literal", "name: paper_calibrated", 1)
    for u, value in zip(UNKNOWNS, values, strict=True):
        section, key = u.field.split(".")
        start = re.search(rf"^{section}:", text, flags=re.M)
        line = re.compile(rf"^(\s+{key}:)\s*[-0-9.eE+]+\s*#.*$", flags=re.M)
        found = line.search(text, start.end()) if start else None
        if found is None:
            raise RuntimeError(f"calibrate: field {u.field} not found in the literal preset")
        source = f"identified by drake-cell calibrate (range {u.lower:g} to {u.upper:g}: {u.reason})"
        new = f"{found.group(1)} {value:.6g}   # {source}"
        text = text[: found.start()] + new + text[found.end() :]
    names = [f"{k[1]} {k[0]} {q}" for k in PAPER_OPTIMA for q in ("energy", "cycle time")]
    lines = [f"#   {n:<34} {100 * r:+7.2f} %" for n, r in zip(names, residuals, strict=True)]
    head = (
        "# The paper's cell with the values the paper does not report identified by `drake-cell calibrate`\n"
        "# (least squares on the relative errors of the eight headline numbers). Residuals (model vs paper):\n"
        + "\n".join(lines)
        + "\n"
    )
    return head + text


def cmd_calibrate(args) -> int:
    literal = Path(args.literal)
    cfg, values, residuals = calibrate(literal, args.max_evaluations)
    out = Path(args.output)
    write_atomic(out, calibrated_yaml(literal.read_text(), values, residuals))
    print(f"wrote {out}: " + ", ".join(f"{u.field} = {v:.4g}" for u, v in zip(UNKNOWNS, values, strict=True)))
    print(f"largest relative error {100 * np.max(np.abs(residuals)):.1f} %")
    return 0

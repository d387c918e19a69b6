"""`drake-cell calibrate`: identify up to three values the paper does not report.

The values are bounded to physically plausible ranges (each with its reason, below)
and found by least squares on the relative errors of the paper's eight headline
numbers: the least energy and its cycle time for the robot alone and the redundant
cell, with and without regeneration (DESIGN.md). The result is written as
models/paper_calibrated.yaml, a copy of the literal preset with the identified values
(source: identified by drake-cell calibrate) and the residuals.
"""

from __future__ import annotations

import dataclasses as dc
import re
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from drake_cell.cell import Cell
from drake_cell.config import CellConfig
from drake_cell.model import CaseModel
from drake_cell.paper import PAPER_OPTIMA
from drake_cell.solve import optimize_model
from drake_cell.study import CASES, CONFIGS, case_of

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


def headline_optima(cell: Cell, starts: dict | None = None, table_formula: str = "corrected") -> tuple[dict, dict]:
    """The four free-cycle-time optima of a cell, {(case, config): Solution}, and their case models; a warm
    start per optimum from ``starts`` (timing vectors) is tried too, and the lower of the two kept."""
    out = {}
    for case, regenerative in CASES.items():
        for config in CONFIGS:
            model = CaseModel.build(cell, case_of(config, regenerative, table_formula))
            rec = optimize_model(model, cycle_time_range=CYCLE_TIME_RANGE)
            if starts and (case, config) in starts:
                warm = optimize_model(
                    model, cycle_time_range=CYCLE_TIME_RANGE, starts={"previous": starts[(case, config)]}
                )
                if warm.success and (not rec.success or warm.evaluation.energy_total_J < rec.evaluation.energy_total_J):
                    rec = warm
            out[(case, config)] = (model, rec)
    return {k: rec for k, (_, rec) in out.items()}, {k: m for k, (m, _) in out.items()}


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
    base = Cell.from_yaml(literal)
    warm: dict = {}

    def changed(v: np.ndarray) -> Cell:
        return base.with_changes({u.field: float(value) for u, value in zip(UNKNOWNS, v, strict=True)})

    def residuals(v: np.ndarray) -> np.ndarray:
        optima, models = headline_optima(changed(v), warm)
        warm.update({k: models[k].vector(r.timing) for k, r in optima.items() if r.success})
        e = relative_errors(optima)
        progress(f"calibrate: {np.round(v, 4).tolist()} -> rms relative error {np.sqrt(np.mean(e**2)):.4f}")
        return e

    x0 = np.array([field_value(base.config, u.field) for u in UNKNOWNS])
    x0 = np.clip(x0, [u.lower for u in UNKNOWNS], [u.upper for u in UNKNOWNS])
    res = least_squares(
        residuals,
        x0,
        bounds=([u.lower for u in UNKNOWNS], [u.upper for u in UNKNOWNS]),
        diff_step=1e-2,
        max_nfev=max_evaluations,
        x_scale=[u.upper - u.lower for u in UNKNOWNS],
    )
    return changed(res.x).config, res.x, residuals(res.x)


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

"""`drake-cell calibrate`: identify up to three values the paper does not report.

The values are bounded to physically plausible ranges (each with its reason, below)
and found by least squares on the relative errors of the paper's eight headline
numbers: the least energy and its cycle time for the robot alone and the redundant
cell, with and without regeneration (docs/design.md). The result is written as
models/paper_calibrated.yaml, a copy of the literal preset with the identified values
(source: identified by drake-cell calibrate) and the residuals.
"""

from __future__ import annotations

import dataclasses as dc
import re
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from drake_cell.case import TableFormula
from drake_cell.cell.case_model import CaseModel
from drake_cell.cell.config import CellConfig, get_field
from drake_cell.cell.plant import Cell
from drake_cell.errors import DrakeCellError
from drake_cell.optimization.solve import optimize_model
from drake_cell.paper.published import PAPER_OPTIMA
from drake_cell.paper.study import CASES, CONFIGS, case_of

CYCLE_TIME_RANGE = (1.5, 7.0)  # s: the paper's sweep, widened below its 2 s end


@dc.dataclass(frozen=True)
class Unknown:
    """A value the paper does not report: where it lives in the preset, its plausible range and why."""

    field: str  # dotted path in the preset, e.g. "linear_unit.resistance_ohm"
    lower: float
    upper: float
    reason: str


UNKNOWNS = (
    Unknown("linear_unit.resistance_ohm", 0.3, 10.0,
            "direct-drive linear motors with a force constant of about 3 N/A have windings of 0.3 to 10 ohm"),
    Unknown("linear_unit.workpiece_offset_m[0]", -0.35, 0.35,
            "the paper's Figure 1 places the workpiece beside the robot without coordinates: x within +-0.35 m, "
            "where the pick and the place stay in the SCARA's reach"),
    Unknown("linear_unit.workpiece_offset_m[1]", -0.35, 0.35,
            "as x: y within +-0.35 m of the literal layout"),
)  # fmt: skip
AT_BOUND = 1e-3  # a value this close to its bound (relative to its range) is at the bound


@dc.dataclass(frozen=True)
class Fit:
    """What the least squares found: each unknown's value and its standard error from the fit's Jacobian
    (s^2 (J^T J)^-1 with s^2 the residuals' variance), whether it is at a bound, the eight residuals, and the
    Jacobian's singular values relative to its largest (a small one: a direction the eight numbers do not
    identify)."""

    values: tuple[float, ...]
    standard_errors: tuple[float, ...]
    at_bound: tuple[bool, ...]
    residuals: tuple[float, ...]
    singular_values: tuple[float, ...]

    def to_json(self) -> dict:
        return {
            "unknowns": [
                {"field": u.field, "value": v, "standard_error": e, "lower": u.lower, "upper": u.upper,
                 "at_bound": b, "reason": u.reason}
                for u, v, e, b in zip(UNKNOWNS, self.values, self.standard_errors, self.at_bound, strict=True)
            ],
            "residuals": list(self.residuals),
            "relative_singular_values": list(self.singular_values),
        }  # fmt: skip


def headline_optima(
    cell: Cell, starts: dict | None = None, table_formula: TableFormula = "corrected"
) -> tuple[dict, dict]:
    """The four free-cycle-time optima of a cell, {(case, config): Solution}, and their case models; a warm
    start per optimum from ``starts`` (timing vectors) is tried too, and the lower of the two kept."""
    out = {}
    for case, drives in CASES.items():
        for config in CONFIGS:
            model = CaseModel.build(cell, case_of(config, drives, table_formula))
            rec = optimize_model(model, cycle_time_range=CYCLE_TIME_RANGE)
            if starts and (case, config) in starts:
                warm = optimize_model(
                    model, cycle_time_range=CYCLE_TIME_RANGE, starts={"previous": starts[(case, config)]}
                )
                if warm.success and (not rec.success or warm.energy_total_J < rec.energy_total_J):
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


def calibrate(literal: Path, max_evaluations: int = 40, progress=print) -> tuple[CellConfig, Fit]:
    """Least squares over UNKNOWNS from the literal preset's values; returns the calibrated config and the fit."""
    if not (isinstance(max_evaluations, int) and max_evaluations >= 1):
        raise DrakeCellError(f"max evaluations: expected at least 1, got {max_evaluations}")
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

    x0 = np.array([float(get_field(base.config, u.field)) for u in UNKNOWNS])
    x0 = np.clip(x0, [u.lower for u in UNKNOWNS], [u.upper for u in UNKNOWNS])
    res = least_squares(
        residuals,
        x0,
        bounds=([u.lower for u in UNKNOWNS], [u.upper for u in UNKNOWNS]),
        diff_step=1e-2,
        max_nfev=max_evaluations,
        x_scale=[u.upper - u.lower for u in UNKNOWNS],
    )
    r = residuals(res.x)
    J = np.asarray(res.jac)
    dof = max(len(r) - len(res.x), 1)
    covariance = np.linalg.pinv(J.T @ J) * float(r @ r) / dof
    span = np.array([u.upper - u.lower for u in UNKNOWNS])
    lo, hi = np.array([u.lower for u in UNKNOWNS]), np.array([u.upper for u in UNKNOWNS])
    singular = np.linalg.svd(J * span, compute_uv=False)  # in units of each range
    fit = Fit(
        values=tuple(res.x.tolist()),
        standard_errors=tuple(np.sqrt(np.maximum(np.diag(covariance), 0.0)).tolist()),
        at_bound=tuple(bool(b) for b in np.minimum(res.x - lo, hi - res.x) <= AT_BOUND * span),
        residuals=tuple(r.tolist()),
        singular_values=tuple((singular / max(singular[0], 1e-300)).tolist()),
    )
    return changed(res.x).config, fit


def calibrated_yaml(literal_text: str, config: CellConfig, fit: Fit) -> str:
    """The literal preset's text with the identified values (from the calibrated config), their source and
    the residuals."""
    text = literal_text.replace("name: paper_literal", "name: paper_calibrated", 1)
    fields = dict.fromkeys(u.field.split("[")[0] for u in UNKNOWNS)  # a list is written whole
    for field in fields:
        section, key = field.split(".")
        start = re.search(rf"^{section}:", text, flags=re.M)
        line = re.compile(rf"^(\s+{key}:)[^#\n]*#.*$", flags=re.M)
        found = line.search(text, start.end()) if start else None
        if found is None:
            raise RuntimeError(f"calibrate: field {field} not found in the literal preset")
        value = get_field(config, field)
        shown = f"[{', '.join(f'{v:.6g}' for v in value)}]" if isinstance(value, list) else f"{value:.6g}"
        ranges = "; ".join(f"{u.field} in {u.lower:g} to {u.upper:g}" for u in UNKNOWNS if u.field.startswith(field))
        new = f"{found.group(1)} {shown}   # identified by drake-cell calibrate ({ranges})"
        text = text[: found.start()] + new + text[found.end() :]
    names = [f"{k[1]} {k[0]} {q}" for k in PAPER_OPTIMA for q in ("energy", "cycle time")]
    lines = [f"#   {n:<34} {100 * r:+7.2f} %" for n, r in zip(names, fit.residuals, strict=True)]
    values = [
        f"#   {u.field} = {v:.4g} +- {e:.2g}" + (" (at its bound)" if b else "")
        for u, v, e, b in zip(UNKNOWNS, fit.values, fit.standard_errors, fit.at_bound, strict=True)
    ]
    head = (
        "# The paper's cell with the values the paper does not report identified by `drake-cell calibrate`\n"
        "# (least squares on the relative errors of the eight headline numbers; the fit's record is in\n"
        "# paper_calibrated.fit.json). Identified values, with the standard error from the fit's Jacobian:\n"
        + "\n".join(values)
        + "\n# Residuals (model vs paper):\n"
        + "\n".join(lines)
        + "\n"
    )
    return head + text

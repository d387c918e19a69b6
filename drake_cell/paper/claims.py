"""The claims of the paper's text (docs/design.md), checked on a study's results.

Each check returns a Claim: whether it holds, and the numbers behind the verdict.
The results are per case ("regen", "non_regen"): the sweeps and the free-cycle-time
optima of both configurations ("robot_only", "redundant"), and the table's regenerated energy.
"""

from __future__ import annotations

import dataclasses as dc
from collections.abc import Mapping

import numpy as np

from drake_cell.optimization.cycle_time_sweep import SweepResult
from drake_cell.optimization.solution import Solution

# A claim about a ratio holds within these tolerances (stated in the report with the numbers).
T_OVER_3_TOLERANCE = 0.01  # |t_a / T - 1/3| at the optima
NEGLIGIBLE_FRACTION = 0.01  # regenerated table energy against the cell's energy


@dc.dataclass(frozen=True)
class Claim:
    key: str
    text: str
    holds: bool
    numbers: str

    def __post_init__(self):
        object.__setattr__(self, "holds", bool(self.holds))


def _energy_by_T(s: SweepResult) -> dict[float, float]:
    return {round(T, 6): r.energy_total_J for T, r in s.feasible}


def redundant_always_better(sweeps: Mapping[str, Mapping[str, SweepResult]]) -> Claim:
    """The redundant cell needs less energy at every T where both configurations are feasible."""
    worst = []
    for case, sw in sweeps.items():
        a, b = _energy_by_T(sw["robot_only"]), _energy_by_T(sw["redundant"])
        common = sorted(set(a) & set(b))
        losses = [T for T in common if b[T] >= a[T]]
        worst.append(
            f"{case}: {len(common) - len(losses)} of {len(common)} cycle times"
            + (f" (not at T = {min(losses):g}..{max(losses):g} s)" if losses else "")
        )
        if not common:
            worst[-1] = f"{case}: no cycle time feasible for both"
    holds = all("not at" not in w and "no cycle" not in w for w in worst)
    return Claim(
        "redundant_less_energy",
        "the redundant cell needs less energy at every T where both are feasible",
        holds,
        "; ".join(worst),
    )


def saving_grows_as_T_shrinks(sweeps: Mapping[str, Mapping[str, SweepResult]]) -> Claim:
    """E_robot(T) - E_redundant(T) grows as T decreases (checked at every step of the sweep)."""
    parts, holds = [], True
    for case, sw in sweeps.items():
        a, b = _energy_by_T(sw["robot_only"]), _energy_by_T(sw["redundant"])
        common = sorted(set(a) & set(b))
        saving = np.array([a[T] - b[T] for T in common])
        if saving.size < 2:
            parts.append(f"{case}: too few common cycle times")
            holds = False
            continue
        grows = int(np.sum(np.diff(saving) < 0))  # T ascending: the saving should fall
        holds &= grows == saving.size - 1
        parts.append(
            f"{case}: saving {saving[-1]:.2f} J at T = {common[-1]:g} s, {saving[0]:.2f} J at "
            f"T = {common[0]:g} s, larger at the shorter T in {grows} of {saving.size - 1} steps"
        )
    return Claim("saving_grows", "the saving grows as T shrinks", holds, "; ".join(parts))


def accel_time_is_a_third(optima: Mapping[str, Mapping[str, Solution]]) -> Claim:
    """The table's optimal t_a is T / 3 (at the redundant optima)."""
    ratios = {
        # a successful redundant optimum: an evaluation, with the table's t_a
        case: o["redundant"].evaluation.accel_time_s / o["redundant"].evaluation.cycle_time_s  # pyright: ignore[reportOptionalMemberAccess, reportOptionalOperand]
        for case, o in optima.items()
        if o["redundant"].success
    }
    holds = bool(ratios) and all(abs(r - 1 / 3) <= T_OVER_3_TOLERANCE for r in ratios.values())
    return Claim(
        "ta_is_T_over_3",
        "the table's optimal t_a is T/3",
        holds,
        "; ".join(f"{c}: t_a / T = {r:.4f}" for c, r in ratios.items()) + f" (tolerance {T_OVER_3_TOLERANCE})",
    )


def non_regen_costs_more_and_longer(optima: Mapping[str, Mapping[str, Solution]]) -> Claim:
    """Without regeneration the optimum needs more energy and a longer T (per configuration)."""
    parts, holds = [], True
    for cfg in ("robot_only", "redundant"):
        r, n = optima["regen"][cfg], optima["non_regen"][cfg]
        if not (r.success and n.success):
            holds = False
            parts.append(f"{cfg}: an optimum is missing")
            continue
        er, en = r.evaluation, n.evaluation
        assert er is not None and en is not None  # both successful
        ok = en.energy_total_J > er.energy_total_J and en.cycle_time_s > er.cycle_time_s
        holds &= ok
        parts.append(
            f"{cfg}: {er.energy_total_J:.2f} J at {er.cycle_time_s:.3f} s (regen) vs "
            f"{en.energy_total_J:.2f} J at {en.cycle_time_s:.3f} s (non-regen)"
        )
    return Claim(
        "non_regen_more_longer",
        "without regeneration the optimum needs more energy and a longer T",
        holds,
        "; ".join(parts),
    )


def table_regeneration_negligible(
    optima: Mapping[str, Mapping[str, Solution]], regenerated: Mapping[str, float | None]
) -> Claim:
    """The energy the table feeds back (integral of min(P_LU, 0), per case) is negligible against the cell's."""
    parts, holds = [], True
    for case, o in optima.items():
        rec, back = o["redundant"], regenerated.get(case)
        if not rec.success or back is None:
            continue
        frac = back / rec.energy_total_J
        holds &= frac <= NEGLIGIBLE_FRACTION
        parts.append(
            f"{case}: {back:.4f} J regenerated by the table, {100 * frac:.2f} % of the cell's "
            f"{rec.energy_total_J:.2f} J"
        )
    return Claim(
        "table_regeneration_negligible",
        "the energy the table regenerates is negligible",
        holds,
        "; ".join(parts) + f" (negligible: below {100 * NEGLIGIBLE_FRACTION:g} %)",
    )


def all_claims(sweeps, optima, regenerated) -> list[Claim]:
    """Every claim of the text, in the order of docs/design.md: from the sweeps and optima per case and
    configuration, and the table's regenerated energy per case."""
    return [
        redundant_always_better(sweeps),
        saving_grows_as_T_shrinks(sweeps),
        accel_time_is_a_third(optima),
        non_regen_costs_more_and_longer(optima),
        table_regeneration_negligible(optima, regenerated),
    ]

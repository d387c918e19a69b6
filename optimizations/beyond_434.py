"""Beyond the 434: the free-form B-spline against the paper's 434 spline, for one preset.

For the robot alone and the redundant cell (via timing `paper`), with and without regenerative
drives: the 434 optimum and the free form at T = 3 s, and both with the cycle time free in
[2, 7] s, with the free form's saving in J and %. Prints one line per case and writes
results/<preset>/beyond_434.json. Usage: python optimizations/beyond_434.py [PRESET] [-o results].
With ``--convergence 30,40,60``: the free form's energy at T = 3 s for each number of control
points instead (regenerative drives, robot alone and redundant cell), the study behind its default.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from drake_cell import Case, Cell, DrakeCellError
from drake_cell.cell.case_model import CaseModel
from drake_cell.optimization.solve import optimize_model
from drake_cell.output import write_json
from drake_cell.paper.beyond434 import compare_free_form

CASES = {
    "robot alone, regenerative": Case(robot_only=True, via_timing="paper"),
    "redundant, regenerative": Case(via_timing="paper"),
    "robot alone, non-regenerative": Case(robot_only=True, drives="per-drive", via_timing="paper"),
    "redundant, non-regenerative": Case(drives="per-drive", via_timing="paper"),
}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("preset", nargs="?", default="paper_literal")
    p.add_argument("-o", "--output", default="results")
    p.add_argument("--convergence", help="comma-separated numbers of control points: the energy at T = 3 s by K")
    args = p.parse_args()
    try:
        cell = Cell.from_yaml(args.preset)
        if args.convergence:
            return convergence(cell, [int(k) for k in args.convergence.split(",")])
        out = {}
        for label, case in CASES.items():
            c = compare_free_form(cell, case)
            at, free = c.saving_at_cycle_time, c.saving_free_cycle_time
            t434, tfree = (r.timing.cycle_time_s for r in c.free_cycle_time)
            print(
                f"{label}: T = {c.cycle_time_s:g} s: 434 {at.energy_434_J:.4f} J, free form {at.energy_free_form_J:.4f}"
                f" J ({-at.saving_J:+.4f} J, {-at.saving_percent:+.2f} %); free T: 434 {free.energy_434_J:.4f} J at "
                f"{t434:.3f} s, free form {free.energy_free_form_J:.4f} J at {tfree:.3f} s ({-free.saving_J:+.4f} J, "
                f"{-free.saving_percent:+.2f} %)",
                flush=True,
            )
            out[label] = c.to_json()
        path = write_json(Path(args.output) / cell.name / "beyond_434.json", out)
        print(f"wrote {path}")
    except DrakeCellError as e:
        print(f"beyond_434: error: {e}", file=sys.stderr)
        return 2
    return 0


def convergence(cell: Cell, counts: list[int]) -> int:
    """The free form's optimum at T = 3 s for each number of control points K (regenerative drives)."""
    for label, case in list(CASES.items())[:2]:
        for K in counts:
            t0 = time.perf_counter()
            rec = optimize_model(CaseModel.build(cell, case, control_points=K), cycle_time=3.0)
            energy = f"{rec.energy_total_J:.4f} J" if rec.success else rec.status.value
            print(f"{label}, K = {K}: {energy} ({time.perf_counter() - t0:.1f} s)", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Shared command line of the per-case scripts: a preset, an output folder, the sweep's range."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from drake_cell.errors import DrakeCellError
from drake_cell.optimization.cycle_time_sweep import SweepRange
from drake_cell.paper.study import run_case


def main(case: str, description: str) -> int:
    p = argparse.ArgumentParser(description=description)
    p.add_argument(
        "preset",
        nargs="?",
        default="paper_calibrated",
        help="preset YAML or packaged preset name (default paper_calibrated)",
    )
    p.add_argument("-o", "--output", default="results", help="output folder; writes <output>/<preset>/<case>/")
    SweepRange.add_arguments(p)
    p.add_argument("--no-animation", action="store_true", help="skip the Meshcat HTML animation")
    args = p.parse_args()
    try:
        res = run_case(args.preset, case, Path(args.output), SweepRange.from_arguments(args), not args.no_animation)
    except DrakeCellError as e:
        print(f"{Path(sys.argv[0]).name}: error: {e}", file=sys.stderr)
        return 2
    for config, rec in res.optima.items():
        e = rec.evaluation
        print(
            f"{config}: {rec.status.value}"
            + ("" if e is None else f", {e.energy_total_J:.3f} J at T = {e.cycle_time_s:.3f} s")
        )
    print(f"wrote {Path(args.output) / Path(args.preset).stem / case}")  # run_case's folder
    return 0

"""Shared command line of the per-case scripts: a preset, an output folder, the sweep's range."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from drake_cell.errors import UserError
from drake_cell.study import SweepRange, run_case

MODELS = Path(__file__).resolve().parent.parent / "models"


def main(case: str, description: str) -> int:
    p = argparse.ArgumentParser(description=description)
    p.add_argument("preset", nargs="?", default=str(MODELS / "paper_calibrated.yaml"), help="preset YAML")
    p.add_argument("-o", "--output", default="results", help="output folder; writes <output>/<preset>/<case>/")
    p.add_argument("--from", dest="t_from", type=float, default=7.0, help="longest T (s)")
    p.add_argument("--to", dest="t_to", type=float, default=2.0, help="shortest T (s)")
    p.add_argument("--step", type=float, default=0.1, help="step of T (s)")
    p.add_argument("--no-animation", action="store_true", help="skip the Meshcat HTML animation")
    args = p.parse_args()
    try:
        res = run_case(
            args.preset, case, Path(args.output), SweepRange(args.t_from, args.t_to, args.step), not args.no_animation
        )
    except UserError as e:
        print(f"{Path(sys.argv[0]).name}: error: {e}", file=sys.stderr)
        return 2
    for config, rec in res.optima.items():
        e = rec.evaluation
        print(
            f"{config}: {rec.status}"
            + ("" if e is None else f", {e.energy_total_J:.3f} J at T = {e.cycle_time_s:.3f} s")
        )
    print(f"wrote {res.out_dir}")
    return 0

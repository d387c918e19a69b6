"""`drake-cell reproduce` and `drake-cell calibrate`: the paper's whole study, and its unknowns.

reproduce: both cases (regenerative, non-regenerative) for both presets
(paper_literal, paper_calibrated): the sweeps in a process pool, then the
free-cycle-time optima, files, figures and animations of each case; then
results/summary.json, results/REPORT.md and results/index.html.
"""

from __future__ import annotations

import argparse
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from tqdm import tqdm

from drake_cell.errors import UserError
from drake_cell.study import CASES, CONFIGS, SweepRange, finish_case, run_sweep

MODELS = Path(__file__).resolve().parent.parent / "models"
PRESETS = ("paper_literal", "paper_calibrated")


def reproduce(out: Path, presets: dict[str, Path], rng: SweepRange, workers: int = 2, animate: bool = True) -> dict:
    """Runs the study into ``out``; returns the summary (also written as summary.json).

    The sweeps go to the pool longest first (non-regenerative, about three times the
    regenerative ones); each case is finished as soon as both of its sweeps are in.
    """
    from drake_cell.report import printed_eq21_optima, write_outputs

    t0 = time.perf_counter()
    ctx = multiprocessing.get_context("spawn")
    cases = sorted(CASES, key=lambda c: CASES[c])  # non-regenerative first
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        swept = {
            pool.submit(run_sweep, str(presets[p]), g, CASES[c], rng): (p, c, g)
            for c in cases for p in presets for g in CONFIGS
        }  # fmt: skip
        printed = (
            {c: pool.submit(printed_eq21_optima, str(presets["paper_literal"]), c, rng) for c in cases}
            if ("paper_literal" in presets)
            else {}
        )
        bar = tqdm(total=len(swept) + len(presets) * len(CASES), desc="reproduce", unit="step")
        sweeps, finishing = {}, {}
        for f in as_completed(swept):
            p, c, g = swept[f]
            sweeps[(p, c, g)] = f.result()
            bar.update()
            if all((p, c, h) in sweeps for h in CONFIGS):
                by_config = {h: sweeps[(p, c, h)] for h in CONFIGS}
                finishing[pool.submit(finish_case, str(presets[p]), c, by_config, out / p / c, rng, animate)] = (p, c)
        results = {}
        for f in as_completed(finishing):
            results[finishing[f]] = f.result()
            bar.update()
        bar.close()
        printed = {c: printed[c].result() for c in CASES if c in printed}
    results = {(p, c): results[(p, c)] for p in presets for c in CASES}  # the report's order
    return write_outputs(out, results, printed, time.perf_counter() - t0)


def cmd_reproduce(args: argparse.Namespace) -> int:
    presets = {p: MODELS / f"{p}.yaml" for p in PRESETS}
    missing = [str(v) for v in presets.values() if not v.is_file()]
    if missing:
        raise UserError(
            f"preset {missing[0]} is missing (models/paper_calibrated.yaml comes from `drake-cell calibrate`)"
        )
    if args.workers < 1:
        raise UserError(f"--workers: expected at least 1, got {args.workers}")
    summary = reproduce(
        Path(args.output), presets, SweepRange(args.t_from, args.t_to, args.step), args.workers, not args.no_animation
    )
    print(f"wrote {args.output}/REPORT.md, summary.json, index.html in {summary['reproduce_wall_s']:.1f} s")
    return 0


def _reproduce_parser(sub) -> None:
    p = sub.add_parser("reproduce", help="the paper's study end to end, both presets, into a folder")
    p.add_argument("-o", "--output", default="results", help="output folder (default results)")
    p.add_argument("--from", dest="t_from", type=float, default=7.0, help="longest T of the sweeps (s)")
    p.add_argument("--to", dest="t_to", type=float, default=2.0, help="shortest T of the sweeps (s)")
    p.add_argument("--step", type=float, default=0.1, help="step of T (s)")
    p.add_argument("--workers", type=int, default=2, help="processes (default 2, the machine's cores)")
    p.add_argument("--no-animation", action="store_true", help="skip the Meshcat HTML animations")
    p.set_defaults(func=cmd_reproduce)


def _calibrate_parser(sub) -> None:
    from drake_cell.calibrate import cmd_calibrate

    p = sub.add_parser("calibrate", help="identify the values the paper leaves out; writes the calibrated preset")
    p.add_argument("--literal", default=str(MODELS / "paper_literal.yaml"), help="the literal preset")
    p.add_argument("-o", "--output", default=str(MODELS / "paper_calibrated.yaml"), help="calibrated preset to write")
    p.add_argument("--max-evaluations", type=int, default=40, help="model evaluations of the least squares")
    p.set_defaults(func=cmd_calibrate)


PARSERS = [_reproduce_parser, _calibrate_parser]

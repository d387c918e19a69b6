"""`drake-cell reproduce`: the paper's whole study, both presets, into one folder.

reproduce: both cases (regenerative, non-regenerative) for both presets
(paper_literal, paper_calibrated): the sweeps in a process pool, then the
free-cycle-time optima, files, figures and animations of each case; then
results/summary.json, results/REPORT.md and results/index.html.
"""

from __future__ import annotations

import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from tqdm import tqdm

from drake_cell.cycle_time_sweep import SweepRange
from drake_cell.report import write_outputs
from drake_cell.study import CASES, CONFIGS, CaseResult, printed_eq21_optima, run_sweep, solve_case, write_case

PRESETS = ("paper_literal", "paper_calibrated")


def reproduce(out: Path, presets: dict[str, Path], rng: SweepRange, workers: int = 2, animate: bool = True) -> dict:
    """Runs the study into ``out``; returns the summary (also written as summary.json).

    The sweeps go to the pool longest first (non-regenerative, about three times the
    regenerative ones); each case is finished as soon as both of its sweeps are in.
    """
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


def finish_case(preset: str, case: str, sweeps: dict, out_dir: Path, rng: SweepRange, animate: bool) -> CaseResult:
    """The free-cycle-time optima of a case from its sweeps, then its files (a unit of work for the pool)."""
    result = solve_case(preset, case, sweeps, rng)
    write_case(result, out_dir, animate)
    return result

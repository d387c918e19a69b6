"""`drake-cell reproduce`: the paper's whole study, both presets, into one folder.

reproduce: both cases (regenerative, non-regenerative) for both presets
(paper_literal, paper_calibrated): the sweeps in a process pool, then the
free-cycle-time optima, files, figures and animations of each case; then
results/summary.json, results/REPORT.md and results/index.html. Beyond the paper
(unless ``paper_only``), in the same pool: the redundant cell's sweeps with the
synchronized via timing, the layout study (drake_cell.paper.layout) on the calibrated
preset with regenerative drives, into results/layout/, the free-cycle-time optima on a
shared DC bus, into results/<preset>/shared_bus/, and the free form against the 434
(drake_cell.paper.beyond434), into results/beyond_434/.

The study is written into a new folder beside the results folder, which takes its place
in one step at the end: an interrupted or failed run leaves the earlier results as they
were. On Ctrl-C (or any error) the pool's workers are terminated at once.
"""

from __future__ import annotations

import contextlib
import ctypes
import logging
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path

from tqdm import tqdm

from drake_cell.case import ViaTiming
from drake_cell.errors import DrakeCellError
from drake_cell.optimization.cycle_time_sweep import SweepRange, SweepResult
from drake_cell.output import replaced_folder
from drake_cell.paper import DEFAULT_WORKERS, beyond434
from drake_cell.paper.layout import DEFAULT_GRID, LayoutGrid, LayoutPlan, solve_column, write_layout
from drake_cell.paper.report import write_outputs
from drake_cell.paper.study import (
    CASES,
    CONFIGS,
    CaseResult,
    printed_eq21_optima,
    run_shared_bus,
    run_sweep,
    solve_case,
    write_case,
)

PRESETS = ("paper_literal", "paper_calibrated")
LAYOUT_CASE = ("paper_calibrated", "regen")  # the preset and drives of the layout study


def reproduce(
    out: Path,
    presets: dict[str, Path],
    sweep_range: SweepRange,
    workers: int = DEFAULT_WORKERS,
    animate: bool = True,
    progress: bool = False,
    paper_only: bool = False,
    layout_grid: LayoutGrid | None = DEFAULT_GRID,
) -> dict:
    """Runs the study into ``out`` (replaced as a whole, at the end); returns the summary (also summary.json).

    The units go to the pool longest first: Beyond the 434's comparisons (unless ``paper_only``; the
    non-regenerative first, about twice the regenerative ones), then the sweeps (non-regenerative, about three
    times the regenerative ones); each case is finished as soon as all of its sweeps are in. Beyond the paper
    (unless ``paper_only``): the synchronized via timing's sweeps, the layout study on ``layout_grid``
    (None: none), one unit of work per column of placements, and the shared DC bus's optima, one unit per
    configuration as soon as both of its preset's cases are in (they start from their optima).
    """
    most = max(DEFAULT_WORKERS, os.cpu_count() or 1)
    if isinstance(workers, bool) or not (isinstance(workers, int) and 1 <= workers <= most):
        raise DrakeCellError(f"workers: expected 1 to {most} (the machine's cores), got {workers!r}")
    t0 = time.perf_counter()
    cases = sorted(CASES, key=lambda c: CASES[c].regenerative)  # non-regenerative first
    with replaced_folder(out, "summary.json") as new, _pool(workers) as pool:
        # the robot alone's table stands still: its sweep is the same with either via timing
        lines: list[tuple[str, ViaTiming]] = [(g, "paper") for g in CONFIGS]
        if not paper_only:
            lines.append(("redundant", "synchronized"))
        pending = {}
        if not paper_only:  # Beyond the 434 (drake_cell.paper.beyond434): its comparisons are the longest units of all
            comparisons = sorted(
                beyond434.units(presets).items(), key=lambda u: CASES[u[0][1]].regenerative
            )  # non-regen first
            pending.update({pool.submit(beyond434.comparison_unit, *a): ("beyond", k) for k, a in comparisons})
        pending.update({
            pool.submit(run_sweep, str(presets[p]), g, CASES[c], sweep_range, "snopt", v): ("sweep", p, c, g, v)
            for c in cases for p in presets for g, v in lines
        })  # fmt: skip
        if "paper_literal" in presets:
            literal = str(presets["paper_literal"])
            pending.update({pool.submit(printed_eq21_optima, literal, c, sweep_range): ("printed", c) for c in cases})
        layout_preset, layout_case = LAYOUT_CASE
        layout = plan = None
        if not paper_only and layout_grid is not None and layout_preset in presets:
            plan = LayoutPlan.of(str(presets[layout_preset]), CASES[layout_case], layout_grid)
            pending.update(
                {pool.submit(solve_column, *unit, sweep_range): ("layout", i) for i, unit in enumerate(plan.units())}
            )
        steps = len(pending) + len(presets) * len(CASES) + (0 if paper_only else len(presets) * len(CONFIGS))
        sweeps, results, printed, layout_columns, bus, beyond = {}, {}, {}, {}, {}, {}
        with tqdm(total=steps, desc="reproduce", unit="step", disable=not progress, leave=False) as bar:
            while pending:
                finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                for f in finished:
                    kind, *key = pending.pop(f)
                    value = f.result()
                    bar.update()
                    if kind == "printed":
                        printed[key[0]] = value
                    elif kind == "case":
                        results[tuple(key)] = value
                        p = key[0]
                        if not paper_only and all((p, c) in results for c in CASES):
                            for g in CONFIGS:
                                optima = {c: results[(p, c)].optima[g] for c in CASES}
                                starts = {c: o.timing for c, o in optima.items() if o.success}
                                args = (str(presets[p]), g, starts, new / p / "shared_bus", sweep_range)
                                pending[pool.submit(run_shared_bus, *args)] = ("bus", p, g)
                    elif kind == "bus":
                        bus.setdefault(key[0], {})[key[1]] = value
                    elif kind == "beyond":
                        beyond[key[0]] = value
                    elif kind == "layout":
                        layout_columns[key[0]] = value
                        assert plan is not None  # layout units are submitted with their plan
                        if len(layout_columns) == len(plan.units()):
                            layout = plan.result([layout_columns[i] for i in range(len(layout_columns))])
                            write_layout(layout, new / "layout")
                    else:
                        p, c, g, v = key
                        sweeps[(p, c, g, v)] = value
                        if all((p, c, h, w) in sweeps for h, w in lines):
                            by_config = {h: sweeps[(p, c, h, "paper")] for h in CONFIGS}
                            synced = sweeps.get((p, c, "redundant", "synchronized"))
                            args = (str(presets[p]), c, by_config, synced, new / p / c, sweep_range, animate)
                            pending[pool.submit(finish_case, *args)] = ("case", p, c)
        results = {(p, c): results[(p, c)] for p in presets for c in CASES}  # the report's order
        printed = {c: printed[c] for c in CASES if c in printed}
        bus = {p: {g: bus[p][g] for g in CONFIGS} for p in presets if p in bus}
        summary = write_outputs(new, results, printed, time.perf_counter() - t0, layout, bus)
        if beyond:
            beyond434.write_section(new, presets, {k: beyond[k] for k in beyond434.units(presets)})
        return summary


@contextlib.contextmanager
def _pool(workers: int) -> Iterator[ProcessPoolExecutor]:
    """A pool of fresh interpreters that ignore Ctrl-C, log like this one and run numpy's OpenBLAS on one thread;
    on an error or Ctrl-C in the block, its queued work is dropped and its workers are terminated at once.

    The workers are started with SIGINT ignored, which stays so across fork and exec: a Ctrl-C sent to the
    whole process group reaches only the parent, even while a worker imports. They inherit OPENBLAS_NUM_THREADS=1:
    each worker keeps a core busy, and OpenBLAS's own threads (the free form's products with its 168 variables)
    spun against the other worker (reproduce: 263 s of CPU and 138 s, against 190 s and 101 s on one thread)."""
    before = set(multiprocessing.active_children())
    ctx = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(
        workers, ctx, initializer=_worker_init, initargs=(logging.getLogger("drake").level, os.getpid())
    )
    try:
        with _sigint_ignored(), _environment(OPENBLAS_NUM_THREADS="1"):  # each submit starts a worker before it returns
            for _ in range(workers):
                pool.submit(int)
        yield pool
    except BaseException:
        # Workers first, then the pool's manager thread joined: it closes its wake-up pipe as it sees them gone,
        # and at exit concurrent.futures wakes every such thread (on a pipe closed meanwhile: "Exception ignored").
        for worker in set(multiprocessing.active_children()) - before:
            worker.terminate()
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown()


@contextlib.contextmanager
def _environment(**values: str) -> Iterator[None]:
    """The environment variables ``values`` set in the block (for the processes started in it), then restored."""
    before = {name: os.environ.get(name) for name in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for name, value in before.items():
            if value is None:
                del os.environ[name]
            else:
                os.environ[name] = value


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored in the block (where only the main thread may set a handler: elsewhere nothing changes)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _worker_init(drake_level: int, parent: int) -> None:
    """Ends with its parent; logs like the parent (e.g. the command line's: no Meshcat "listening" line); tqdm's
    lock (bars are off here) a thread lock, not its default process-shared semaphore, which a terminated worker
    would leak."""
    _end_with_parent(parent)
    logging.getLogger("drake").setLevel(drake_level)
    tqdm.set_lock(threading.RLock())


PARENT_WATCH_S = 0.5  # where the OS has no parent-death signal: how often a worker looks for its parent


def _end_with_parent(parent: int) -> None:
    """A worker killed as soon as ``parent`` dies, however it dies (SIGKILL, the OOM killer), so that no worker
    computes on for nobody: Linux's parent-death signal, else a thread that watches the parent's pid."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        pr_set_pdeathsig = 1
        watched = libc.prctl(pr_set_pdeathsig, signal.SIGKILL, 0, 0, 0) == 0
    except (OSError, AttributeError):  # not Linux
        watched = False
    if os.getppid() != parent:  # the parent died before the signal was set (or it is not the parent's to send)
        os._exit(1)
    if not watched:

        def watch() -> None:
            while os.getppid() == parent:
                time.sleep(PARENT_WATCH_S)
            os._exit(1)

        threading.Thread(target=watch, name="drake_cell-parent-watch", daemon=True).start()


def finish_case(
    preset: str,
    case: str,
    sweeps: dict,
    synchronized: SweepResult | None,
    out_dir: Path,
    sweep_range: SweepRange,
    animate: bool,
) -> CaseResult:
    """The free-cycle-time optima of a case from its sweeps, then its files (a unit of work for the pool)."""
    result = solve_case(preset, case, sweeps, sweep_range, synchronized)
    write_case(result, out_dir, animate)
    return result

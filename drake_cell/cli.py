"""The ``drake-cell`` command line: evaluate, optimize, sweep, animate, trajectory, reproduce, calibrate.

A thin layer over the library: it parses options, calls the public functions, and prints. A
user's mistake (a bad preset, a wrong number of segment times, an infeasible request) ends
with one line on stderr and exit code 2, never a traceback; Ctrl-C with one line and code 130.
Every option and output path is checked before any work starts.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import signal
import sys
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import numpy as np

from drake_cell import interrupt
from drake_cell.case import DRIVES, TABLE_FORMULAS, VIA_TIMINGS, Case, Drives
from drake_cell.cell.plant import Cell
from drake_cell.cell.presets import MODELS_DIR, PACKAGED_PRESETS, preset_path
from drake_cell.errors import DrakeCellError
from drake_cell.optimization.backends import BACKENDS
from drake_cell.optimization.cycle_time_sweep import SweepRange, sweep, write_sweep_csv
from drake_cell.optimization.solution import Solution
from drake_cell.optimization.solve import TASK_RANGE_ABOVE, TASK_RANGE_BELOW, optimize, task_cycle_time_range
from drake_cell.output import check_distinct, check_writable
from drake_cell.paper import DEFAULT_WORKERS
from drake_cell.paper.layout import DEFAULT_GRID, LayoutGrid
from drake_cell.pipeline.evaluation import Evaluation, evaluate
from drake_cell.timing import Timing
from drake_cell.trajectories.bspline import TRAJECTORIES


def number(text: str) -> float:
    """A number of the command line, as float() reads it but for Python's digit separators: '0_6' is a typo,
    not 6 (argparse names the option and the value where this raises)."""
    if "_" in text:
        raise ValueError(text)
    return float(text)


def whole_number(text: str) -> int:
    """A whole number of the command line (no digit separators, as number())."""
    if "_" in text:
        raise ValueError(text)
    return int(text)


def parse_floats(text: str, what: str) -> list[float]:
    """'1,2.5,3' -> [1.0, 2.5, 3.0]; DrakeCellError naming ``what`` otherwise."""
    try:
        return [number(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise DrakeCellError(f"{what}: expected comma-separated numbers, got {text!r}") from None


def print_json(data: dict) -> None:
    """One JSON object on stdout; a non-finite number is an error (JSON has no NaN or Infinity)."""
    try:
        print(json.dumps(data, indent=2, allow_nan=False))
    except ValueError:
        raise DrakeCellError("the result is not finite: it cannot be printed as JSON") from None


# ---- the case --------------------------------------------------------------------------
def add_case_arguments(p: argparse.ArgumentParser) -> None:
    """The flags that choose the study case, shared by every command that evaluates a timing."""
    p.add_argument("config", help=f"preset YAML, or a packaged preset's name: {', '.join(PACKAGED_PRESETS)}")
    p.add_argument("--robot-only", action="store_true", help="the robot alone; the table stays at its zero position")
    p.add_argument("--no-regen", action="store_true", help="non-regenerative drives with braking resistors (per-drive)")
    p.add_argument(
        "--drives", choices=DRIVES, default=None,
        help="regenerative (default), per-drive braking resistors (as --no-regen) or a shared DC bus",
    )  # fmt: skip
    p.add_argument(
        "--via-timing", choices=VIA_TIMINGS, default="synchronized",
        help="the redundant cell's via-points: each where the table is at its pass time, the task done in the "
        "workpiece frame (synchronized, default); or as the paper times them, the first with the table at its "
        "start, the rest at its end, which misses the via-points by the table's offset (paper)",
    )  # fmt: skip
    p.add_argument(
        "--table-formula", choices=TABLE_FORMULAS, default="corrected",
        help="the table's energy by the corrected or the printed Eq. 21",
    )  # fmt: skip
    p.add_argument("--json", action="store_true", help="print one JSON object")


def add_branch_argument(p: argparse.ArgumentParser, default_words: str) -> None:
    p.add_argument(
        "--branch", default=None,
        help=f"the arm's IK branch: elbow+ or elbow- for a SCARA, B1, B2, ... for another arm ({default_words})",
    )  # fmt: skip


def case_from_args(args: argparse.Namespace) -> Case:
    if args.no_regen and args.drives not in (None, "per-drive"):
        raise DrakeCellError(f"--no-regen: means --drives per-drive, not --drives {args.drives}")
    drives = Drives.of(args.drives) if args.drives else Drives.PER_DRIVE if args.no_regen else Drives.REGENERATIVE
    return Case(
        drives=drives,
        robot_only=args.robot_only,
        via_timing=args.via_timing,
        table_formula=args.table_formula,
        position_limits=getattr(args, "position_limits", False),  # a flag of optimize and sweep
    )


# ---- evaluate --------------------------------------------------------------------------
# A via-point missed by more than this is said in words (the task is then not done as given).
VIA_MISS_SAID_M = 1e-3


def via_point_text(e: Evaluation) -> list[str]:
    """The IK branch and the largest via-point miss, in words where it exceeds VIA_MISS_SAID_M."""
    miss = e.via_point_miss_m
    branch = "" if e.branch is None else f"IK branch {e.branch.name}; "
    if miss is None:
        return [f"{branch}via-point misses not recorded (a file written before 0.2.0)"]
    k = int(np.argmax(miss))
    lines = [f"{branch}largest via-point miss {1e3 * miss[k]:.3f} mm (via-point {k + 1}, in its own frame)"]
    if miss[k] > VIA_MISS_SAID_M:
        missed = ", ".join(str(i + 1) for i in np.flatnonzero(miss > VIA_MISS_SAID_M))
        why = " under the paper's via timing (--via-timing synchronized reaches them)"
        lines.append(
            f"the tool does not reach via-point(s) {missed} (more than {1e3 * VIA_MISS_SAID_M:g} mm off)"
            + (why if e.case.via_timing == "paper" and not e.case.robot_only else "")
        )
    return lines


def format_evaluation(e: Evaluation) -> str:
    """A table of the energy per motor and of the table, of every peak against its limit, and of
    each joint's range against the URDF's position limits; the IK branch and the via-point misses."""
    p, lim, names = e.peaks, e.limits, e.joint_names
    ta = e.accel_time_s
    family, times = "", "segment times"
    if e.bspline is not None:
        family = f"; free-form B-spline of {e.bspline.num_control_points()} control points"
        times = "pass-time intervals"
    lines = [
        f"case: {e.case.configuration}, {e.case.drives} drives, via timing {e.case.via_timing}, "
        f"table formula {e.case.table_formula}{family}",
        f"cycle time T = {e.cycle_time_s:.4f} s; {times} "
        + ", ".join(f"{t:.4f}" for t in e.segment_times_s)
        + (f" s; t_a = {ta:.4f} s (t_a/T = {ta / e.cycle_time_s:.3f})" if ta is not None else " s"),
        *via_point_text(e),
        "",
        f"{'energy [J]':<22}" + "".join(f"{n:>10}" for n in names) + f"{'table':>10}{'total':>10}",
        f"{'':<22}"
        + "".join(f"{v:>10.4f}" for v in e.energy_per_motor_J)
        + f"{e.energy_table_J:>10.4f}{e.energy_total_J:>10.4f}",
        "",
        f"{'peak (limit)':<22}" + "".join(f"{n:>20}" for n in names),
    ]
    rows = [
        ("motor torque [N m]", p.motor_torque_Nm, lim.motor_torque_Nm),
        ("motor power [W]", p.motor_power_W, lim.motor_power_W),
        ("speed [rad/s | m/s]", p.speed, lim.speed),
        ("accel [/s^2]", p.acceleration, lim.acceleration),
        ("jerk [/s^3]", p.jerk, lim.jerk),
    ]
    for name, val, bound in rows:
        cells = "".join(f"{f'{v:.3f} ({b:g})' + ('!' if v > b else ' '):>20}" for v, b in zip(val, bound, strict=True))
        lines.append(f"{name:<22}{cells}")
    if any(np.any(v > b) for _, v, b in rows):
        lines.append("! marks a peak above its limit")
    lo, hi = np.round(e.joint_range, 3) + 0.0  # no -0.000
    low, up = e.position_limits
    beyond = e.outside_position_limits > 0
    cells = "".join(
        f"{f'{a:.3f}..{b:.3f}' + ('!' if out else ' '):>20}" for a, b, out in zip(lo, hi, beyond, strict=True)
    )
    lines += ["", f"{'range [rad | m]':<22}{cells}"]
    lines.append(f"{'URDF limits':<22}" + "".join(f"{f'{a:g}..{b:g}':>19} " for a, b in zip(low, up, strict=True)))
    if np.any(beyond):
        lines.append("! marks a joint beyond its URDF limits (not a constraint of Eq. 22; see --position-limits)")
    return "\n".join(lines)


def cmd_evaluate(args: argparse.Namespace) -> int:
    if args.robot_only and args.accel_time is not None:
        raise DrakeCellError(
            f"--accel-time: the table's, but --robot-only keeps the table at rest (got {args.accel_time:g} s)"
        )
    timing = Timing(tuple(parse_floats(args.segment_times, "--segment-times")), args.accel_time)
    result = evaluate(Cell.from_yaml(args.config), case_from_args(args), timing, branch=args.branch)
    if args.json:
        print_json(result.to_json())
    else:
        print(format_evaluation(result))
    return 0


# ---- optimize, sweep -------------------------------------------------------------------
def format_solution(s: Solution) -> str:
    head = (
        f"{s.status.value} ({s.solver}, {s.evaluations} gradient evaluations, {s.solve_time_s:.3f} s, start "
        f"'{s.start}'{', IK branch ' + s.branch if s.branch else ''}; {s.limits_text})"
    )
    if s.cycle_time_range_s is not None:
        lo, hi = s.cycle_time_range_s
        head += f"\ncycle time free in [{lo:g}, {hi:g}] s"
        if s.at_bound is not None:
            option = "--t-min" if s.at_bound == "lower" else "--t-max"
            head += f"; at its {s.at_bound} bound: the least energy may lie beyond it (widen {option})"
    return head + ("\n" + format_evaluation(s.evaluation) if s.evaluation is not None else "")


def cmd_optimize(args: argparse.Namespace) -> int:
    if not args.free_cycle_time and (args.t_min is not None or args.t_max is not None):
        option = "--t-min" if args.t_min is not None else "--t-max"
        raise DrakeCellError(f"{option}: a bound of --free-cycle-time, not of --cycle-time {args.cycle_time:g}")
    cell, case = Cell.from_yaml(args.config), case_from_args(args)
    if args.free_cycle_time:
        t_min, t_max = args.t_min, args.t_max
        if t_min is None or t_max is None:  # the task's own range where not given
            task_min, task_max = task_cycle_time_range(cell, case)
            t_min, t_max = task_min if t_min is None else t_min, task_max if t_max is None else t_max
        rec = optimize(
            cell,
            case,
            cycle_time_range=(t_min, t_max),
            solver=args.solver,
            trajectory=args.trajectory,
            branch=args.branch,
        )
        what = f"cycle time in [{t_min:g}, {t_max:g}] s"
    else:
        rec = optimize(
            cell, case, cycle_time=args.cycle_time, solver=args.solver, trajectory=args.trajectory, branch=args.branch
        )
        what = f"cycle time {args.cycle_time:g} s"
    if args.json:
        print_json(rec.to_json())
    else:
        print(format_solution(rec))
    if not rec.success:
        raise DrakeCellError(f"{what}: {rec.status.value}; {rec.limits_text}")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    sweep_range = SweepRange.from_arguments(args)
    check_writable(args.output)
    check_distinct(args.output, preset_path(args.config))
    case = case_from_args(args)
    result = sweep(
        Cell.from_yaml(args.config),
        case,
        sweep_range,
        args.solver,
        progress=sys.stderr.isatty(),
        trajectory=args.trajectory,
    )
    label = case.label if args.trajectory == "434" else f"{case.label}, {args.trajectory}"
    write_sweep_csv({label: result}, args.output)
    best = result.best()
    summary = {
        "output": args.output,
        "points": len(result.solutions),
        "shortest_feasible_s": result.shortest_feasible_s,
        "stopped_at_s": result.stopped_at_s,
        "stop_reason": None if result.stopped_at_s is None else result.solutions[-1].limits_text,
        "best": None if best is None else {"cycle_time_s": best[0], "energy_J": best[1].energy_total_J},
    }
    if args.json:
        print_json(summary)
        return 0
    stop = result.solutions[-1]
    print(
        f"wrote {args.output}: {summary['points']} cycle times; shortest feasible {summary['shortest_feasible_s']} s"
        + ("" if best is None else f"; least energy {best[1].energy_total_J:.4f} J at T = {best[0]:g} s")
        + (
            ""
            if result.stopped_at_s is None
            else f"; stopped at T = {result.stopped_at_s:g} s ({stop.status.value}: {summary['stop_reason']})"
        )
    )
    return 0


# ---- animate, reproduce, calibrate -------------------------------------------------------
def cmd_animate(args: argparse.Namespace) -> int:
    """``drake-cell animate OPTIMUM.json [...] -o FILE.html``: the optima side by side in one page."""
    from drake_cell.render.animate import check_frame_rate, export_animation, load_optimum

    check_frame_rate(args.fps)
    check_writable(args.output)
    check_distinct(args.output, *args.optimum)
    optima = [load_optimum(p) for p in args.optimum]
    try:
        out = export_animation(optima, Path(args.output), args.label or None, args.fps)
    except OSError as e:
        raise DrakeCellError(f"{args.output}: cannot write the page ({e.strerror or e})") from None
    print(f"written: {out}")
    return 0


def cmd_trajectory(args: argparse.Namespace) -> int:
    """``drake-cell trajectory OPTIMUM.json --rate HZ -o FILE.csv``: the optimum's motion sampled for a controller."""
    from drake_cell.output import write_atomic
    from drake_cell.render.animate import load_optimum
    from drake_cell.render.export import check_rate, trajectory_csv

    rate, out = check_rate(args.rate), check_writable(args.output)
    check_distinct(out, args.optimum)
    cell, evaluation = load_optimum(args.optimum)
    text = trajectory_csv(cell, evaluation, rate)
    try:
        write_atomic(out, text)
    except OSError as e:
        raise DrakeCellError(f"{out}: cannot write the trajectory ({e.strerror or e})") from None
    print(f"wrote {out}: {text.count(chr(10)) - 1} samples at {rate:g} Hz over T = {evaluation.cycle_time_s:g} s")
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    from drake_cell.paper.reproduce import PRESETS, reproduce

    presets = {p: MODELS_DIR / f"{p}.yaml" for p in PRESETS}
    missing = [str(v) for v in presets.values() if not v.is_file()]
    if missing:
        raise DrakeCellError(
            f"preset {missing[0]} is missing (models/paper_calibrated.yaml comes from `drake-cell calibrate`)"
        )
    summary = reproduce(
        Path(args.output),
        presets,
        SweepRange.from_arguments(args),
        args.workers,
        not args.no_animation,
        progress=sys.stderr.isatty(),
        paper_only=args.paper_only,
        layout_grid=LayoutGrid.parse(args.layout_grid),
    )
    print(f"wrote {args.output}/REPORT.md, summary.json, index.html in {summary['reproduce_wall_s']:.1f} s")
    return 0


def cmd_calibrate(args: argparse.Namespace) -> int:
    from drake_cell.output import write_atomic
    from drake_cell.paper.calibrate import UNKNOWNS, calibrate, calibrated_yaml

    out, literal = check_writable(args.output), preset_path(args.literal)
    if out.exists() and not out.is_file():  # the fit record is written beside it
        raise DrakeCellError(f"{out}: expected a regular file for the calibrated preset")
    check_distinct(out, literal)
    record = check_writable(Path(args.output).with_suffix(".fit.json"))
    config, fit = calibrate(literal, args.max_evaluations)
    write_atomic(out, calibrated_yaml(literal.read_text(), config, fit))
    write_atomic(record, json.dumps(fit.to_json(), indent=2, allow_nan=False) + "\n")
    print(f"wrote {out} and {record}: " + ", ".join(
        f"{u.field} = {v:.4g} +- {e:.2g}" for u, v, e in zip(UNKNOWNS, fit.values, fit.standard_errors, strict=True)
    ))  # fmt: skip
    print(f"largest relative error {100 * np.max(np.abs(fit.residuals)):.1f} %")
    return 0


# ---- the parser ------------------------------------------------------------------------
class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line and exit code 2, as argparse does, without the usage block
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="drake-cell", description=(__doc__ or "drake-cell").splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("evaluate", help="energy and peaks of one timing")
    add_case_arguments(p)
    p.add_argument("--segment-times", required=True, help="T1,...,T(N-1) in s")
    p.add_argument("--accel-time", type=number, default=None, help="table acceleration time t_a in s (default T/3)")
    add_branch_argument(p, "default: the preset's")
    p.set_defaults(func=cmd_evaluate)

    def solve_options(p: argparse.ArgumentParser) -> None:
        add_case_arguments(p)
        p.add_argument("--solver", choices=sorted(BACKENDS), default="snopt", help="SNOPT (default) or IPOPT")
        p.add_argument(
            "--position-limits", action="store_true",
            help="keep every joint within the URDF's position limits (a constraint beyond the paper's Eq. 22)",
        )  # fmt: skip
        p.add_argument(
            "--trajectory", choices=TRAJECTORIES, default="434",
            help="the paper's 434 spline (default), or beyond it a free-form B-spline through the via-points",
        )  # fmt: skip

    p = sub.add_parser("optimize", help="energy-optimal timing for a cycle time, or the optimal cycle time")
    solve_options(p)
    add_branch_argument(p, "default: every branch within the joint limits, the least energy")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--cycle-time", type=number, help="T in s")
    g.add_argument(
        "--free-cycle-time", action="store_true",
        help="T is a decision variable too, in [--t-min, --t-max]; an optimum at either end says so",
    )  # fmt: skip
    task_words = "the shortest cycle time at which the chord-length timing keeps every limit"
    p.add_argument(
        "--t-min", type=number, default=None,
        help=f"lower bound of T with --free-cycle-time (s; default {task_words}, divided by {TASK_RANGE_BELOW:g})",
    )  # fmt: skip
    p.add_argument(
        "--t-max", type=number, default=None,
        help=f"upper bound of T with --free-cycle-time (s; default {TASK_RANGE_ABOVE:g} times {task_words})",
    )  # fmt: skip
    p.set_defaults(func=cmd_optimize)

    p = sub.add_parser("sweep", help="the optimum at each T from long to short (Figs. 2, 7)")
    solve_options(p)
    SweepRange.add_arguments(p, number)
    p.add_argument("-o", "--output", required=True, help="CSV file to write")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("animate", help="the optimal motions as a standalone Meshcat HTML page")
    p.add_argument("optimum", nargs="+", help="optimum JSON (drake-cell optimize --json); several side by side")
    p.add_argument("-o", "--output", required=True, help="the HTML file to write")
    p.add_argument("--label", action="append", help="a label per optimum, in order (default: from its case)")
    p.add_argument("--fps", type=number, default=30.0, help="frames per second of trajectory time (default 30)")
    p.set_defaults(func=cmd_animate)

    p = sub.add_parser("trajectory", help="an optimum's joint motion at a fixed rate, as CSV for a controller")
    p.add_argument("optimum", help="optimum JSON (drake-cell optimize --json)")
    p.add_argument("--rate", type=number, required=True, help="samples per second (Hz)")
    p.add_argument("-o", "--output", required=True, help="the CSV file to write")
    p.set_defaults(func=cmd_trajectory)

    p = sub.add_parser("reproduce", help="the paper's study end to end, both presets, into a folder")
    p.add_argument("-o", "--output", default="results", help="output folder (default results)")
    SweepRange.add_arguments(p, number)
    p.add_argument(
        "--workers", type=whole_number, default=DEFAULT_WORKERS,
        help=f"processes (default {DEFAULT_WORKERS}; at most the machine's cores)",
    )  # fmt: skip
    p.add_argument("--no-animation", action="store_true", help="skip the Meshcat HTML animations")
    p.add_argument("--paper-only", action="store_true", help="the paper's study alone (no section beyond it)")
    p.add_argument(
        "--layout-grid",
        default=str(DEFAULT_GRID),
        help=f"placements along x, along y and strokes of the layout study (default {DEFAULT_GRID})",
    )
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("calibrate", help="identify the values the paper leaves out; writes the calibrated preset")
    p.add_argument("--literal", default=str(MODELS_DIR / "paper_literal.yaml"), help="the literal preset")
    p.add_argument(
        "-o", "--output", default=str(MODELS_DIR / "paper_calibrated.yaml"), help="calibrated preset to write"
    )
    p.add_argument("--max-evaluations", type=whole_number, default=40, help="model evaluations of the least squares")
    p.set_defaults(func=cmd_calibrate)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    interrupts = []

    def on_signal(signum, frame):
        interrupts.append(signum)
        interrupt.note()  # for a solver that swallows the KeyboardInterrupt
        raise KeyboardInterrupt

    # Ctrl-C and SIGTERM raise KeyboardInterrupt (also where the shell started us ignoring SIGINT), so that
    # every block's cleanup runs (a pool's workers stopped, a partial folder removed); Drake's log keeps its
    # warnings but not the internal Meshcat server's "listening" line.
    previous_handlers = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    drake_log = logging.getLogger("drake")
    previous_level = drake_log.level
    drake_log.setLevel(logging.WARNING)
    try:
        with np.errstate(all="ignore"):  # an overflow in an absurd model is no warning here: its result is checked
            code = args.func(args)
        sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's flush at exit
        return code
    except BrokenPipeError:  # the reader of stdout went away (e.g. `| head -1`): end quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # the flush at exit writes nowhere
        return 0
    except OSError as e:  # an I/O failure, most often of the standard output (`> /dev/full`): not the user's input
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # nothing more is written there
        where = e.filename or "the standard output"
        print(f"drake-cell {args.command}: error: cannot write {where} ({e.strerror or e})", file=sys.stderr)
        return 1
    except BaseException as e:
        if isinstance(e, KeyboardInterrupt) or interrupts:  # a solver may wrap the interrupt in its own error
            terminated = signal.SIGTERM in interrupts
            print(f"drake-cell {args.command}: {'terminated' if terminated else 'interrupted'}", file=sys.stderr)
            return 128 + (signal.SIGTERM if terminated else signal.SIGINT)
        if isinstance(e, DrakeCellError):  # one line, whatever text of the user's it quotes
            print(f"drake-cell {args.command}: error: " + str(e).replace("\n", "\\n"), file=sys.stderr)
            return 2
        if isinstance(e, BrokenProcessPool):  # not the user's mistake: no traceback, and not exit 2 either
            print(f"drake-cell {args.command}: error: a worker process ended abruptly (killed, or out of memory); "
                  "nothing was written", file=sys.stderr)  # fmt: skip
            return 1
        raise
    finally:
        for sig, handler in previous_handlers.items():
            signal.signal(sig, handler)
        interrupt.clear()
        drake_log.setLevel(previous_level)


def run() -> None:
    """The ``drake-cell`` program: main() on the command line's arguments, its prints on standard output.

    What native code writes into the process's standard output itself (SNOPT's "XXX Singular basis" lines,
    which its Fortran runtime may flush as late as the process's exit) goes to /dev/null instead, so that
    ``--json`` prints one JSON object and nothing else."""
    if sys.stdout is None:  # started with stdout closed (`>&-`): its output goes nowhere, as into a closed pipe
        sys.stdout = open(os.devnull, "w")
    stdout = sys.stdout
    own = os.dup(stdout.fileno())
    os.dup2(os.open(os.devnull, os.O_WRONLY), stdout.fileno())
    buffering = 1 if stdout.line_buffering else -1  # as Python's own: by line on a terminal
    sys.stdout = open(own, "w", buffering=buffering, encoding=stdout.encoding, errors=stdout.errors)
    sys.exit(main())


if __name__ == "__main__":
    run()

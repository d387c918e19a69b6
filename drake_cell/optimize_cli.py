"""`drake-cell optimize` and `drake-cell sweep`."""

from __future__ import annotations

import argparse
import json
import sys

from drake_cell.cli import add_case_arguments, case_from_args, evaluator_from_args
from drake_cell.errors import UserError
from drake_cell.optimize import SOLVERS, SolveRecord, optimize
from drake_cell.study import optimum_json


def format_record(record: SolveRecord) -> str:
    from drake_cell.cli import format_evaluation

    head = (
        f"{record.status} ({record.solver}, {record.iterations} gradient evaluations, "
        f"{record.solve_time_s:.3f} s, start '{record.start}', exact max violation {record.max_violation:.2g}; "
        f"nearest limit: {record.binding})"
    )
    return head + ("\n" + format_evaluation(record.evaluation) if record.evaluation is not None else "")


def cmd_optimize(args: argparse.Namespace) -> int:
    ev = evaluator_from_args(args)
    if args.free_cycle_time:
        if not 0 < args.t_min < args.t_max:
            raise UserError(f"--t-min/--t-max: expected 0 < t-min < t-max, got {args.t_min}, {args.t_max}")
        rec = optimize(ev, cycle_time_range=(args.t_min, args.t_max), solver=args.solver)
        what = f"cycle time in [{args.t_min:g}, {args.t_max:g}] s"
    else:
        if not args.cycle_time > 0:
            raise UserError(f"--cycle-time: expected a positive time in s, got {args.cycle_time}")
        rec = optimize(ev, cycle_time=args.cycle_time, solver=args.solver)
        what = f"cycle time {args.cycle_time:g} s"
    if args.json:
        print(json.dumps(optimum_json(rec, args.config), indent=2))
    else:
        print(format_record(rec))
    if not rec.success:
        raise UserError(f"{what}: {rec.status}, the limit that binds: {rec.binding}")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from drake_cell.sweep import sweep, write_sweep_csv

    ev = evaluator_from_args(args)
    result = sweep(ev, args.t_from, args.t_to, args.step, args.solver, progress=sys.stderr.isatty())
    write_sweep_csv({case_from_args(args).label: result}, args.output)
    best = result.best()
    summary = {
        "output": args.output,
        "points": len(result.records),
        "shortest_feasible_s": result.shortest_feasible_s,
        "stopped_at_s": result.stopped_at_s,
        "stop_reason": None if result.stopped_at_s is None else result.records[-1].binding,
        "best": None if best is None else {"cycle_time_s": best[0], "energy_J": best[1].evaluation.energy_total_J},
    }
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(
            f"wrote {args.output}: {summary['points']} cycle times; shortest feasible "
            f"{summary['shortest_feasible_s']} s"
            + ("" if best is None else f"; least energy {best[1].evaluation.energy_total_J:.4f} J at T = {best[0]:g} s")
            + (
                ""
                if result.stopped_at_s is None
                else f"; stopped at T = {result.stopped_at_s:g} s "
                f"({result.records[-1].status}: {summary['stop_reason']})"
            )
        )
    return 0


def _common(p: argparse.ArgumentParser) -> None:
    add_case_arguments(p)
    p.add_argument("--solver", choices=sorted(SOLVERS), default="snopt")
    p.add_argument(
        "--position-limits",
        action="store_true",
        help="keep every joint within the URDF's position limits (a constraint beyond the paper's Eq. 22)",
    )


def _optimize_parser(sub) -> None:
    p = sub.add_parser("optimize", help="energy-optimal timing for a cycle time, or the optimal cycle time")
    _common(p)
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--cycle-time", type=float, help="T in s")
    g.add_argument("--free-cycle-time", action="store_true", help="T is a decision variable too")
    p.add_argument("--t-min", type=float, default=2.0, help="lower bound of T with --free-cycle-time (s)")
    p.add_argument("--t-max", type=float, default=7.0, help="upper bound of T with --free-cycle-time (s)")
    p.set_defaults(func=cmd_optimize)


def _sweep_parser(sub) -> None:
    p = sub.add_parser("sweep", help="the optimum at each T from long to short (Figs. 2, 7)")
    _common(p)
    p.add_argument("--from", dest="t_from", type=float, default=7.0, help="longest T (s)")
    p.add_argument("--to", dest="t_to", type=float, default=2.0, help="shortest T (s)")
    p.add_argument("--step", type=float, default=0.1, help="step of T (s)")
    p.add_argument("-o", "--output", required=True, help="CSV file to write")
    p.set_defaults(func=cmd_sweep)


PARSERS = [_optimize_parser, _sweep_parser]

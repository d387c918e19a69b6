"""The ``drake-cell`` command line: evaluate, optimize, sweep, reproduce, calibrate, animate.

A user's mistake (a bad preset, a wrong number of segment times, an infeasible
request) ends with one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable

import numpy as np

from drake_cell.errors import UserError


def parse_floats(text: str, what: str) -> list[float]:
    """'1,2.5,3' -> [1.0, 2.5, 3.0]; UserError naming ``what`` otherwise."""
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise UserError(f"{what}: expected comma-separated numbers, got '{text}'") from None


def add_case_arguments(p: argparse.ArgumentParser) -> None:
    """The flags that choose the study case, shared by every command that evaluates a timing."""
    p.add_argument("config", help="preset YAML, e.g. models/paper_literal.yaml")
    p.add_argument("--robot-only", action="store_true", help="the SCARA alone; the table stays at q4 = 0")
    p.add_argument("--no-regen", action="store_true", help="non-regenerative SCARA drives")
    p.add_argument("--via-timing", choices=["paper", "synchronized"], default="paper")
    p.add_argument(
        "--table-formula",
        choices=["corrected", "printed"],
        default="corrected",
        help="the table's energy by the corrected or the printed Eq. 21",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")


def case_from_args(args: argparse.Namespace):
    from drake_cell.evaluate import Case

    return Case(
        robot_only=args.robot_only,
        regenerative=not args.no_regen,
        via_timing=args.via_timing,
        table_formula=args.table_formula,
        position_limits=getattr(args, "position_limits", False),  # a flag of optimize and sweep
    )


def evaluator_from_args(args: argparse.Namespace):
    from drake_cell.cell import Cell
    from drake_cell.config import load_config
    from drake_cell.evaluate import Evaluator

    return Evaluator(Cell(load_config(args.config)), case_from_args(args))


def format_evaluation(ev) -> str:
    """A table of the energy per motor and of the table, of every peak against its limit, and of
    each joint's range against the URDF's position limits."""
    e, p, lim = ev, ev.peaks, ev.limits
    lines = [
        f"case: {e.case.label}, via timing {e.case.via_timing}, table formula {e.case.table_formula}",
        f"cycle time T = {e.cycle_time_s:.4f} s; segment times "
        + ", ".join(f"{t:.4f}" for t in e.segment_times_s)
        + (
            f" s; t_a = {e.accel_time_s:.4f} s (t_a/T = {e.accel_time_s / e.cycle_time_s:.3f})"
            if e.accel_time_s is not None
            else " s"
        ),
        "",
        f"{'energy [J]':<22}{'j1':>10}{'j2':>10}{'j3':>10}{'table':>10}{'total':>10}",
        f"{'':<22}"
        + "".join(f"{v:>10.4f}" for v in e.energy_per_motor_J)
        + f"{e.energy_table_J:>10.4f}{e.energy_total_J:>10.4f}",
        "",
        f"{'peak (limit)':<22}{'j1':>20}{'j2':>20}{'j3':>20}",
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
    ev = evaluator_from_args(args)
    T = parse_floats(args.segment_times, "--segment-times")
    result = ev.evaluate(T, args.accel_time)
    print(json.dumps(result.to_json_dict(), indent=2) if args.json else format_evaluation(result))
    return 0


def _evaluate_parser(sub) -> None:
    p = sub.add_parser("evaluate", help="energy and peaks of one timing")
    add_case_arguments(p)
    p.add_argument("--segment-times", required=True, help="T1,...,T(N-1) in s")
    p.add_argument("--accel-time", type=float, default=None, help="table acceleration time t_a in s (default T/3)")
    p.set_defaults(func=cmd_evaluate)


# The command modules, each with PARSERS (functions adding a subparser); their order is `drake-cell --help`'s.
COMMAND_MODULES = ("drake_cell.optimize_cli", "drake_cell.reproduce", "drake_cell.animate")


def parsers() -> list[Callable]:
    """The functions that add the subcommands: evaluate here, the rest from the command modules present."""
    import importlib

    out: list[Callable] = [_evaluate_parser]
    for mod in COMMAND_MODULES:
        try:
            m = importlib.import_module(mod)
        except ModuleNotFoundError as e:
            if e.name != mod:
                raise
            continue
        out.extend(m.PARSERS)
    return out


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line and exit code 2, as argparse does, without the usage block
        self.exit(2, f"{self.prog}: error: {message}\n")


def main(argv: list[str] | None = None) -> int:
    parser = _Parser(prog="drake-cell", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for add in parsers():
        add(sub)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except UserError as e:
        print(f"drake-cell {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

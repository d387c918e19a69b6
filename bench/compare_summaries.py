"""Compares two `drake-cell reproduce` summaries number by number: what a change that must leave every number
as it was (a restructuring, a speed-up) is checked with.

    .venv/bin/python bench/compare_summaries.py BEFORE/summary.json AFTER/summary.json [--rtol 0]

Prints each entry that differs (its path, both values, the relative difference), then one line: how many entries
were compared and how many differ; exit code 1 if any does. Wall times (keys ending in ``elapsed_s`` or
``wall_s``) are not numbers of the model and are left out.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Iterator
from pathlib import Path

WALL_TIME_KEYS = ("elapsed_s", "wall_s")


def entries(obj, path: str = "") -> Iterator[tuple[str, object]]:
    """Every leaf of a JSON value as (path, value)."""
    if isinstance(obj, dict):
        for key, value in obj.items():
            if not key.endswith(WALL_TIME_KEYS):
                yield from entries(value, f"{path}/{key}")
    elif isinstance(obj, list):
        for i, value in enumerate(obj):
            yield from entries(value, f"{path}[{i}]")
    else:
        yield path, obj


def differ(a: object, b: object, rtol: float) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return not (a == b or math.isclose(a, b, rel_tol=rtol, abs_tol=0.0))
    return a != b


def main() -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("before", type=Path)
    parser.add_argument("after", type=Path)
    parser.add_argument("--rtol", type=float, default=0.0, help="relative tolerance (default 0: identical)")
    args = parser.parse_args()
    before = dict(entries(json.loads(args.before.read_text())))
    after = dict(entries(json.loads(args.after.read_text())))
    different = 0
    for path in sorted(before.keys() | after.keys()):
        a, b = before.get(path, "<missing>"), after.get(path, "<missing>")
        if differ(a, b, args.rtol):
            different += 1
            rel = ""
            if isinstance(a, (int, float)) and isinstance(b, (int, float)) and a:
                rel = f"  ({(b - a) / abs(a):+.2e})"
            print(f"{path}: {a!r} -> {b!r}{rel}")
    print(f"{len(before.keys() | after.keys())} entries compared, {different} differ")
    return 1 if different else 0


if __name__ == "__main__":
    sys.exit(main())

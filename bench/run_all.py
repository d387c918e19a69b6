"""`make bench`: runs every bench/bench_*.py, each printing its figures and merging them into results/bench.json.

Each benchmark module defines ``run() -> dict`` of figures; it times our code and,
in the same process, a baseline, so that the ratio is meaningful on any machine.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from drake_cell.output import merge_json  # noqa: E402

OUT = HERE.parent / "results" / "bench.json"


def main(names: list[str]) -> int:
    modules = sorted(HERE.glob("bench_*.py"))
    if names:
        modules = [m for m in modules if m.stem.removeprefix("bench_") in names]
    for path in modules:
        spec = importlib.util.spec_from_file_location(path.stem, path)
        assert spec is not None and spec.loader is not None  # a .py file of this folder
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        print(f"== {path.stem}")
        figures = mod.run()
        for k, v in figures.items():
            print(f"{k}: {v:.6g}" if isinstance(v, float) else f"{k}: {v}")
        merge_json(OUT, figures)
    print(f"written: {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

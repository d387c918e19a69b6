"""The package's layering: each subpackage imports only from its own layer and the layers below it.

From the bottom: the shared vocabulary at the root (errors, case, timing, output, interrupt), numerics,
trajectories, cell, pipeline, optimization, render, the paper's study, and at the top the command line. An
import from a higher layer (anywhere in a module, a function's body included) fails here, as does a module
that no layer names: a new module is placed in the tree on purpose.
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
from pathlib import Path

import pytest
from conftest import REPO

PACKAGE = REPO / "drake_cell"
LAYERS = [  # bottom to top
    {
        "drake_cell.errors",
        "drake_cell.case",
        "drake_cell.timing",
        "drake_cell.output",
        "drake_cell.interrupt",
        "drake_cell.lazy",
    },
    {"drake_cell.numerics"},
    {"drake_cell.trajectories"},
    {"drake_cell.cell"},
    {"drake_cell.pipeline"},
    {"drake_cell.optimization"},
    {"drake_cell.render"},
    {"drake_cell.paper"},
    {"drake_cell.cli", "drake_cell.console", "drake_cell"},  # the top: drake_cell/__init__ names the public API
]
SUBPACKAGES = sorted(p.name for p in PACKAGE.iterdir() if (p / "__init__.py").is_file())


def _module_name(path: Path) -> str:
    parts = path.relative_to(REPO).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _layer(module: str) -> int:
    """The layer of a drake_cell module: that of the longest prefix a layer names."""
    for prefix in sorted((p for layer in LAYERS for p in layer), key=len, reverse=True):
        if module == prefix or module.startswith(prefix + "."):
            return next(i for i, layer in enumerate(LAYERS) if prefix in layer)
    raise AssertionError(f"{module}: in no layer of tests/test_layers.py")


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every drake_cell module the file imports, at any depth of its code."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names if a.name.split(".")[0] == "drake_cell"]
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "drake_cell":
            # `from drake_cell.pkg import mod` imports the submodule drake_cell.pkg.mod where there is one
            for a in node.names:
                sub = f"{node.module}.{a.name}"
                is_module = (REPO / Path(*sub.split("."))).with_suffix(".py").is_file()
                found.append((node.lineno, sub if is_module else node.module))
    return found


MODULES = sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_module_imports_from_a_layer_above_its_own(path: Path):
    module = _module_name(path)
    if module == "drake_cell":  # the public API's lazy table names every layer, as strings
        return
    own = _layer(module)
    upward = [f"line {line}: {imported}" for line, imported in _imports(path) if _layer(imported) > own]
    assert upward == [], f"{module} (layer {own}) imports from above: {upward}"


def test_every_layer_names_a_package_or_module_that_exists():
    for layer in LAYERS:
        for name in layer:
            assert importlib.util.find_spec(name) is not None, name


@pytest.mark.parametrize("package", SUBPACKAGES)
def test_each_subpackage_names_its_public_api(package: str):
    """Each subpackage's __init__ re-exports its public names in __all__, none of them hiding a submodule."""
    module = importlib.import_module(f"drake_cell.{package}")
    assert module.__doc__ and module.__doc__.strip()
    assert module.__all__ and len(module.__all__) == len(set(module.__all__))
    submodules = {p.stem for p in (PACKAGE / package).glob("*.py")}
    for name in module.__all__:
        assert hasattr(module, name), f"drake_cell.{package}.{name}"
        assert name not in submodules, f"drake_cell.{package}.{name} hides the submodule of that name"


def test_the_public_api_is_unchanged():
    import drake_cell

    assert set(drake_cell.__all__) == {
        "Case", "Cell", "DrakeCellError", "Evaluation", "Peaks", "Solution", "Status", "SweepRange", "SweepResult",
        "Timing", "__version__", "evaluate", "optimize", "sweep",  # as in version 0.1.0
        "Drives", "InfeasibleError", "PresetError", "TaskError",  # one vocabulary of drives; the error kinds
    }  # fmt: skip
    assert set(drake_cell.__all__) == {*drake_cell._EXPORTS, "__version__"}  # every name lazily importable
    for name in drake_cell.__all__:
        assert getattr(drake_cell, name) is not None
    assert callable(drake_cell.optimize)  # the function, not the drake_cell.optimization subpackage

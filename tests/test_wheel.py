"""Packaging: the presets and the URDF are package data.

A wheel built from the project and installed into a fresh virtual environment runs
`drake-cell evaluate` on the packaged paper preset, `drake-cell reproduce` and `drake-cell
animate` from a directory that is not the project's; an editable install (what `make` does)
finds the top-level models/ folder. The fresh environments get drake, numpy, ... from this
interpreter's site-packages through a .pth file pointing at a folder of links to them, with
every drake_cell entry left out, so that only the installed drake_cell can be imported.
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import HANG_S
from pydrake.common.yaml import yaml_load

from drake_cell.cell.config import config_from_dict, config_to_dict

pytestmark = [pytest.mark.packaging, pytest.mark.slow]

REPO = Path(__file__).resolve().parents[1]
DEPENDENCIES = ("pydrake", "numpy", "scipy", "matplotlib", "tqdm")  # the modules pyproject's dependencies give
TIMES = "0.6,0.6,0.6,0.6,0.6"


def _run(cmd: list, cwd: Path, timeout: float = HANG_S) -> subprocess.CompletedProcess:
    """The command in a process group of its own, the whole group killed if it outlasts ``timeout``."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env["PYTHONNOUSERSITE"] = "1"
    p = subprocess.Popen(
        [str(c) for c in cmd], cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True,
    )  # fmt: skip
    try:
        out, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        p.communicate()
        pytest.fail(f"{cmd[:3]} still running after {timeout} s: killed with its process group")
    return subprocess.CompletedProcess(p.args, p.returncode, out, err)


def _version(dist: str) -> tuple[int, ...] | None:
    """The installed distribution's (major, minor), without importing it; None if it is not installed."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return tuple(int(p) for p in version(dist).split(".")[:2] if p.isdigit())
    except PackageNotFoundError:
        return None


def _can_build_without_isolation() -> bool:
    """Whether this interpreter's setuptools builds the project (pyproject: setuptools>=68; before 70.1 bdist_wheel
    is the wheel package's)."""
    setuptools = _version("setuptools")
    return setuptools is not None and (setuptools >= (70, 1) or setuptools >= (68,) and _version("wheel") is not None)


def _pip(args: list, cwd: Path, python: Path | None = None) -> subprocess.CompletedProcess:
    """pip acting on the environment of ``python`` (default this interpreter's); a build without isolation when
    setuptools can, else pip's usual isolated build, which needs setuptools from the index: a skip without it."""
    if _can_build_without_isolation():
        args = [*args, "--no-build-isolation"]
    if python is None:
        pip = [sys.executable, "-m", "pip"]
    elif _pip_has_python_option():
        pip = [sys.executable, "-m", "pip", "--python", python]
    else:
        pip = [python, "-m", "pip"]  # the fresh venv's own pip (see _fresh_venv)
    r = _run([*pip, *args], cwd)
    if r.returncode != 0 and "installing build dependencies: finished with status 'error'" in r.stdout.lower():
        pytest.skip(
            "cannot build offline: setuptools here is older than 68 or has no bdist_wheel, and pip cannot fetch "
            "a newer one for an isolated build"
        )
    assert r.returncode == 0, r.stdout + r.stderr
    return r


def _pip_has_python_option() -> bool:
    """pip >= 22.3 installs into another interpreter's environment (--python): no pip needed in the fresh venv."""
    return (_version("pip") or (0,)) >= (22, 3)


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("packaging")


@pytest.fixture(scope="module")
def source(work: Path) -> Path:
    """A copy of the project (its top-level files, drake_cell/, models/): the build writes build/ and *.egg-info
    into the source tree, and a stale build/ of the checkout must not end up in the wheel."""
    if importlib.util.find_spec("pip") is None:
        pytest.skip("no pip in this interpreter to build the wheel with")
    src = work / "src"
    src.mkdir()
    for f in REPO.iterdir():
        if f.is_file():
            shutil.copy2(f, src / f.name)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for d in ("drake_cell", "models"):
        shutil.copytree(REPO / d, src / d, ignore=ignore)
    return src


@pytest.fixture(scope="module")
def dependencies(work: Path) -> Path:
    """A folder of links to the entries of the site-packages that hold the dependencies, without drake_cell's."""
    out = work / "dependencies"
    out.mkdir()
    for site in dict.fromkeys(Path(importlib.util.find_spec(m).origin).parent.parent for m in DEPENDENCIES):
        for entry in site.iterdir():
            name = entry.name.lower()
            if name.startswith(("drake_cell", "__editable__")) or name.endswith(".pth") or (out / entry.name).exists():
                continue
            (out / entry.name).symlink_to(entry)
    return out


def _fresh_venv(path: Path, dependencies: Path, install: list) -> Path:
    """A new venv at ``path`` that imports the dependencies through a .pth file, with ``install`` (pip install
    arguments) installed without dependencies. pip sees no drake_cell in it before (the links leave it out)."""
    without_pip = ["--without-pip"] if _pip_has_python_option() else []
    r = _run([sys.executable, "-m", "venv", *without_pip, path], path.parent)
    assert r.returncode == 0, r.stderr
    python = path / "bin" / "python"
    site = _run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], path.parent)
    Path(site.stdout.strip(), "_drake_cell_test_dependencies.pth").write_text(f"{dependencies}\n")
    _pip(["install", "--no-deps", *install], path.parent, python)
    return path


def _where(venv: Path, cwd: Path) -> dict:
    """Where the venv imports drake_cell from, and its models folder."""
    code = (
        "import json, drake_cell, drake_cell.cli, drake_cell.cell.presets as p\n"
        "print(json.dumps({'path': list(drake_cell.__path__), 'cli': drake_cell.cli.__file__,"
        " 'models': str(p.MODELS_DIR), 'presets': p.PACKAGED_PRESETS}))"
    )
    r = _run([venv / "bin" / "python", "-c", code], cwd)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def _evaluate_paper_preset(venv: Path, cwd: Path) -> None:
    r = _run(
        [
            venv / "bin" / "drake-cell",
            "evaluate",
            "paper_literal",
            "--via-timing",
            "paper",
            "--segment-times",
            TIMES,
            "--json",
        ],
        cwd,
    )
    assert r.returncode == 0, r.stderr
    total = json.loads(r.stdout)["energy_J"]["total"]
    assert math.isfinite(total) and total > 0


def test_wheel_installed_in_a_fresh_venv_runs_from_any_directory(work: Path, source: Path, dependencies: Path):
    _pip(["wheel", "--no-deps", "-w", work / "dist", "."], source)
    (wheel,) = (work / "dist").glob("drake_cell-*.whl")
    venv = _fresh_venv(work / "wheel_venv", dependencies, ["--no-index", wheel])
    site = next((venv / "lib").glob("python*/site-packages"))
    cwd = work / "elsewhere"
    cwd.mkdir()

    where = _where(venv, cwd)
    assert where["path"] == [str(site / "drake_cell")]  # the wheel's drake_cell, no other portion
    assert Path(where["cli"]).parent == site / "drake_cell"
    assert Path(where["models"]) == site / "drake_cell" / "models"
    assert {"paper_calibrated", "paper_literal"} <= set(where["presets"])
    assert {f.name for f in (site / "drake_cell" / "models").iterdir()} >= {
        "paper_literal.yaml",
        "paper_calibrated.yaml",
        "scara_cell.urdf",
    }

    _evaluate_paper_preset(venv, cwd)

    cheap = ["--from", "3", "--to", "2.9", "--step", "0.1", "--no-animation", "--paper-only"]
    r = _run([venv / "bin" / "drake-cell", "reproduce", "-o", "out", *cheap], cwd)
    assert r.returncode == 0, r.stderr
    out = cwd / "out"
    assert (out / "REPORT.md").read_text().strip()
    json.loads((out / "summary.json").read_text())
    optimum = out / "paper_literal" / "regen" / "optimum_robot_only.json"
    written = json.loads(optimum.read_text())
    assert written["status"] == "optimal", written["detail"]
    urdf = Path(written["preset"]["urdf"])  # the preset's data, its URDF the installed package's, by absolute path
    assert urdf.is_absolute() and urdf == site / "drake_cell" / "models" / "scara_cell.urdf"
    packaged = yaml_load(filename=str(site / "drake_cell" / "models" / "paper_literal.yaml"))
    # the packaged paper preset, field by field (the written one leaves out the optional fields at their defaults)
    read = [config_to_dict(config_from_dict({**d, "urdf": str(urdf)})) for d in (written["preset"], packaged)]
    assert read[0] == read[1]

    other = work / "other"  # animate from another directory than the one the optimum was written in
    other.mkdir()
    r = _run(
        [venv / "bin" / "drake-cell", "animate", os.path.relpath(optimum, other), "--fps", "5", "-o", "a.html"], other
    )
    assert r.returncode == 0, r.stderr
    assert (other / "a.html").stat().st_size > 0


def test_editable_install_finds_the_top_level_models_folder(work: Path, source: Path, dependencies: Path):
    venv = _fresh_venv(work / "editable_venv", dependencies, ["-e", source])
    cwd = work / "elsewhere_editable"
    cwd.mkdir()
    where = _where(venv, cwd)
    assert where["path"][0] == str(source / "drake_cell")
    assert Path(where["models"]) == source / "models"
    _evaluate_paper_preset(venv, cwd)

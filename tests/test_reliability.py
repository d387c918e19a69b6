"""Reliability of the command line: Ctrl-C, output folders swapped whole, inputs checked before any work, clean output.

The interruptions are real: each command runs in its own process group and gets SIGINT (to the group, as a
terminal's Ctrl-C sends it, or to the process alone); it must end within 2 s with one line and exit code 130,
leaving no process of its group behind and the earlier results as they were.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import pty
import shlex
import signal
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path

import pytest
from conftest import HANG_S, PRESET, REPO

import drake_cell.cli as cli
import drake_cell.interrupt
import drake_cell.output as dio
import drake_cell.paper.reproduce
from drake_cell.case import Case
from drake_cell.cell.case_model import CaseModel
from drake_cell.errors import DrakeCellError
from drake_cell.optimization.solve import initial_guesses
from drake_cell.optimization.timing_program import TimingProblem

TIMES = "0.4,0.4,0.6,0.4,0.4"
STOP_WITHIN_S = 2.0


def _command(*argv: str) -> list[str]:
    return [sys.executable, "-m", "drake_cell.cli", *argv]


def _env() -> dict:
    """The environment of a user's shell: Python's output buffered (no PYTHONUNBUFFERED), this checkout first."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), *filter(None, [os.environ.get("PYTHONPATH")])])
    return env


def _processes() -> list[tuple[int, int, int, str]]:
    """Every live process as (pid, parent pid, process group, command line), from /proc."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:  # gone meanwhile
            continue
        state, parent, group = stat.rsplit(")", 1)[1].split()[:3]
        if state != "Z":
            found.append((int(entry.name), int(parent), int(group), cmdline))
    return found


def _group(pgid: int) -> list[str]:
    """The live processes of a process group, as 'pid command'."""
    return [f"{pid} {cmd[:120]}" for pid, _, group, cmd in _processes() if group == pgid]


def handles_signals(pid: int) -> bool:
    """Whether the command line's own signal handlers are installed (Linux: SigCgt in /proc/PID/status): its
    imports are done and its command runs. Python catches SIGINT from its start, so the bit that tells is
    SIGTERM's, which only the command line catches. (A fixed delay is not enough: under a loaded machine's, or
    a fresh clone's, imports, a signal came before the handler and ended the process by Python's own.)"""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    caught = next(line.split()[1] for line in status.splitlines() if line.startswith("SigCgt:"))
    return bool(int(caught, 16) & (1 << (signal.SIGTERM - 1)))


def handler_installed(then_s: float):
    """When to interrupt: ``then_s`` after the command line installed its signal handlers."""
    since = []

    def ready(pid: int) -> bool:
        if not since and handles_signals(pid):
            since.append(time.monotonic())
        return bool(since) and time.monotonic() - since[0] >= then_s

    return ready


def workers_started(then_s: float = 0.0):
    """When to interrupt: as soon as the process has started both pool workers (they are importing then), or
    ``then_s`` later."""
    since = []

    def ready(pid: int) -> bool:
        if not since and sum(p == pid and "spawn_main" in cmd for _, p, _, cmd in _processes()) >= 2:
            since.append(time.monotonic())
        return bool(since) and time.monotonic() - since[0] >= then_s

    return ready


def _interrupt(
    argv: list[str],
    when,
    to_group: bool = True,
    ignored: bool = False,
    cwd=REPO,
    kill_worker: bool = False,
    sig: int = signal.SIGINT,
    env: dict | None = None,
):
    """Runs the command in a new process group, sends ``sig`` when ``when(pid)`` says so (or, with
    ``kill_worker``, SIGKILL to one of its pool's workers); returns (exit code, seconds from the signal to the
    exit, stdout, stderr, the group's processes left 0.5 s later)."""

    def child_setup():  # a script's `cmd &` starts it with SIGINT ignored: it must stop all the same
        if ignored:
            signal.signal(signal.SIGINT, signal.SIG_IGN)

    p = subprocess.Popen(
        _command(*argv), cwd=cwd, env={**_env(), **(env or {})}, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, start_new_session=True, preexec_fn=child_setup,
    )  # fmt: skip
    deadline = time.monotonic() + 60
    while not when(p.pid) and p.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert p.poll() is None, f"the command ended before the interrupt: {p.communicate()}"
    t0 = time.monotonic()
    if kill_worker:
        os.kill(next(pid for pid, parent, _, cmd in _processes() if parent == p.pid and "spawn_main" in cmd), 9)
    else:
        (os.killpg if to_group else os.kill)(p.pid, sig)
    try:
        out, err = p.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        out, err = p.communicate()
        pytest.fail(f"still running 30 s after {signal.Signals(sig).name}: {err[-2000:]}")
    elapsed = time.monotonic() - t0
    time.sleep(0.5)
    left = _group(p.pid)
    if left:
        os.killpg(p.pid, signal.SIGKILL)
    return p.returncode, elapsed, out, err, left


def _earlier_results(folder: Path) -> dict[str, bytes]:
    """A results folder as an earlier run left it; returns its files and contents."""
    (folder / "paper_literal" / "regen").mkdir(parents=True)
    files = {
        "summary.json": b'{"earlier": true}\n',
        "REPORT.md": b"# earlier\n",
        "paper_literal/regen/sweep.csv": b"x\n",
    }
    for name, data in files.items():
        (folder / name).write_bytes(data)
    return files


def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


# ---- Ctrl-C ---------------------------------------------------------------------------------
# (Interrupted while Python still imports Drake, in the first few tenths of a second, a command ends with
# Python's own KeyboardInterrupt traceback: the interrupts below come once the command runs.)
@pytest.mark.parametrize(
    "when, to_group",
    [(workers_started, True), (lambda: workers_started(2.0), True), (lambda: workers_started(2.0), False)],
    ids=["group_while_workers_start", "group_while_workers_solve", "parent_alone"],
)
def test_ctrl_c_stops_reproduce_and_keeps_the_earlier_results(tmp_path, when, to_group):
    out = tmp_path / "results"
    earlier = _earlier_results(out)
    code, elapsed, stdout, err, left = _interrupt(
        ["reproduce", "-o", str(out), "--from", "7", "--to", "2", "--step", "0.1", "--no-animation"], when(), to_group
    )
    print(f"exit {code} {elapsed:.2f} s after SIGINT; stderr {err!r}")
    assert code == 130 and err == "drake-cell reproduce: interrupted\n" and stdout == ""
    assert elapsed < STOP_WITHIN_S
    assert left == [], "the pool's workers outlived the interrupt"
    assert _files(out) == earlier  # the earlier folder, untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results"]  # no half-written folder beside it


@pytest.mark.parametrize("to_group", [True, False], ids=["group", "parent_alone"])
def test_sigterm_stops_reproduce_its_workers_and_removes_its_partial_folder(tmp_path, to_group):
    """SIGTERM (a service manager's stop, a CI runner's time limit) ends the run as Ctrl-C does, with 143."""
    out = tmp_path / "results"
    earlier = _earlier_results(out)
    argv = ["reproduce", "-o", str(out), "--from", "7", "--to", "2", "--step", "0.1", "--no-animation"]
    code, elapsed, stdout, err, left = _interrupt(argv, workers_started(2.0), to_group, sig=signal.SIGTERM)
    print(f"exit {code} {elapsed:.2f} s after SIGTERM; stderr {err!r}")
    assert code == 143 and err == "drake-cell reproduce: terminated\n" and stdout == ""
    assert elapsed < STOP_WITHIN_S
    assert left == [], "the pool's workers outlived SIGTERM"
    assert _files(out) == earlier
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results"]


def test_workers_end_with_a_killed_parent_and_the_next_run_removes_its_partial_folder(tmp_path):
    """SIGKILL leaves the parent no time to stop its pool: the workers must see it gone and end by themselves,
    and the half-filled folder it left beside the results goes at the next run into the same folder."""
    out = tmp_path / "results"
    earlier = _earlier_results(out)
    argv = ["reproduce", "-o", str(out), "--from", "7", "--to", "2", "--step", "0.1", "--no-animation"]
    p = subprocess.Popen(
        _command(*argv), cwd=REPO, env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True,
    )  # fmt: skip
    ready, deadline = workers_started(2.0), time.monotonic() + 60
    while not ready(p.pid) and p.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert p.poll() is None, "reproduce ended before it was killed"
    os.kill(p.pid, signal.SIGKILL)
    p.wait(timeout=30)
    deadline = time.monotonic() + 10  # "within a few seconds"
    while _group(p.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    left = _group(p.pid)
    if left:
        os.killpg(p.pid, signal.SIGKILL)
    assert left == [], "the workers outlived their killed parent"
    assert _files(out) == earlier
    (stale,) = [e for e in tmp_path.iterdir() if e.name.endswith(".partial")]
    assert stale.name.startswith(f".results.{p.pid}.")
    with dio.replaced_folder(out, "summary.json") as new:
        assert not stale.exists()  # a dead run's folder goes; this run's own is kept
        (new / "summary.json").write_text("{}\n")
    assert sorted(e.name for e in tmp_path.iterdir()) == ["results"]


def test_a_partial_folder_of_a_live_run_is_left_alone(tmp_path):
    """Two runs into the same folder at once: neither removes the other's partial folder."""
    out = tmp_path / "results"
    sleeper = subprocess.Popen(["sleep", "30"])
    try:
        other = tmp_path / f".results.{sleeper.pid}.abc.partial"
        other.mkdir()
        with dio.replaced_folder(out, "summary.json") as new:
            (new / "summary.json").write_text("{}\n")
        assert other.is_dir()
    finally:
        sleeper.kill()
        sleeper.wait()


def numba_cache_holds(cache: Path, files: int, then_s: float = 0.0):
    """When to interrupt: ``then_s`` after numba's cache folder ``cache`` holds ``files`` files (numba writes
    two a compiled function, as it goes: the build is under way and writing)."""
    since = []

    def ready(pid: int) -> bool:
        if not since and cache.is_dir() and sum(1 for f in cache.rglob("*") if f.is_file()) >= files:
            since.append(time.monotonic())
        return bool(since) and time.monotonic() - since[0] >= then_s

    return ready


@pytest.mark.parametrize("files, then_s", [(1, 0.0), (10, 0.3), (12, 0.2), (14, 0.2), (14, 0.6)])
def test_ctrl_c_while_numba_builds_or_caches_is_one_line(tmp_path, files, then_s):
    """The first evaluation builds the compiled root finder and writes numba's cache (about 5 s, a function at a
    time): a Ctrl-C then, whatever step of it is running, is the same one line (llvmlite's ctypes callbacks
    printed "Exception ignored ... _raw_object_cache_notify" with a traceback when the interrupt came in them)."""
    cache = tmp_path / "numba_cache"  # empty: this process compiles
    argv = ["sweep", str(PRESET), "--from", "7", "--to", "2", "--step", "0.02", "-o", str(tmp_path / "s.csv")]
    code, elapsed, stdout, err, left = _interrupt(
        argv, numba_cache_holds(cache, files, then_s), env={"NUMBA_CACHE_DIR": str(cache)}
    )
    print(f"exit {code} {elapsed:.2f} s after SIGINT; stderr {err!r}")
    assert code == 130 and err == "drake-cell sweep: interrupted\n" and stdout == ""
    assert elapsed < STOP_WITHIN_S and left == []


def test_a_killed_worker_is_one_line_and_keeps_the_earlier_results(tmp_path):
    """A pool worker killed (by the OOM killer, say) ended reproduce with concurrent.futures' traceback."""
    out = tmp_path / "results"
    earlier = _earlier_results(out)
    argv = ["reproduce", "-o", str(out), "--from", "7", "--to", "2", "--step", "0.1", "--no-animation"]
    code, _, stdout, err, left = _interrupt(argv, workers_started(2.0), kill_worker=True)
    assert code == 1 and stdout == ""
    assert err == (
        "drake-cell reproduce: error: a worker process ended abruptly (killed, or out of memory); nothing was written\n"
    )
    assert left == [], "the other worker outlived the pool"
    assert _files(out) == earlier
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results"]


@pytest.mark.parametrize("ignored", [False, True], ids=["interactive", "started_ignoring_sigint"])
def test_ctrl_c_stops_a_sweep_inside_the_solver_with_one_line(tmp_path, ignored):
    """SNOPT turns the KeyboardInterrupt raised in its callback into its own RuntimeError: still one line, 130."""
    csv = tmp_path / "sweep.csv"
    code, elapsed, stdout, err, left = _interrupt(
        ["sweep", str(PRESET), "--from", "7", "--to", "2", "--step", "0.02", "-o", str(csv)],
        handler_installed(1.5),
        ignored=ignored,
    )
    print(f"exit {code} {elapsed:.2f} s after SIGINT; stderr {err!r}")
    assert code == 130 and err == "drake-cell sweep: interrupted\n" and stdout == ""
    assert elapsed < STOP_WITHIN_S and left == []
    assert list(tmp_path.iterdir()) == []  # no CSV, no temporary file


def test_ctrl_c_clears_the_progress_bar_before_its_line(tmp_path):
    """On a terminal the sweep shows a progress bar; the interrupt's line must not be appended to it."""
    leader, follower = pty.openpty()
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # 24 x 100: room for a bar
    p = subprocess.Popen(
        _command("sweep", str(PRESET), "--from", "7", "--to", "2", "--step", "0.02", "-o", str(tmp_path / "s.csv")),
        cwd=REPO, env=_env(), stdout=subprocess.DEVNULL, stderr=follower, start_new_session=True,
    )  # fmt: skip
    os.close(follower)
    ready, deadline = handler_installed(1.5), time.monotonic() + 60
    while not ready(p.pid) and p.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    os.killpg(p.pid, signal.SIGINT)
    assert p.wait(timeout=30) == 130
    screen = b""
    while True:
        try:
            chunk = os.read(leader, 65536)
        except OSError:  # the terminal's other end is closed
            break
        if not chunk:
            break
        screen += chunk
    os.close(leader)
    # what stays on each line of the screen: the text after its last carriage return (the terminal adds one
    # before every newline)
    lines = [line.rstrip("\r").rsplit("\r", 1)[-1].strip() for line in screen.decode(errors="replace").split("\n")]
    assert "sweep" in screen.decode(errors="replace") and "|" in screen.decode(errors="replace"), "no progress bar"
    assert [line for line in lines if line] == ["drake-cell sweep: interrupted"], screen[-400:]


# ---- a results folder is replaced whole -----------------------------------------------------
@pytest.fixture(params=["exchange", "two_renames"])
def swap(request, monkeypatch):
    """Both ways of swapping the folder in: Linux's atomic exchange, and the fallback of two renames."""
    if request.param == "two_renames":
        monkeypatch.setattr(dio, "_exchange", lambda a, b: False)
    return request.param


def test_a_finished_run_replaces_the_earlier_folder_whole(tmp_path, swap):
    out = tmp_path / "results"
    _earlier_results(out)
    (out / "bench.json").write_text("{}\n")  # another tool's file beside the results: kept
    with dio.replaced_folder(out, "summary.json") as new:
        (new / "paper_literal").mkdir()
        (new / "paper_literal" / "new.csv").write_text("new\n")
        (new / "summary.json").write_text("{}\n")
        assert _files(out)["REPORT.md"] == b"# earlier\n"  # the earlier folder stays until the end
    assert _files(out) == {"paper_literal/new.csv": b"new\n", "summary.json": b"{}\n", "REPORT.md": b"# earlier\n",
                           "bench.json": b"{}\n"}  # fmt: skip
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results"]
    assert oct(out.stat().st_mode & 0o777) == "0o755"


@pytest.mark.parametrize("error", [KeyboardInterrupt, DrakeCellError], ids=["interrupt", "error"])
def test_an_interrupted_run_leaves_the_earlier_folder_untouched(tmp_path, swap, error):
    out = tmp_path / "results"
    earlier = _earlier_results(out)
    with pytest.raises(error), dio.replaced_folder(out, "summary.json") as new:
        (new / "summary.json").write_text("{}\n")
        raise error("stop")
    assert _files(out) == earlier
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results"]


def test_a_new_folder_is_made_and_foreign_folders_are_refused(tmp_path):
    with pytest.raises(DrakeCellError, match="no folder .* to write it in"):  # a missing parent is a typo
        with dio.replaced_folder(tmp_path / "a" / "results", "summary.json"):
            pass
    assert not (tmp_path / "a").exists()
    (tmp_path / "a").mkdir()
    with dio.replaced_folder(tmp_path / "a" / "results", "summary.json") as new:
        (new / "summary.json").write_text("{}\n")
    assert _files(tmp_path / "a" / "results") == {"summary.json": b"{}\n"}
    home = tmp_path / "home"
    (home / "projects").mkdir(parents=True)
    ran = []
    with pytest.raises(DrakeCellError, match="home: a folder with subfolders but no summary.json"):
        with dio.replaced_folder(home, "summary.json"):
            ran.append(True)
    assert not ran and (home / "projects").is_dir()


# ---- every input checked before any work ----------------------------------------------------
@pytest.fixture
def no_work(monkeypatch):
    """Fails the test if a command starts its work: a solve, a sweep, the pool, the least squares, an export."""

    def work(*args, **kwargs):
        raise AssertionError("the work started before the input was checked")

    import drake_cell.optimization.solve
    import drake_cell.paper.calibrate
    import drake_cell.pipeline.evaluation
    import drake_cell.render.animate

    monkeypatch.setattr(drake_cell.pipeline.evaluation, "evaluate_vector", work)
    monkeypatch.setattr(drake_cell.optimization.solve, "optimize_model", work)
    monkeypatch.setattr(cli, "sweep", work)
    monkeypatch.setattr(drake_cell.paper.reproduce, "_pool", work)
    monkeypatch.setattr(drake_cell.paper.calibrate, "least_squares", work)
    monkeypatch.setattr(drake_cell.render.animate, "load_optimum", work)


def _run(capsys, *argv: str) -> tuple[int, str, str]:
    code = cli.main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


BAD_OPTIONS = [
    ("evaluate_huge_segment", ["evaluate", "P", "--segment-times", "1e300,0.4,0.6,0.4,0.4"],
     ["segment times", "10000"]),
    ("evaluate_tiny_segment", ["evaluate", "P", "--segment-times", "1e-300,0.4,0.6,0.4,0.4"], ["segment times"]),
    ("evaluate_long_segment", ["evaluate", "P", "--segment-times", "1e5,0.4,0.6,0.4,0.4"], ["segment times"]),
    ("evaluate_tiny_accel", ["evaluate", "P", "--segment-times", TIMES, "--accel-time", "1e-300"], ["t_a"]),
    ("optimize_inf", ["optimize", "P", "--cycle-time", "inf"], ["cycle time"]),
    ("optimize_huge", ["optimize", "P", "--cycle-time", "1e9"], ["cycle time", "10000"]),
    ("optimize_nan_range", ["optimize", "P", "--free-cycle-time", "--t-min", "nan"], ["cycle time range"]),
    ("optimize_huge_range", ["optimize", "P", "--free-cycle-time", "--t-max", "1e9"], ["cycle time range"]),
    ("optimize_inverted_range", ["optimize", "P", "--free-cycle-time", "--t-min", "5", "--t-max", "3"],
     ["cycle time range"]),
    ("sweep_nan_step", ["sweep", "P", "--step", "nan", "-o", "s.csv"], ["sweep range"]),
    ("sweep_inf_from", ["sweep", "P", "--from", "inf", "-o", "s.csv"], ["sweep range"]),
    ("sweep_tiny_step", ["sweep", "P", "--step", "1e-12", "-o", "s.csv"], ["sweep range", "at most 10000"]),
    ("sweep_huge_from", ["sweep", "P", "--from", "1e9", "--to", "1e9", "-o", "s.csv"], ["sweep range"]),
    ("animate_huge_fps", ["animate", "opt.json", "--fps", "1e6", "-o", "a.html"], ["frame rate", "240"]),
    ("animate_zero_fps", ["animate", "opt.json", "--fps", "0", "-o", "a.html"], ["frame rate"]),
    ("animate_nan_fps", ["animate", "opt.json", "--fps", "nan", "-o", "a.html"], ["frame rate"]),
    ("calibrate_zero_evaluations", ["calibrate", "--max-evaluations", "0", "-o", "c.yaml"], ["max evaluations"]),
    ("reproduce_zero_workers", ["reproduce", "--workers", "0", "-o", "r"], ["workers"]),
    ("reproduce_nan_step", ["reproduce", "--step", "nan", "-o", "r"], ["sweep range"]),
]  # fmt: skip


@pytest.mark.parametrize("argv, words", [pytest.param(a, w, id=i) for i, a, w in BAD_OPTIONS])
def test_bad_options_are_one_line_before_any_work(tmp_path, monkeypatch, capsys, no_work, argv, words):
    monkeypatch.chdir(tmp_path)
    code, out, err = _run(capsys, *[str(PRESET) if a == "P" else a for a in argv])
    print(err)
    assert code == 2 and out == "" and err.count("\n") == 1
    assert err.startswith(f"drake-cell {argv[0]}: error: ")
    for w in words:
        assert w in err
    assert list(tmp_path.iterdir()) == []


def _unwritable(tmp_path: Path) -> dict[str, Path]:
    """Output paths that cannot be written: a folder, below a file, in a folder of /proc."""
    (tmp_path / "folder").mkdir()
    (tmp_path / "file").write_text("")
    return {"folder": tmp_path / "folder", "below_a_file": tmp_path / "file" / "sub" / "out", "proc": Path("/proc/out")}


@pytest.mark.parametrize("where", ["folder", "below_a_file", "proc"])
@pytest.mark.parametrize(
    "command",
    [
        ["sweep", str(PRESET), "--from", "3", "--to", "2.9", "-o"],
        ["animate", "opt.json", "-o"],
        ["calibrate", "--max-evaluations", "1", "-o"],
        ["reproduce", "-o"],
    ],
    ids=lambda c: c[0],
)
def test_unwritable_output_paths_are_one_line_before_any_work(tmp_path, capsys, no_work, command, where):
    path = _unwritable(tmp_path)[where]
    if command[0] == "reproduce" and where == "folder":
        path = tmp_path / "file"  # a folder is what reproduce writes: a file is the mistake
    code, out, err = _run(capsys, *command, str(path))
    print(err)
    assert code == 2 and out == "" and err.count("\n") == 1
    assert err.startswith(f"drake-cell {command[0]}: error: {path}: ")


@pytest.mark.skipif(not Path("/dev/full").is_char_device(), reason="no /dev/full on this machine")
def test_a_full_device_is_one_line_and_stays_a_device(capsys):
    """`sweep -o /dev/full` printed "wrote /dev/full" and exit 0: the CSV was renamed over the device (as root,
    /dev/full became a regular file). A path that is not a regular file is written directly, and its error shown."""
    code, out, err = _run(capsys, "sweep", str(PRESET), "--from", "3", "--to", "3", "-o", "/dev/full")
    assert code == 2 and out == ""
    assert err == "drake-cell sweep: error: /dev/full: cannot write (No space left on device)\n"
    assert Path("/dev/full").is_char_device()


def test_animate_refuses_a_cycle_longer_than_a_page_shows_before_any_work(tmp_path, capsys, monkeypatch):
    """A 700 s optimum at 1 frame per second is few frames but 70,000 path points: refused before the scene."""
    assert cli.main(["optimize", "paper_literal", "--robot-only", "--cycle-time", "700", "--json"]) == 0
    (tmp_path / "long.json").write_text(capsys.readouterr().out)
    import drake_cell.render.animate

    monkeypatch.setattr(drake_cell.render.animate, "sample_motion", lambda *a: pytest.fail("the motion was sampled"))
    code, out, err = _run(capsys, "animate", str(tmp_path / "long.json"), "--fps", "1", "-o", str(tmp_path / "a.html"))
    assert code == 2 and err == "drake-cell animate: error: animate: a cycle of 700 s, expected at most 600 s\n"
    assert not (tmp_path / "a.html").exists()


# ---- clean output -------------------------------------------------------------------------
@pytest.mark.parametrize("json_flag", [["--json"], []], ids=["json", "text"])
def test_a_closed_pipe_ends_quietly(json_flag):
    """The reader is gone before anything is written (as `| head -1` may be): no "Exception ignored", exit 0."""
    p = subprocess.Popen(
        _command("evaluate", "paper_literal", "--segment-times", TIMES, "--via-timing", "paper", *json_flag),
        cwd=REPO, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    p.stdout.close()
    err = p.stderr.read().decode()
    assert p.wait(timeout=HANG_S) == 0 and err == ""


def test_a_closed_stdout_ends_quietly():
    """Started with no stdout at all (`drake-cell ... >&-`)."""
    r = subprocess.run(
        _command("evaluate", "paper_literal", "--segment-times", TIMES, "--via-timing", "paper", "--json"),
        cwd=REPO, env=_env(), stderr=subprocess.PIPE, text=True, timeout=HANG_S, preexec_fn=lambda: os.close(1),
    )  # fmt: skip
    assert r.returncode == 0 and r.stderr == ""


def test_json_into_head_ends_quietly():
    command = shlex.join(
        _command("evaluate", "paper_literal", "--segment-times", TIMES, "--via-timing", "paper", "--json")
    )
    r = subprocess.run(
        ["bash", "-o", "pipefail", "-c", f"{command} | head -1"],
        cwd=REPO, env=_env(), capture_output=True, text=True, timeout=HANG_S,
    )  # fmt: skip
    assert r.returncode == 0 and r.stdout == "{\n" and r.stderr == ""


def test_native_writes_to_stdout_stay_out_of_the_json(tmp_path):
    """What native code prints into the process's stdout (SNOPT's "XXX ..." lines, flushed by its runtime at
    exit) must not follow the JSON: here C's printf, buffered until exit, from inside the command."""
    script = (
        "import ctypes, sys, drake_cell.cli as cli\n"
        "evaluate = cli.cmd_evaluate\n"
        "def noisy(args):\n"
        "    ctypes.CDLL(None).printf(b' XXX Singular basis after 40 factorization attempts\\n')\n"
        "    return evaluate(args)\n"
        "cli.cmd_evaluate = noisy\n"
        "sys.argv = ['drake-cell', 'evaluate', 'paper_literal', '--via-timing', 'paper', '--json',\n"
        f"            '--segment-times', '{TIMES}']\n"
        "cli.run()\n"
    )
    r = subprocess.run([sys.executable, "-c", script], cwd=REPO, env=_env(), capture_output=True, timeout=HANG_S)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["cycle_time_s"] == pytest.approx(2.2)  # the JSON and nothing else
    assert b"XXX" not in r.stdout + r.stderr


def test_animate_prints_no_meshcat_log(tmp_path, capsys):
    assert cli.main(["optimize", "paper_literal", "--cycle-time", "3", "--json"]) == 0
    (tmp_path / "opt.json").write_text(capsys.readouterr().out)
    r = subprocess.run(
        _command("animate", str(tmp_path / "opt.json"), "--fps", "5", "-o", str(tmp_path / "a.html")),
        cwd=REPO, env=_env(), capture_output=True, text=True, timeout=HANG_S,
    )  # fmt: skip
    assert r.returncode == 0 and r.stderr == "" and r.stdout == f"written: {tmp_path / 'a.html'}\n"


def test_main_gives_back_the_sigint_handler_and_the_log_level(capsys):
    import logging

    before = signal.getsignal(signal.SIGINT), logging.getLogger("drake").level
    assert cli.main(["evaluate", "paper_literal", "--segment-times", TIMES, "--via-timing", "paper", "--json"]) == 0
    assert (signal.getsignal(signal.SIGINT), logging.getLogger("drake").level) == before


def test_a_case_script_ends_with_the_folder_it_wrote(tmp_path):
    r = subprocess.run(
        [sys.executable, "optimizations/regen.py", "paper_literal", "--from", "3", "--to", "2.9", "--no-animation",
         "-o", str(tmp_path)],
        cwd=REPO, env=_env(), capture_output=True, text=True, timeout=HANG_S,
    )  # fmt: skip
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert r.stdout.endswith(f"wrote {tmp_path / 'paper_literal' / 'regen'}\n")
    assert (tmp_path / "paper_literal" / "regen" / "sweep.csv").is_file()


def test_the_pools_workers_run_openblas_on_one_thread_and_the_parent_keeps_its_environment(monkeypatch):
    """Each of reproduce's two workers keeps a core busy: they start with OPENBLAS_NUM_THREADS=1 (OpenBLAS's own
    threads spun against the other worker), and the parent's environment is as it was, inside the block and after."""
    monkeypatch.setenv("OPENBLAS_NUM_THREADS", "4")
    with drake_cell.paper.reproduce._pool(2) as pool:
        seen = {pool.submit(os.getenv, "OPENBLAS_NUM_THREADS").result() for _ in range(4)}
        assert os.environ["OPENBLAS_NUM_THREADS"] == "4"
    assert seen == {"1"}
    assert os.environ["OPENBLAS_NUM_THREADS"] == "4"


def test_an_interrupt_a_solver_swallowed_ends_the_next_solve(cell):
    """A SIGINT that the command line saw but a solver swallowed (C++ calling Python for something else, such as a
    log line as SNOPT ends) is raised again as soon as a solver returns."""
    model = CaseModel.build(cell, Case(robot_only=True, via_timing="paper"))
    x0 = next(iter(initial_guesses(model, 3.0).values()))
    drake_cell.interrupt.note()
    try:
        with pytest.raises(KeyboardInterrupt):
            TimingProblem(model, cycle_time=3.0).solve(x0)
    finally:
        drake_cell.interrupt.clear()
    assert TimingProblem(model, cycle_time=3.0).solve(x0).success  # cleared, the next solve runs


@pytest.mark.parametrize(
    "argv, message",
    [
        (["evaluate", "paper_literal", "--segment-times", "0_6,0.6,0.6,0.6,0.6"], "--segment-times: expected comma"),
        (["optimize", "paper_literal", "--cycle-time", "3_0"], "argument --cycle-time: invalid number value: '3_0'"),
        (["optimize", "paper_literal", "--cycle-time", "3", "--t-min", "0.8"], "--t-min: a bound of --free-cycle"),
        (
            [
                "evaluate",
                "paper_literal",
                "--segment-times",
                "0.8,0.8,0.8,0.8,0.8",
                "--accel-time",
                "1",
                "--robot-only",
            ],
            "--accel-time: the table's, but --robot-only keeps the table at rest",
        ),
        (["reproduce", "--workers", "1000", "-o", "{tmp}/r"], "workers: expected 1 to"),
        (["reproduce", "--layout-grid", "1000x1000x1000", "-o", "{tmp}/r"], "1000000000 placements, expected at most"),
        (["sweep", "{tmp}/mine.yaml", "-o", "{tmp}/mine.yaml"], "the output is also an input"),
        (["sweep", "paper_literal", "-o", "{tmp}/no/such/folder/s.csv"], "no folder"),
        (["calibrate", "-o", "/dev/full"], "/dev/full: expected a regular file for the calibrated preset"),
    ],
)
def test_quiet_surprises_are_one_line_errors_before_any_work(tmp_path, capsys, no_work, write_preset, argv, message):
    """Each a surprise a user hit: a digit separator read as a number (0_6 is 6 to Python), an option of another
    mode taken silently, a bound-less worker count or grid, an output over its own input, a folder created for a
    typo, a calibration computed for minutes before its write fails."""
    mine = write_preset(lambda raw: None)
    before = mine.read_bytes()
    argv = [a.replace("{tmp}/mine.yaml", str(mine)).replace("{tmp}", str(tmp_path)) for a in argv]
    with pytest.raises(SystemExit) if "invalid number" in message else contextlib.nullcontext():  # argparse's
        assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert mine.read_bytes() == before


@pytest.mark.parametrize("json_flag", [["--json"], []], ids=["json", "text"])
def test_a_full_standard_output_is_one_line_and_exit_code_1(json_flag):
    with open("/dev/full", "w") as full:
        r = subprocess.run(
            _command("evaluate", str(PRESET), "--via-timing", "paper", "--segment-times", "0.8,0.8,0.8,0.8,0.8",
                     *json_flag),
            cwd=REPO, env=_env(), stdout=full, stderr=subprocess.PIPE, text=True, timeout=HANG_S,
        )  # fmt: skip
    assert (
        r.returncode == 1
        and r.stderr == "drake-cell evaluate: error: cannot write the standard output (No space left on device)\n"
    ), r.stderr


def _urdf_with_a_drake_warning(folder: Path) -> Path:
    """The paper cell's URDF with a tag Drake parses with a warning (a joint's <calibration>, which it ignores)."""
    text = (REPO / "models" / "scara_cell.urdf").read_text()
    start = text.index(">", text.index("<robot")) + 1
    extra = (
        '\n  <link name="extra"/>\n  <joint name="extra_weld" type="fixed"><parent link="world"/>'
        '<child link="extra"/><calibration rising="0"/></joint>'
    )
    path = folder / "warned.urdf"
    path.write_text(text[:start] + extra + text[start:])
    return path


@pytest.mark.parametrize("rejected", [False, True], ids=["accepted", "rejected"])
def test_drakes_warnings_are_printed_for_a_cell_it_builds_and_not_before_a_one_line_error(
    tmp_path, write_preset, rejected
):
    """Drake warns about what it ignores in a URDF: a user must see that for a cell that is built, while a cell
    that is then rejected ends with its one line alone (Drake's warnings about the same file came before it)."""
    urdf = _urdf_with_a_drake_warning(tmp_path)

    def edit(raw: dict) -> None:
        raw["urdf"] = str(urdf)
        if rejected:  # consistent for the preset's own checks, wrong for the URDF: found after Drake parsed it
            raw["motors"][0]["joint"] = raw["joint_limits"][0]["joint"] = "jx"

    r = subprocess.run(
        _command("evaluate", str(write_preset(edit)), "--via-timing", "paper", "--segment-times",
                 "0.8,0.8,0.8,0.8,0.8", "--json"),
        cwd=REPO, env=_env(), capture_output=True, text=True, timeout=HANG_S,
    )  # fmt: skip
    if rejected:
        assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
        assert "motors[0].joint: no joint named 'jx'" in r.stderr
    else:
        assert r.returncode == 0, r.stderr
        assert "'calibration' found as a child of 'joint' is currently unsupported" in r.stderr

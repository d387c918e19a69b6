"""The animation export: one self-contained page, its recording read back from the file, the CLI.

The recording is checked in the exported HTML itself: the page carries Meshcat's
commands as base64 msgpack, decoded here by a minimal msgpack reader, so the
test sees what a browser will play (frame rate, key count, loop, the bodies'
positions) and compares the bodies' positions with the task's via-points.
"""

from __future__ import annotations

import base64
import copy
import functools
import json
import re
import shutil
import socket
import struct
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from conftest import HANG_S

from drake_cell.case import Case
from drake_cell.cell.plant import Cell
from drake_cell.cli import main
from drake_cell.optimization.solution import Solution, Status
from drake_cell.pipeline.evaluation import Evaluation, evaluate
from drake_cell.render import animate
from drake_cell.timing import Timing

REPO = Path(__file__).resolve().parents[1]
PRESET = REPO / "models" / "paper_literal.yaml"
# Hand-picked timings, multiples of 1/30 s so that every via-point falls on a frame, within every limit of the
# drives (an export refuses a motion beyond them). The synchronized cell's table must stay within reach of the
# pick via-points: it moves during the long middle segment.
SEGMENTS = {"paper": [0.8] * 5, "synchronized": [0.4, 0.4, 2.0, 0.4, 0.4]}
BEYOND_LIMITS = [0.6] * 5  # the robot alone's j1 at 143 W against its 75 W
ACCEL_TIME = 1.0


def timing(robot_only: bool, via_timing: str = "paper") -> Timing:
    return Timing(tuple(SEGMENTS[via_timing]), None if robot_only else ACCEL_TIME)


@functools.cache
def paper_cell() -> Cell:
    return Cell.from_yaml(PRESET)


@functools.cache
def optimum(robot_only: bool, via_timing: str = "paper") -> tuple[Cell, Evaluation]:
    """A hand-picked timing, evaluated (not an optimum: the export does not care)."""
    cell = paper_cell()
    return cell, evaluate(cell, Case(robot_only=robot_only, via_timing=via_timing), timing(robot_only, via_timing))


def optimum_json(robot_only: bool, via_timing: str = "paper", preset: dict | None = None) -> dict:
    """The hand-picked timing in the shape `drake-cell optimize --json` prints (a Solution marked optimal)."""
    cell, evaluation = optimum(robot_only, via_timing)
    solution = Solution(
        status=Status.OPTIMAL,
        detail="hand-picked",
        binding="none",
        max_violation=0.0,
        solver="none",
        evaluations=0,
        solve_time_s=0.0,
        start="hand-picked",
        case=evaluation.case,
        timing=evaluation.timing,
        evaluation=evaluation,
        preset=cell.to_dict() if preset is None else preset,
    )
    return solution.to_json()


def beyond_limits_json() -> dict:
    """A motion beyond the drives' limits, wrapped as an optimal solution: what a forged or hand-edited file
    would hand a controller."""
    cell = paper_cell()
    evaluation = evaluate(cell, Case(robot_only=True, via_timing="paper"), Timing(tuple(BEYOND_LIMITS)))
    data = optimum_json(True)
    return {**data, "timing": evaluation.timing.to_json(), "evaluation": evaluation.to_json()}


# ---- reading the page back --------------------------------------------------------------
class MarkupReferences(HTMLParser):
    """The URLs the page's markup would load: src, href, data, poster (script bodies are not markup)."""

    def __init__(self):
        super().__init__()
        self.references: list[str] = []
        self.scripts = 0

    def handle_starttag(self, tag, attrs):
        self.scripts += tag == "script"
        self.references += [v or "" for k, v in attrs if k in ("src", "href", "data", "poster", "srcset")]


def unpack(data: bytes):
    """The value of one msgpack document (the subset Meshcat writes; ext types come back as bytes)."""
    value, end = _unpack(data, 0)
    assert end == len(data)
    return value


def _unpack(b: bytes, i: int):  # noqa: C901  (one branch per msgpack type)
    t = b[i]
    i += 1
    if t <= 0x7F:
        return t, i
    if t >= 0xE0:
        return t - 0x100, i
    if 0x80 <= t <= 0x8F or t in (0xDE, 0xDF):
        n, i = (t & 0x0F, i) if t <= 0x8F else _length(b, i, 2 if t == 0xDE else 4)
        out = {}
        for _ in range(n):
            k, i = _unpack(b, i)
            out[k], i = _unpack(b, i)
        return out, i
    if 0x90 <= t <= 0x9F or t in (0xDC, 0xDD):
        n, i = (t & 0x0F, i) if t <= 0x9F else _length(b, i, 2 if t == 0xDC else 4)
        out = []
        for _ in range(n):
            v, i = _unpack(b, i)
            out.append(v)
        return out, i
    if 0xA0 <= t <= 0xBF or t in (0xD9, 0xDA, 0xDB):
        n, i = (t & 0x1F, i) if t <= 0xBF else _length(b, i, {0xD9: 1, 0xDA: 2, 0xDB: 4}[t])
        return b[i : i + n].decode(), i + n
    if t in (0xC4, 0xC5, 0xC6):
        n, i = _length(b, i, {0xC4: 1, 0xC5: 2, 0xC6: 4}[t])
        return b[i : i + n], i + n
    if t in (0xC7, 0xC8, 0xC9):
        n, i = _length(b, i, {0xC7: 1, 0xC8: 2, 0xC9: 4}[t])
        return b[i + 1 : i + 1 + n], i + 1 + n
    if 0xD4 <= t <= 0xD8:
        n = 1 << (t - 0xD4)
        return b[i + 1 : i + 1 + n], i + 1 + n
    fixed = {0xC0: None, 0xC2: False, 0xC3: True}
    if t in fixed:
        return fixed[t], i
    fmt = {
        0xCA: ">f",
        0xCB: ">d",
        0xCC: ">B",
        0xCD: ">H",
        0xCE: ">I",
        0xCF: ">Q",
        0xD0: ">b",
        0xD1: ">h",
        0xD2: ">i",
        0xD3: ">q",
    }[t]
    return struct.unpack_from(fmt, b, i)[0], i + struct.calcsize(fmt)


def _length(b: bytes, i: int, n: int) -> tuple[int, int]:
    return int.from_bytes(b[i : i + n], "big"), i + n


def meshcat_commands(html: str) -> list[dict]:
    """Every Meshcat command the static page replays, in order."""
    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([^"]+)"\)', html)
    return [unpack(base64.b64decode(b)) for b in blobs]


def animation_of(html: str) -> dict:
    (command,) = [c for c in meshcat_commands(html) if c["type"] == "set_animation"]
    return command


def track(anim: dict, path: str, name: str = ".position") -> tuple[float, np.ndarray, np.ndarray]:
    """fps, key frames (K,) and values (K, n) of one body's track in the animation."""
    (clip,) = [a["clip"] for a in anim["animations"] if a["path"] == path]
    (tr,) = [t for t in clip["tracks"] if t["name"] == name]
    return clip["fps"], np.array([k["time"] for k in tr["keys"]]), np.array([k["value"] for k in tr["keys"]])


# ---- fixtures ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def side_by_side(tmp_path_factory) -> tuple[Path, str]:
    """The robot alone and the redundant cell, exported once for the module."""
    out = tmp_path_factory.mktemp("animation") / "side.html"
    animate.export_animation([optimum(True), optimum(False, "synchronized")], out, labels=["alone", "redundant"])
    return out, out.read_text()


# ---- the page ---------------------------------------------------------------------------
def test_export_is_one_self_contained_page(side_by_side):
    out, html = side_by_side
    assert list(out.parent.iterdir()) == [out], "one file, no temporary or side files"
    assert html.lstrip().lower().startswith("<!doctype html") or html.lstrip().startswith("<html")
    # Nothing the markup loads points outside the page: no src, href, @import or url() but data: URIs.
    tags = MarkupReferences()
    tags.feed(html)
    assert tags.scripts >= 2 and all(r.startswith("data:") for r in tags.references), tags.references
    assert not re.search(r"""(?:@import|url\()\s*["']?(?:https?:)?//""", html)
    # The page replays Meshcat's commands from data: URIs only. (The inlined three.js holds two https
    # strings, in its WebXR button and controller-model code, that only a VR session would touch; the
    # browser test checks that the page requests nothing.)
    fetched = re.findall(r"""fetch\(\s*["']([^"']*)""", html)
    assert fetched and all(u.startswith("data:") for u in fetched)
    assert out.stat().st_size < 10e6


def test_recording_has_at_least_30_frames_per_second_and_loops(side_by_side):
    _, html = side_by_side
    anim = animation_of(html)
    T = max(sum(s) for s in SEGMENTS.values())
    options = anim["options"]
    assert options["play"] is True
    assert options["loopMode"] == 2201  # THREE.LoopRepeat
    assert options["repetitions"] >= 1000
    paths = [a["path"] for a in anim["animations"]]
    assert any(p.endswith("cell0/scara_cell/link3") for p in paths)
    assert any(p.endswith("cell1/scara_cell/table") for p in paths)
    for a in anim["animations"]:
        clip = a["clip"]
        assert clip["fps"] >= 30
        for tr in clip["tracks"]:
            frames = np.array([k["time"] for k in tr["keys"]])
            assert np.array_equal(frames, np.arange(len(frames))), "a key on every frame"
            assert len(frames) - 1 >= 30 * (T + animate.HOLD_S) - 1e-9  # >= 30 per second of trajectory


def test_bodies_in_the_page_follow_the_task(side_by_side, cell):
    """The recorded poses, read from the page: the table's rail motion, the via-points reached."""
    _, html = side_by_side
    anim = animation_of(html)
    fps, frames, p_W_table0 = track(anim, "/drake/visualizer/cell0/scara_cell/table")
    _, _, p_W_table1 = track(anim, "/drake/visualizer/cell1/scara_cell/table")
    _, _, p_W_E0 = track(anim, "/drake/visualizer/cell0/scara_cell/link3")
    _, _, p_W_E1 = track(anim, "/drake/visualizer/cell1/scara_cell/link3")
    stroke = cell.config.linear_unit.stroke_m
    np.testing.assert_allclose(p_W_table0, 0.0, atol=1e-12)  # the robot alone: the table stands still
    np.testing.assert_allclose(p_W_table1[:, 1], animate.CELL_SPACING_M, atol=1e-12)  # the second copy
    np.testing.assert_allclose(p_W_table1[:, 2], 0.0, atol=1e-12)
    assert p_W_table1[0, 0] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(p_W_table1[round(sum(SEGMENTS["synchronized"]) * fps) :, 0], stroke, atol=1e-9)
    assert np.all(np.diff(p_W_table1[:, 0]) >= -1e-12), "the table runs one way"
    # Every via-point is reached at its time, in the table frame (robot alone; synchronized cell).
    p_TV = np.asarray(cell.config.task.via_points_m)
    for p_W_E, p_W_T, timing in ((p_W_E0, p_W_table0, "paper"), (p_W_E1, p_W_table1, "synchronized")):
        via_frames = np.round(np.concatenate([[0.0], np.cumsum(SEGMENTS[timing])]) * fps).astype(int)
        np.testing.assert_allclose((p_W_E - p_W_T)[via_frames], p_TV, atol=1e-9)


def test_via_points_and_path_ride_on_the_table(cell):
    """They are the table body's geometry: they move with q4 and draw the path in the table frame."""
    _, evaluation = optimum(False, "synchronized")
    motion = animate.sample_motion(cell, evaluation, np.arange(10) / 30, "redundant")
    p_T = np.asarray(cell.config.task.via_points_m)
    scene = animate.build_scene([motion, motion], meshcat=None)
    plant = scene.plant
    context = plant.CreateDefaultContext()
    inspector = scene.diagram.GetSubsystemByName("scene_graph").model_inspector()
    instance = scene.instances[1]
    table = plant.GetBodyByName("table", instance)
    q = np.zeros(plant.num_positions())
    q[plant.GetJointByName("j4", instance).position_start()] = 0.37
    plant.SetPositions(context, q)
    X_WT = plant.EvalBodyPoseInWorld(context, table)
    np.testing.assert_allclose(X_WT.translation(), [0.37, animate.CELL_SPACING_M, 0.0], atol=1e-12)
    ids = {inspector.GetName(g).split("::")[-1]: g for g in plant.GetVisualGeometriesForBody(table)}
    for k, p_TV in enumerate(p_T):
        g = ids[f"via_point_{k + 1}"]
        np.testing.assert_allclose(inspector.GetPoseInFrame(g).translation(), p_TV, atol=1e-12)
    assert "ee_path" in ids
    # The path in the table frame passes through every via-point (synchronized timing).
    d = np.linalg.norm(motion.p_TE[:, None, :] - p_T[None, :, :], axis=-1).min(axis=0)
    assert np.all(d < 1e-9)


def test_concurrent_exports_do_not_clash_and_servers_stop(tmp_path, monkeypatch):
    ports: list[int] = []
    original = animate.new_meshcat

    def recording_new_meshcat():
        m = original()
        ports.append(m.port())
        return m

    monkeypatch.setattr(animate, "new_meshcat", recording_new_meshcat)
    outs = [tmp_path / f"cell{i}.html" for i in range(2)]
    jobs = [([optimum(True)], outs[0], ["first"]), ([optimum(False)], outs[1], ["second"])]
    with ThreadPoolExecutor(2) as pool:
        results = list(pool.map(lambda job: animate.export_animation(*job), jobs))
    assert results == outs
    assert len(set(ports)) == 2
    pages = [o.read_text() for o in outs]
    tables = [track(animation_of(p), "/drake/visualizer/cell0/scara_cell/table")[2] for p in pages]
    assert np.ptp(tables[0][:, 0]) == 0.0 and np.ptp(tables[1][:, 0]) > 0.5  # each page its own motion
    for port in ports:  # both servers were shut down
        with pytest.raises(OSError):
            socket.create_connection(("localhost", port), timeout=1.0).close()


def test_two_cli_exports_at_once_in_processes(tmp_path):
    paths = []
    for robot_only in (True, False):
        path = tmp_path / f"{robot_only}.json"
        path.write_text(json.dumps(optimum_json(robot_only)))
        paths.append(path)
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "drake_cell.cli", "animate", str(p), "-o", str(p.with_suffix(".html"))],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for p in paths
    ]
    for proc in procs:
        _, err = proc.communicate(timeout=HANG_S)
        assert proc.returncode == 0, err
    for p in paths:
        assert animation_of(p.with_suffix(".html").read_text())["options"]["play"] is True


# ---- the command line -------------------------------------------------------------------
def run_cli(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(["animate", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_writes_the_page_with_the_urdf_beside_the_json(tmp_path, monkeypatch, capsys, raw_preset):
    """The preset's relative URDF path is found beside the JSON, not in the working directory."""
    src = tmp_path / "optima"
    src.mkdir()
    shutil.copy(raw_preset["urdf"], src / "cell.urdf")
    preset = {**Cell.from_yaml(PRESET).to_dict(), "urdf": "cell.urdf"}
    (src / "alone.json").write_text(json.dumps(optimum_json(True, preset=preset)))
    elsewhere = tmp_path / "cwd"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    code, out, err = run_cli(capsys, str(src / "alone.json"), "-o", "page.html")
    assert code == 0, err
    assert (elsewhere / "page.html").stat().st_size > 1e5
    assert "page.html" in out


def _edited(robot_only: bool, edit):
    """The optimum JSON text of the hand-picked timing changed in place by edit(data), made when the test runs."""

    def content() -> str:
        data = copy.deepcopy(optimum_json(robot_only))
        edit(data)
        return json.dumps(data)

    return content


def _set(path: tuple, value):
    def edit(data):
        node = data
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value

    return edit


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (None, "no such optimum file"),
        ("{not json", "not a valid optimum JSON"),
        ("[1, 2]", "expected a JSON object"),
        (json.dumps({"case": {}}), "missing field"),
        (_edited(True, lambda d: d.pop("preset")), "'preset'"),
        (_edited(True, _set(("preset",), "nowhere.yaml")), "solution.preset: expected the cell's preset as an object"),
        (_edited(True, _set(("preset", "urdf"), "nowhere.urdf")), "no such file"),
        (_edited(True, _set(("preset", "payload_kg"), -1.0)), "payload_kg"),
        (_edited(True, _set(("status",), "failed")), "expected an evaluation exactly when the status is optimal"),
        (_edited(True, _set(("max_violation",), 1e9)), "an optimal solution violates no constraint"),
        (_edited(True, _set(("evaluations",), float("inf"))), "solution.evaluations"),
        (_edited(True, _set(("trajectory",), "bogus")), "solution.trajectory"),
        (lambda: json.dumps(beyond_limits_json()), "exceeds a limit (peak motor power of j1: 143.4 W against 75)"),
        (lambda: "[" * 200_000 + "]" * 200_000, "nested too deeply"),
        (_edited(True, _set(("case",), {"robot_alone": True})), "unknown key 'robot_alone'"),
        (_edited(True, _set(("timing", "segment_times_s"), [0.6, 0.6])), "segment times"),
        (_edited(True, _set(("evaluation", "segment_times_s"), [0.6, 0.6])), "is not that of its timing"),
        (_edited(True, _set(("evaluation", "energy_J", "linear_unit"), 1.0)), "is not that of its timing"),
        (_edited(False, _set(("timing", "accel_time_s"), "fast")), "'accel_time_s'"),
        (_edited(True, _set(("timing", "segment_times_s"), "0.6")), "'segment_times_s'"),
        # Drake's checks of a trajectory's breaks end the process: these are checked before (found by make fuzz)
        (_edited(True, _set(("evaluation", "robot_trajectory", "breaks", 1), False)), "robot_trajectory"),
        (_edited(True, _set(("evaluation", "robot_trajectory", "breaks", 1), float("nan"))), "robot_trajectory"),
        (_edited(True, _set(("evaluation", "robot_trajectory", "breaks"), [0.0, 1.0])), "robot_trajectory"),
        (_edited(True, _set(("evaluation", "robot_trajectory", "coefficients", 0, 1), [])), "robot_trajectory"),
    ],
)
def test_cli_errors_are_one_line(tmp_path, capsys, content, message):
    path = tmp_path / "optimum.json"
    if content is not None:
        path.write_text(content() if callable(content) else content)
    code, _, err = run_cli(capsys, str(path), "-o", str(tmp_path / "out.html"))
    print(err)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("drake-cell animate: error:"), err
    assert message in err
    assert not (tmp_path / "out.html").exists()


def test_cli_unwritable_output_is_one_line(tmp_path, capsys):
    path = tmp_path / "optimum.json"
    path.write_text(json.dumps(optimum_json(True)))
    (tmp_path / "taken").mkdir()
    code, _, err = run_cli(capsys, str(path), "-o", str(tmp_path / "taken"))
    assert code == 2 and err.count("\n") == 1 and f"{tmp_path / 'taken'}: expected a file name" in err, err


def test_cli_label_count_must_match(tmp_path, capsys):
    path = tmp_path / "optimum.json"
    path.write_text(json.dumps(optimum_json(True)))
    code, _, err = run_cli(capsys, str(path), "-o", str(tmp_path / "o.html"), "--label", "a", "--label", "b")
    assert code == 2 and "2 labels for 1 optima" in err


def test_path_tube_surrounds_the_path_even_where_it_turns_back():
    """Every ring of the tube lies at the radius from its own path point, normal to the path."""
    s = np.linspace(0.0, 1.0, 40)
    p = np.vstack(
        [np.c_[0.3 * s, 0 * s, 0 * s], np.c_[0.3 + 0 * s, 0 * s, 0.2 * s], np.c_[0.3 - 0.3 * s, 0 * s, 0.2 + 0 * s]]
    )
    p = np.vstack([p, p[::-1][1:]])  # and back the same way: a reversal
    radius, sides = 0.005, 8
    obj = animate.tube_obj(p, radius, sides)
    vertices = np.array([[float(c) for c in line.split()[1:]] for line in obj.splitlines() if line.startswith("v ")])
    faces = np.array([[int(c) for c in line.split()[1:]] for line in obj.splitlines() if line.startswith("f ")])
    kept = p[np.r_[True, np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-6]]
    rings = vertices.reshape(len(kept), sides, 3)
    np.testing.assert_allclose(
        np.linalg.norm(rings - kept[:, None, :], axis=-1), radius, atol=1e-5
    )  # 10 um: the OBJ has 5 decimals
    assert faces.min() == 1 and faces.max() == len(vertices) and len(faces) == 2 * sides * (len(kept) - 1)

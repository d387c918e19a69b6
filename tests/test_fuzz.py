"""Property-based tests (hypothesis): random presets, URDFs and options never crash the command line.

Whatever the input, a command ends with exit code 0 or 2 and never a traceback; an error is one line
``drake-cell <command>: error: ...``; with ``--json`` the output is one JSON object of finite numbers. The
commands run in-process (``drake_cell.cli.main``), so a traceback is an exception out of main.

``make test`` runs a few hundred examples, the same ones every time (profile ``suite``); ``make fuzz``
(``DRAKE_CELL_FUZZ=long``) runs many more, new ones each time.
"""

from __future__ import annotations

import copy
import json
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from conftest import PRESET, URDF
from hypothesis import HealthCheck, Phase, assume, example, given, settings
from hypothesis import strategies as st
from pydrake.common.yaml import yaml_dump, yaml_load

import drake_cell.cli as cli
from drake_cell.errors import DrakeCellError
from drake_cell.optimization.cycle_time_sweep import SweepRange

QUIET = [HealthCheck.too_slow, HealthCheck.function_scoped_fixture]  # capsys is read (and emptied) every example
settings.register_profile("suite", deadline=None, derandomize=True, database=None, suppress_health_check=QUIET)
settings.register_profile("long", deadline=None, database=None, suppress_health_check=QUIET)
PROFILE = os.environ.get("DRAKE_CELL_FUZZ", "suite")
SCALE = {"suite": 1, "long": 20}[PROFILE]  # the long profile runs 20 times the examples of each test
settings.load_profile(PROFILE)

TIMES = "0.4,0.4,0.6,0.4,0.4"


def examples(n: int, shrink: bool = True):
    """n examples (times the profile's scale); without shrinking, a failure is reported as first found."""
    phases = [p for p in Phase if shrink or p is not Phase.shrink]
    return settings(max_examples=n * SCALE, phases=phases)


# ---- running a command ------------------------------------------------------------------------
def _no_constant(name: str):
    raise AssertionError(f"--json printed {name}")


def run(capsys, argv: list[str]) -> tuple[int, str, str]:
    """main(argv) in-process, checked: exit 0 or 2, no traceback, a one-line error, finite JSON."""
    try:
        code = cli.main(argv)
    except SystemExit as e:  # argparse's own errors: one line and exit 2 (_Parser.error)
        code = e.code
    out, err = capsys.readouterr()
    command = argv[0]
    assert "Traceback" not in err, err
    assert code in (0, 2), (code, err)
    if code == 0:
        assert err == "", err
    else:  # one line, and only that
        assert err.startswith(f"drake-cell {command}: error: ") and err.count("\n") == 1 and err.endswith("\n"), err
    if "--json" in argv and (code == 0 or out):
        data = json.loads(out, parse_constant=_no_constant)  # the whole stdout is one object, no NaN, no Infinity
        assert isinstance(data, dict)
    return code, out, err


def case_flags() -> st.SearchStrategy[list[str]]:
    flags = [["--robot-only"], ["--no-regen"], ["--via-timing", "synchronized"], ["--table-formula", "printed"]]
    return st.lists(st.sampled_from(flags), max_size=3, unique_by=lambda f: f[0]).map(lambda fs: sum(fs, []))


NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=1e-4, max_value=20.0),
    st.sampled_from([0.0, -0.0, -1.0, 1e-300, 5e-324, 1e-12, 1e300, 1e5, 1e4, 0.05, 0.4, 2.5, 3.0]),
    st.integers(-(10**12), 10**12),
)
OPTION_VALUE = st.one_of(NUMBERS.map(repr), st.text(max_size=6), st.sampled_from(["nan", "inf", "-inf", "1e999", ""]))


# ---- preset mutations (YAML) --------------------------------------------------------------------
NAMES = ["j1", "j2", "j3", "j4", "J1", " j1", "j1 ", "", "link1", "link3", "table", "world", "base", "x"]
VALUES = st.one_of(
    st.none(),
    st.booleans(),
    NUMBERS,
    st.sampled_from([10**9, 10**30, 2**63, 64, 65, 1, 2, -1]),
    st.text(max_size=8),
    st.sampled_from(NAMES),
    st.lists(NUMBERS, max_size=4),
    st.lists(st.lists(NUMBERS, min_size=3, max_size=3), max_size=3),
    st.dictionaries(st.text(max_size=5), NUMBERS, max_size=2),
)


def paths(node, here=()) -> list[tuple]:
    """Every path into the nested dicts and lists of the preset (each key and index)."""
    found = [here] if here else []
    if isinstance(node, dict):
        for k, v in node.items():
            found += paths(v, (*here, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            found += paths(v, (*here, i))
    return found


def _parent(raw, path):
    node = raw
    for step in path[:-1]:
        node = node[step]
    return node


def like(value) -> st.SearchStrategy:
    """Values of the same type as ``value`` (they pass the schema's type check and meet the value checks)."""
    if isinstance(value, bool):
        return st.booleans()
    if isinstance(value, int):
        return st.one_of(st.integers(-(10**12), 10**12), st.sampled_from([0, 1, 2, 64, 65, 10**9, 10**30, 2**63]))
    if isinstance(value, float):
        return st.one_of(NUMBERS.map(float), st.sampled_from([-1.0, 0.0, 1e-300, 1e-9, 1e3, 1e9, 1e300]).map(
            lambda k: k * value))  # fmt: skip
    if isinstance(value, str):
        return st.one_of(st.text(max_size=8), st.sampled_from(NAMES + ["scara_cell.urdf", "/", str(URDF)]))
    if isinstance(value, list):
        return st.lists(like(value[0]) if value else VALUES, max_size=len(value) + 2)
    return VALUES


@st.composite
def mutated_preset(draw) -> dict:
    """The paper preset with 1 to 3 random changes: a value replaced by one of its type or of any type, an
    entry deleted, an entry added. The joint names are left alone: they are the plant's structure, fuzzed
    with the URDF below."""
    raw = yaml_load(filename=str(PRESET))
    raw["urdf"] = str(URDF)
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from([p for p in paths(raw) if p[-1] != "joint"]))
        parent, last = _parent(raw, path), path[-1]
        what = draw(st.sampled_from(["same type", "same type", "any type", "delete", "add"]))
        if what == "same type":
            parent[last] = draw(like(parent[last]))
        elif what == "any type":
            parent[last] = draw(VALUES)
        elif what == "delete":
            del parent[last]
        elif isinstance(parent, dict):
            parent[draw(st.sampled_from(["extra", "mass_kg", "name", "urdf"]))] = draw(VALUES)
        else:
            parent.append(copy.deepcopy(parent[last]) if draw(st.booleans()) else draw(VALUES))
    return raw


def _segment_times(raw) -> str:
    """Segment times that fit the preset's number of via-points, if it has a list of them."""
    vias = raw.get("task", {}).get("via_points_m") if isinstance(raw.get("task"), dict) else None
    n = len(vias) - 1 if isinstance(vias, list) and len(vias) > 1 else 5
    return ",".join(["0.6"] * n)


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


def _changed(*path, value) -> dict:
    """The paper preset with the value at ``path`` (keys and indices) replaced."""
    raw = {**yaml_load(filename=str(PRESET)), "urdf": str(URDF)}
    _parent(raw, path)[path[-1]] = value
    return raw


@examples(150)
# found by make fuzz and the issue: inf in the compiled dynamics (NameError), k_t^2 = 0 (ZeroDivisionError)
@example(raw=_changed("gravity_m_per_s2", value=8.98846567431158e307), flags=[])
@example(raw=_changed("gravity_m_per_s2", value=1e300), flags=["--no-regen"])
@example(raw=_changed("linear_unit", "force_constant_N_per_A", value=1e-300), flags=[])
@example(raw=_changed("motors", 0, "torque_constant_Nm_per_A", value=1e-300), flags=[])
@example(raw=_changed("task", "via_points_m", 2, 2, value=1e6), flags=[])
@given(raw=mutated_preset(), flags=case_flags())
def test_preset_mutations_are_one_line_or_a_result(workdir, capsys, raw, flags):
    path = workdir / "preset.yaml"
    path.write_text(yaml_dump(raw))
    run(capsys, ["evaluate", str(path), "--segment-times", _segment_times(raw), "--json", *flags])


@examples(60)
@given(start=st.integers(0, 4000), length=st.integers(0, 40), text=st.text(max_size=20))
def test_preset_text_edits_are_one_line_or_a_result(workdir, capsys, start, length, text):
    """A random stretch of the YAML text replaced by random text: broken YAML included."""
    source = PRESET.read_text().replace("urdf: scara_cell.urdf", f"urdf: {URDF}")
    path = workdir / "edited.yaml"
    path.write_text(source[:start] + text + source[start + length :])
    run(capsys, ["evaluate", str(path), "--segment-times", TIMES, "--json"])


# ---- URDF mutations -----------------------------------------------------------------------------
NUMERIC_ATTRIBUTES = ("xyz", "rpy", "value", "ixx", "iyy", "izz", "ixy", "ixz", "iyz", "lower", "upper", "radius",
                      "length", "size", "effort", "velocity")  # fmt: skip
BAD_NUMBERS = ["nan", "inf", "-inf", "abc", "", "0", "-1", "1e300", "-1e-300", "1e-300", "1 2", "-14.0"]
JOINT_TYPES = ["revolute", "prismatic", "fixed", "continuous", "floating", "planar", "screw", "ball", "bogus"]


@st.composite
def mutated_urdf(draw) -> str:
    """The cell's URDF with one or two random changes: an element dropped, a number made nan, inf, text,
    negative, zero or huge, a link or joint renamed, a joint's type swapped."""
    ET.register_namespace("drake", "http://drake.mit.edu")
    root = ET.parse(URDF).getroot()
    for _ in range(draw(st.integers(1, 2))):
        elements = [(parent, child) for parent in root.iter() for child in parent]
        what = draw(st.sampled_from(["drop", "number", "number", "rename", "type"]))
        if what == "drop":
            parent, child = draw(st.sampled_from(elements))
            parent.remove(child)
        elif what == "number":
            spots = [(e, a) for e in root.iter() for a in e.attrib if a in NUMERIC_ATTRIBUTES]
            element, attribute = draw(st.sampled_from(spots))
            parts = element.get(attribute).split() or [""]
            parts[draw(st.integers(0, len(parts) - 1))] = draw(st.sampled_from(BAD_NUMBERS))
            element.set(attribute, " ".join(parts))
        elif what == "rename":
            spots = [(e, a) for e in root.iter() for a in ("name", "link") if a in e.attrib]
            element, attribute = draw(st.sampled_from(spots))
            element.set(attribute, draw(st.sampled_from(NAMES)))
        else:
            joints = list(root.iter("joint"))
            draw(st.sampled_from([j for j in joints if "type" in j.attrib])).set(
                "type", draw(st.sampled_from(JOINT_TYPES))
            )
    return ET.tostring(root, encoding="unicode")


@st.composite
def renamed_joints(draw) -> dict:
    """The paper preset with a drive's joint (in motors and joint_limits alike) or the rail's renamed."""
    raw = yaml_load(filename=str(PRESET))
    name = draw(st.sampled_from(NAMES))
    if draw(st.booleans()):
        raw["linear_unit"]["joint"] = name
    else:
        i = draw(st.integers(0, 2))
        raw["motors"][i]["joint"] = raw["joint_limits"][i]["joint"] = name
    return raw


PRESET_DATA = yaml_load(filename=str(PRESET))
URDF_TEXT = URDF.read_text()
# Found by this test (one change each) and left to cell.py's checks of the plant's structure:


@examples(100, shrink=False)  # shrinking a URDF takes minutes; the reproducers are listed above
@given(
    plant=st.one_of(
        mutated_urdf().map(lambda urdf: (urdf, PRESET_DATA)), renamed_joints().map(lambda raw: (URDF_TEXT, raw))
    ),
    flags=case_flags(),
)
def test_urdf_mutations_are_one_line_or_a_result(workdir, capsys, plant, flags):
    urdf, raw = plant
    (workdir / "cell.urdf").write_text(urdf)
    (workdir / "urdf_preset.yaml").write_text(yaml_dump({**raw, "urdf": "cell.urdf"}))
    run(capsys, ["evaluate", str(workdir / "urdf_preset.yaml"), "--segment-times", TIMES, "--json", *flags])


# ---- random options of every command ------------------------------------------------------------
SEGMENT_TIMES = st.one_of(
    st.lists(NUMBERS, max_size=7).map(lambda v: ",".join(map(repr, v))),
    st.text(max_size=12),
    st.just(TIMES),
)


@examples(120)
@given(times=SEGMENT_TIMES, accel=st.none() | OPTION_VALUE, flags=case_flags(), json_flag=st.booleans())
def test_evaluate_options(capsys, times, accel, flags, json_flag):
    argv = ["evaluate", "paper_literal", f"--segment-times={times}", *flags, *(["--json"] if json_flag else [])]
    run(capsys, argv + ([] if accel is None else [f"--accel-time={accel}"]))


@examples(30)
@example(cycle="3", free=False, t_min=None, t_max=None, flags=[])  # solves that run
@example(cycle="3", free=True, t_min="2", t_max="4", flags=["--no-regen"])
@given(
    cycle=st.one_of(OPTION_VALUE, st.sampled_from(["3", "2.5", "7", "1e4", "0.2"])),
    free=st.booleans(),
    t_min=st.none() | OPTION_VALUE,
    t_max=st.none() | OPTION_VALUE,
    flags=case_flags(),
)
def test_optimize_options(capsys, cycle, free, t_min, t_max, flags):
    # the robot alone: its solves are the fastest
    argv = ["optimize", "paper_literal", "--json", "--robot-only", *[f for f in flags if f != "--robot-only"]]
    if free:
        argv += (
            ["--free-cycle-time"]
            + [f"--t-min={t_min}"] * (t_min is not None)
            + [f"--t-max={t_max}"] * (t_max is not None)
        )
    else:
        argv += [f"--cycle-time={cycle}"]
    run(capsys, argv)


def _few_points(t_from: str, t_to: str, step: str) -> bool:
    """Whether a sweep of these options is an error or at most 2 cycle times (the suite stays fast)."""
    try:
        rng = SweepRange(float(t_from), float(t_to), float(step))
    except (ValueError, DrakeCellError):
        return True
    return len(rng.cycle_times()) <= 2


@examples(12)
@example(t_from="3", t_to="2.9", step="0.1", flags=[])  # a sweep that runs
@given(
    t_from=st.one_of(OPTION_VALUE, st.sampled_from(["3", "2.9", "1e4"])),
    t_to=st.one_of(OPTION_VALUE, st.sampled_from(["2.9", "3", "0"])),
    step=st.one_of(OPTION_VALUE, st.sampled_from(["0.1", "1", "1e-12"])),
    flags=case_flags(),
)
def test_sweep_options(workdir, capsys, t_from, t_to, step, flags):
    assume(_few_points(t_from, t_to, step))  # and the robot alone: the suite stays fast
    out = workdir / "sweep.csv"
    run(capsys, ["sweep", "paper_literal", f"--from={t_from}", f"--to={t_to}", f"--step={step}", "-o", str(out),
                 "--json", "--robot-only", *[f for f in flags if f != "--robot-only"]])  # fmt: skip


@pytest.fixture(scope="module")
def optimum() -> dict:
    """An optimum JSON as `drake-cell optimize --json` prints it."""
    import io
    from contextlib import redirect_stdout

    buf = io.StringIO()
    with redirect_stdout(buf):
        assert cli.main(["optimize", "paper_literal", "--robot-only", "--cycle-time", "3", "--json"]) == 0
    return json.loads(buf.getvalue())


@st.composite
def bad_optimum(draw, optimum: dict) -> str:
    """The optimum's JSON text with random changes: a value replaced, an entry deleted, or text cut."""
    data = copy.deepcopy(optimum)
    for _ in range(draw(st.integers(1, 2))):
        path = draw(st.sampled_from(paths(data)))
        parent, last = _parent(data, path), path[-1]
        if draw(st.booleans()):
            del parent[last]
        else:
            parent[last] = draw(VALUES)
    text = json.dumps(data)
    if draw(st.integers(0, 9)) == 0:
        text = text[: draw(st.integers(0, len(text)))]
    return text


@examples(30)
@given(data=st.data(), fps=st.none() | OPTION_VALUE, labels=st.integers(0, 2))
def test_animate_options_and_bad_files(workdir, capsys, optimum, data, fps, labels):
    source = workdir / "optimum.json"
    source.write_text(data.draw(bad_optimum(optimum)))
    argv = ["animate", str(source), "-o", str(workdir / "a.html"), *["--label", "x"] * labels]
    run(capsys, argv + ([] if fps is None else [f"--fps={fps}"]))


def test_the_fuzzed_optimum_file_is_valid(workdir, capsys, optimum):
    """The unchanged optimum animates: the changes above are what the errors come from."""
    source = workdir / "good.json"
    source.write_text(json.dumps(optimum))
    code, out, _ = run(capsys, ["animate", str(source), "--fps", "5", "-o", str(workdir / "good.html")])
    assert code == 0 and out == f"written: {workdir / 'good.html'}\n"


@examples(30)
@given(data=st.data(), rate=OPTION_VALUE)
def test_trajectory_options_and_bad_files(workdir, capsys, optimum, data, rate):
    """A solution file for a controller: a changed field is a one-line error, never a CSV of another motion."""
    source = workdir / "optimum.json"
    source.write_text(data.draw(bad_optimum(optimum)))
    run(capsys, ["trajectory", str(source), f"--rate={rate}", "-o", str(workdir / "t.csv")])


@examples(60)
@given(data=st.data())
def test_solution_json_is_a_solution_or_a_drake_cell_error(optimum, data):
    """Solution.from_json on changed data: an equal round trip, or a DrakeCellError, never another exception."""
    from drake_cell.optimization.solution import Solution

    try:
        loaded = json.loads(data.draw(bad_optimum(optimum)))
    except json.JSONDecodeError:
        return
    try:
        solution = Solution.from_json(loaded)
    except DrakeCellError as e:
        assert "\n" not in str(e)
        return
    assert Solution.from_json(solution.to_json()).to_json() == solution.to_json()


ANY_VALUE = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-3, 10),
    st.floats(-10.0, 10.0) | st.sampled_from([float("nan"), float("inf")]),
    st.text(max_size=6),
    st.lists(st.floats(-1.0, 2.0), max_size=6).map(tuple),
    st.dictionaries(st.text(max_size=3), st.floats(0.1, 2.0), max_size=2),
)


@examples(60)
@given(argument=st.sampled_from(["cell", "case", "timing", "bspline"]), value=ANY_VALUE)
def test_evaluate_takes_any_argument_or_says_which(cell, argument, value):
    """The Python API's evaluate() with one argument replaced by anything: a result or a one-line
    DrakeCellError, never Python's or numpy's own exception from deep inside."""
    from drake_cell import Case, Timing, evaluate

    args = {"cell": cell, "case": Case(via_timing="paper"), "timing": Timing((0.8,) * 5), "bspline": None} | {
        argument: value
    }
    try:
        evaluate(**args)
    except DrakeCellError as e:
        assert "\n" not in str(e)


@examples(40)
@given(
    argument=st.sampled_from(["cell", "case", "cycle_time", "cycle_time_range", "solver", "starts", "trajectory"]),
    value=ANY_VALUE,
)
def test_optimize_takes_any_argument_or_says_which(cell, argument, value):
    from drake_cell import Case, optimize

    args = {"cell": cell, "case": Case(robot_only=True, via_timing="paper"), "cycle_time": 3.0} | {argument: value}
    if argument == "cycle_time_range":
        args.pop("cycle_time")
    try:
        optimize(**args)
    except DrakeCellError as e:
        assert "\n" not in str(e)

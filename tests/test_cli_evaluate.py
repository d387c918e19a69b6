"""`drake-cell evaluate`: the JSON it prints, and the one-line exit-code-2 errors of a user's mistake."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import HANG_S, PRESET, REPO
from scipy.integrate import quad

import drake_cell.cli as cli

TIMES = "0.4,0.4,0.6,0.4,0.4"
T_TOTAL = 2.2


@pytest.fixture
def run(monkeypatch, capsys):
    """Runs cli.main in-process; returns (exit code, stdout, stderr)."""

    def _run(*argv: str):
        code = cli.main(list(argv))
        out = capsys.readouterr()
        return code, out.out, out.err

    return _run


def table_energy_from_first_principles(T: float, ta: float) -> float:
    """Integral of V I of the linear unit (paper Table 2, R = 3 ohm assumed) over the double-S of Eq. 19."""
    m, fv, Fc, R, kt, kb, H = 5.18, 1e-3, 2e-2, 3.0, 3.12, 3.1, 0.8
    v0, w = H / (T - ta), np.pi / ta

    def P(t):
        if t < ta:
            qd, qdd = v0 / 2 * (1 - np.cos(w * t)), v0 / 2 * w * np.sin(w * t)
        elif t <= T - ta:
            qd, qdd = v0, 0.0
        else:
            u = t - (T - ta)
            qd, qdd = v0 / 2 * (1 + np.cos(w * u)), -v0 / 2 * w * np.sin(w * u)
        current = (m * qdd + fv * qd + Fc * np.sign(qd)) / kt
        return (R * current + kb * qd) * current

    return quad(P, 0, T, points=sorted({ta, T - ta}), epsabs=1e-12, epsrel=1e-12, limit=200)[0]


def _check_energy_json(d: dict) -> None:
    e, p = d["energy_J"], d["peak"]
    assert set(e) >= {"total", "robot", "linear_unit", "per_motor"}
    assert len(e["per_motor"]) == 3 and len(p["motor_torque_Nm"]) == 3 and len(p["motor_power_W"]) == 3
    assert e["total"] == pytest.approx(e["robot"] + e["linear_unit"], rel=1e-12)
    assert e["robot"] == pytest.approx(sum(e["per_motor"]), rel=1e-12)
    assert all(v >= 0 for v in p["motor_torque_Nm"] + p["motor_power_W"])


def test_evaluate_json_redundant(run):
    code, out, err = run("evaluate", str(PRESET), "--segment-times", TIMES, "--via-timing", "paper", "--json")
    assert code == 0 and err == ""
    d = json.loads(out)  # the whole stdout is one JSON object
    assert isinstance(d, dict)
    _check_energy_json(d)
    assert d["cycle_time_s"] == pytest.approx(T_TOTAL)
    assert d["accel_time_s"] == pytest.approx(T_TOTAL / 3)  # default t_a = T/3
    ref = table_energy_from_first_principles(T_TOTAL, T_TOTAL / 3)
    print(f"linear unit: CLI {d['energy_J']['linear_unit']:.9f} J, integral of V I {ref:.9f} J")
    assert d["energy_J"]["linear_unit"] == pytest.approx(ref, rel=1e-6)


def test_evaluate_json_accel_time_and_printed_formula(run):
    ta = 0.5
    code, out, _ = run(
        "evaluate", str(PRESET), "--segment-times", TIMES, "--via-timing", "paper", "--accel-time", str(ta), "--json"
    )
    assert code == 0
    d = json.loads(out)
    assert d["accel_time_s"] == ta
    assert d["energy_J"]["linear_unit"] == pytest.approx(table_energy_from_first_principles(T_TOTAL, ta), rel=1e-6)
    code, out, _ = run(
        "evaluate",
        str(PRESET),
        "--segment-times",
        TIMES,
        "--via-timing",
        "paper",
        "--table-formula",
        "printed",
        "--json",
    )
    printed = json.loads(out)["energy_J"]["linear_unit"]
    # the printed Eq. 21 lacks pi^2 on the dominant acceleration term
    assert printed < 0.2 * table_energy_from_first_principles(T_TOTAL, T_TOTAL / 3)


def test_evaluate_json_robot_only_and_non_regen(run):
    code, out, _ = run(
        "evaluate", str(PRESET), "--segment-times", TIMES, "--via-timing", "paper", "--robot-only", "--json"
    )
    assert code == 0
    robot = json.loads(out)
    _check_energy_json(robot)
    assert robot["energy_J"]["linear_unit"] == 0.0
    assert robot["energy_J"]["total"] == robot["energy_J"]["robot"]
    code, out, _ = run(
        "evaluate",
        str(PRESET),
        "--segment-times",
        TIMES,
        "--via-timing",
        "paper",
        "--robot-only",
        "--no-regen",
        "--json",
    )
    burn = json.loads(out)
    _check_energy_json(burn)
    per_b, per_r = np.array(burn["energy_J"]["per_motor"]), np.array(robot["energy_J"]["per_motor"])
    assert np.all(per_b >= per_r - 1e-12)
    assert burn["energy_J"]["total"] > robot["energy_J"]["total"]


def test_evaluate_text_table(run):
    code, out, _ = run("evaluate", str(PRESET), "--segment-times", TIMES, "--via-timing", "paper")
    assert code == 0 and "energy [J]" in out and "motor torque" in out


def test_main_can_run_twice_in_one_process(capsys):
    for _ in range(2):
        assert cli.main(["evaluate", str(PRESET), "--segment-times", TIMES, "--via-timing", "paper", "--json"]) == 0
        json.loads(capsys.readouterr().out)


def _drake_cell(*argv: str) -> subprocess.CompletedProcess:
    exe = REPO / ".venv" / "bin" / "drake-cell"
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "drake_cell.cli"]
    return subprocess.run(cmd + list(argv), capture_output=True, text=True, timeout=HANG_S, cwd=REPO)


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--segment-times=0.4,0.4,0.6"], ["segment times", "5", "3"]),
        (["--segment-times=0.4,0,0.6,0.4,0.4"], ["segment times", "positive"]),
        (["--segment-times=0.4,-0.4,0.6,0.4,0.4"], ["segment times", "positive"]),
        (["--segment-times=0.4,x,0.6,0.4,0.4"], ["--segment-times"]),
        (["--segment-times=0.4,nan,0.6,0.4,0.4"], ["segment times"]),
        (["--segment-times", TIMES, "--accel-time", "1.5"], ["t_a", "1.1"]),  # T/2 = 1.1 s
        (["--segment-times", TIMES, "--accel-time", "0"], ["t_a"]),
        (["--segment-times", TIMES, "--accel-time=-0.2"], ["t_a"]),
        ([], ["--segment-times"]),  # argparse's own error, also one line
    ],
    ids=["count", "zero", "negative", "not_a_number", "nan", "ta_above_half", "ta_zero", "ta_negative", "missing_flag"],
)
def test_user_errors_exit_2_with_one_line(argv, words):
    r = _drake_cell("evaluate", str(PRESET), *argv)
    print(r.stderr.strip())
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert r.stdout == ""
    for w in words:
        assert w in r.stderr


def test_missing_preset_exits_2_with_one_line(tmp_path):
    missing = tmp_path / "no_such_preset.yaml"
    r = _drake_cell("evaluate", str(missing), "--segment-times", TIMES, "--via-timing", "paper", "--json")
    print(r.stderr.strip())
    assert r.returncode == 2 and "Traceback" not in r.stderr and r.stdout == ""
    assert len(r.stderr.strip().splitlines()) == 1
    assert "no_such_preset.yaml" in r.stderr


def test_broken_preset_exits_2_with_one_line(write_preset):
    path = write_preset(lambda raw: raw.update(payload_kg=-1.0))
    r = _drake_cell("evaluate", str(path), "--segment-times", TIMES, "--via-timing", "paper")
    assert r.returncode == 2 and "Traceback" not in r.stderr and r.stdout == ""
    assert len(r.stderr.strip().splitlines()) == 1 and "payload_kg" in r.stderr

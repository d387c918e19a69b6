"""The paper's study end to end (a coarse sweep): outputs, the report against summary.json, and the claims.

Each claim of the text is checked here from the written files (sweep.csv, optimum JSON) on the
calibrated preset, independently of drake_cell.paper.claims, and must agree with the report's verdict.
A claim that does not hold is an expected failure, with its numbers.
"""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO
from pydrake.math import RigidTransform

from drake_cell.case import Case
from drake_cell.cell.case_model import CaseModel
from drake_cell.cell.plant import Cell
from drake_cell.cli import main
from drake_cell.optimization.cycle_time_sweep import SweepRange
from drake_cell.paper.layout import LayoutGrid
from drake_cell.paper.reproduce import LAYOUT_CASE, PRESETS, reproduce
from drake_cell.paper.study import CASES, CONFIGS, case_of
from drake_cell.pipeline.evaluation import Evaluation, evaluate, evaluate_vector, profiles
from drake_cell.timing import Timing
from drake_cell.trajectories.double_s import table_power

pytestmark = pytest.mark.slow  # the whole study, once for the module

MODELS = REPO / "models"
COARSE = SweepRange(4.0, 2.0, 0.5)
SMALL_LAYOUT = LayoutGrid(3, 3, 2)


@pytest.fixture(scope="session")
def reproduced(tmp_path_factory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("results")
    presets = {p: MODELS / f"{p}.yaml" for p in PRESETS}
    summary = reproduce(out, presets, COARSE, workers=2, animate=False, layout_grid=SMALL_LAYOUT)
    return out, summary


def _sweep(out: Path, preset: str, case: str) -> dict[str, dict[float, float]]:
    rows = list(csv.DictReader((out / preset / case / "sweep.csv").open()))
    energy: dict[str, dict[float, float]] = {c: {} for c in CONFIGS}
    for r in rows:
        if r["status"] == "optimal":
            energy[r["configuration"]][float(r["cycle_time_s"])] = float(r["energy_total_J"])
    return energy


def _optimum(out: Path, preset: str, case: str, config: str) -> dict:
    """The optimum's Solution JSON, with its evaluation's numbers (energy_J, cycle_time_s, accel_time_s) at the top."""
    sol = json.loads((out / preset / case / f"optimum_{config}.json").read_text())
    assert sol["status"] == "optimal", sol["detail"]
    return {**sol, **sol["evaluation"]}


def _verdict(summary: dict, key: str) -> dict:
    return next(c for c in summary["claims"]["paper_calibrated"] if c["key"] == key)


def _expect(holds: bool, summary: dict, key: str, numbers: str) -> None:
    verdict = _verdict(summary, key)
    assert verdict["holds"] == holds, (verdict, numbers)  # the report says what the files say
    if not holds:
        pytest.xfail(f"the paper's claim does not hold in this model: {verdict['claim']}: {numbers}")


def test_every_case_writes_its_files(reproduced):
    out, _ = reproduced
    for p in PRESETS:
        for c in CASES:
            folder = out / p / c
            names = {f.name for f in folder.iterdir()}
            assert {
                "sweep.csv",
                "optimum_robot_only.json",
                "optimum_redundant.json",
                "energy_vs_cycle_time.png",
                "joint_speed.png",
                "joint_acceleration.png",
                "path.png",
                "motor_power.png",
            } <= names
            assert not [n for n in names if n.endswith(".tmp")]
    assert (out / "REPORT.md").is_file() and (out / "index.html").is_file()


def test_optimum_json_is_the_exact_energy_of_its_timing(reproduced):
    out, _ = reproduced
    for c, regen in CASES.items():
        for g in CONFIGS:
            opt = _optimum(out, "paper_calibrated", c, g)
            timing = Timing.from_json(opt["timing"])
            assert list(timing.segment_times_s) == opt["segment_times_s"] and timing.accel_time_s == opt["accel_time_s"]
            again = evaluate(Cell.from_dict(opt["preset"]), case_of(g, regen), timing)
            assert again.energy_total_J == pytest.approx(opt["energy_J"]["total"], rel=1e-12)


def test_summary_holds_every_optimum(reproduced):
    _, summary = reproduced
    assert summary["reproduce_wall_s"] > 0
    for p in PRESETS:
        for c in CASES:
            for g in CONFIGS:
                entry = summary[p][c][g]
                assert entry["energy_J"] > 0 and COARSE.t_to <= entry["cycle_time_s"] <= COARSE.t_from


CONFIG_OF = {"robot alone": "robot_only", "redundant cell": "redundant"}
CASE_OF = {"regenerative": "regen", "non-regenerative": "non_regen"}


def report_rows(out, columns: str, label: str = r"paper_\w+") -> list[tuple]:
    """The report's table rows '| <label> | <drives> | <configuration> | <columns> |', parsed."""
    text = (out / "REPORT.md").read_text()
    return re.findall(rf"^\| ({label}) \| ([\w-]+) \| ([\w ]+) \| {columns} \|$", text, flags=re.M)


def test_report_numbers_are_the_summary_numbers(reproduced):
    out, summary = reproduced
    pct = r"([+-][\d.]+) %"
    rows = report_rows(
        out,
        rf"([\d.]+) \| ([\d.]+) \| {pct} \| ([\d.]+) \| ([\d.]+)(?: \(at the range's (\w+) bound\))? \| {pct}",
        r"paper_\w+(?: \(printed Eq. 21\)| \(synchronized\))?",
    )
    assert len(rows) == 2 * 4 + 2 + 2 * 2  # both presets, the printed Eq. 21, the synchronized via timing
    for label, case, config, E_paper, E, dE, T_paper, T, at_bound, dT in rows:
        preset = label.split(" ")[0]
        if "printed" in label:
            s = summary["printed_eq21"][preset][CASE_OF[case]][CONFIG_OF[config]]
        elif "synchronized" in label:
            s = summary[preset]["synchronized"][CASE_OF[case]][CONFIG_OF[config]]
        else:
            s = summary[preset][CASE_OF[case]][CONFIG_OF[config]]
        assert float(E) == pytest.approx(round(s["energy_J"], 2), abs=1e-9)
        assert float(T) == pytest.approx(round(s["cycle_time_s"], 3), abs=1e-9)
        assert float(dE) == pytest.approx(round(100 * (s["energy_J"] / float(E_paper) - 1), 1), abs=1e-9)
        assert float(dT) == pytest.approx(round(100 * (s["cycle_time_s"] / float(T_paper) - 1), 1), abs=1e-9)
        assert (at_bound or None) == s["at_bound"]  # an optimum at its range's end says so


def test_report_joint_ranges_are_the_summary_numbers(reproduced):
    out, summary = reproduced
    cell = r"\**(-?[\d.]+) \.\. (-?[\d.]+)(?: \(([\d.]+) \w+ beyond\))?\**"
    rows = report_rows(out, rf"{cell} \| {cell} \| {cell}")
    assert len(rows) == 2 * 4
    for preset, case, config, *cells in rows:
        s = summary[preset][CASE_OF[case]][CONFIG_OF[config]]
        for j in range(3):
            lo, hi, beyond = cells[3 * j : 3 * j + 3]
            assert float(lo) == pytest.approx(round(s["joint_range"]["min"][j], 3), abs=1e-9)
            assert float(hi) == pytest.approx(round(s["joint_range"]["max"][j], 3), abs=1e-9)
            assert (beyond != "") == (s["beyond_position_limits"][j] > 0)


def test_report_optima_within_position_limits_are_the_summary_numbers(reproduced):
    out, summary = reproduced
    rows = report_rows(out, r"([\d.]+) \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \| ([+-][\d.]+) %")
    assert len(rows) == 2 * 4
    for preset, case, config, E, T, E_held, T_held, cost in rows:
        s = summary[preset][CASE_OF[case]][CONFIG_OF[config]]
        w = s["within_position_limits"]
        assert w["status"] == "optimal"
        for shown, value, digits in ((E, s["energy_J"], 2), (T, s["cycle_time_s"], 3),
                                     (E_held, w["energy_J"], 2), (T_held, w["cycle_time_s"], 3)):  # fmt: skip
            assert float(shown) == pytest.approx(round(value, digits), abs=1e-9)
        assert float(cost) == pytest.approx(round(100 * (w["energy_J"] / s["energy_J"] - 1), 1), abs=1e-9)
        assert w["energy_J"] >= s["energy_J"] * (1 - 1e-6)  # a constraint more costs no less
        assert max(w["beyond_position_limits"]) <= 1e-6


# ---- the claims of the text, on the calibrated preset ----------------------------------------------


def test_claim_redundant_cell_needs_less_energy_at_every_T(reproduced):
    out, summary = reproduced
    worse = []
    for c in CASES:
        e = _sweep(out, "paper_calibrated", c)
        worse += [
            (c, T)
            for T in sorted(set(e["robot_only"]) & set(e["redundant"]))
            if e["redundant"][T] >= e["robot_only"][T]
        ]
    _expect(not worse, summary, "redundant_less_energy", f"not at {worse}")


def test_claim_saving_grows_as_T_shrinks(reproduced):
    out, summary = reproduced
    shrinking = []
    for c in CASES:
        e = _sweep(out, "paper_calibrated", c)
        Ts = sorted(set(e["robot_only"]) & set(e["redundant"]))
        saving = np.array([e["robot_only"][T] - e["redundant"][T] for T in Ts])
        shrinking += [(c, Ts[i], Ts[i + 1]) for i in range(len(Ts) - 1) if saving[i] <= saving[i + 1]]
    _expect(not shrinking, summary, "saving_grows", f"the saving does not grow from T to the shorter T at {shrinking}")


def test_claim_optimal_accel_time_is_a_third_of_T(reproduced):
    out, summary = reproduced
    ratios = [_optimum(out, "paper_calibrated", c, "redundant") for c in CASES]
    ratios = [o["accel_time_s"] / o["cycle_time_s"] for o in ratios]
    _expect(all(abs(r - 1 / 3) <= 0.01 for r in ratios), summary, "ta_is_T_over_3", f"t_a / T = {ratios}")


def test_claim_without_regeneration_more_energy_and_longer_T(reproduced):
    out, summary = reproduced
    pairs = [
        (_optimum(out, "paper_calibrated", "regen", g), _optimum(out, "paper_calibrated", "non_regen", g))
        for g in CONFIGS
    ]
    ok = all(
        n["energy_J"]["total"] > r["energy_J"]["total"] and n["cycle_time_s"] > r["cycle_time_s"] for r, n in pairs
    )
    _expect(
        ok,
        summary,
        "non_regen_more_longer",
        "; ".join(
            f"{r['energy_J']['total']:.2f} J / {r['cycle_time_s']:.3f} s vs "
            f"{n['energy_J']['total']:.2f} J / {n['cycle_time_s']:.3f} s"
            for r, n in pairs
        ),
    )


def test_claim_table_regenerates_negligible_energy(reproduced):
    out, summary = reproduced
    fractions = []
    for c, regen in CASES.items():
        opt = _optimum(out, "paper_calibrated", c, "redundant")
        model = CaseModel.build(Cell.from_dict(opt["preset"]), case_of("redundant", regen))
        x = model.vector(Timing(tuple(opt["segment_times_s"]), opt["accel_time_s"]))
        t = np.linspace(0, opt["cycle_time_s"], 40001)
        prof = profiles(model, evaluate_vector(model, x), t)
        # the table's power from first principles: F = m a + f_v v + F_c sign(v), P = (R F / k_t + k_b v) F / k_t
        lu = model.linear_unit
        F = lu.mass * prof["q4dd"] + lu.viscous * prof["q4d"] + lu.coulomb * np.sign(prof["q4d"])
        P = (lu.resistance * F / lu.force_constant + lu.back_emf * prof["q4d"]) * F / lu.force_constant
        np.testing.assert_allclose(P, table_power(lu, prof["q4d"], prof["q4dd"]), atol=1e-12)
        fractions.append(-np.trapezoid(np.minimum(P, 0), t) / opt["energy_J"]["total"])
    _expect(
        all(f <= 0.01 for f in fractions),
        summary,
        "table_regeneration_negligible",
        f"regenerated / cell energy = {fractions}",
    )


# ---- beyond the paper: the synchronized via timing and the layout study ---------------------------


def _via_misses_by_hand(preset: dict, evaluation: Evaluation) -> np.ndarray:
    """The tool frame's origin in the workpiece frame at each via-point's time, by the plant's own forward
    kinematics of the whole cell (robot joints and table set by name), against the via-points (mm)."""
    cell = Cell.from_dict(preset)
    plant, context = cell.plant, cell.plant.CreateDefaultContext()
    lu = preset["linear_unit"]
    tool, workpiece = plant.GetFrameByName(preset["robot"]["tool_frame"]), plant.GetFrameByName(lu["workpiece_frame"])
    X_offset = RigidTransform(np.asarray(lu["workpiece_offset_m"], dtype=float))
    t_via = np.concatenate([[0.0], np.cumsum(evaluation.segment_times_s)])
    p_T = []
    for t in t_via:
        for m, q in zip(preset["motors"], evaluation.robot_trajectory.value(t)[:, 0], strict=True):
            joint = plant.GetJointByName(m["joint"])
            (joint.set_angle if hasattr(joint, "set_angle") else joint.set_translation)(context, q)
        plant.GetJointByName(lu["joint"]).set_translation(context, evaluation.table_trajectory.motion.evaluate(t))
        p_T.append(X_offset.inverse() @ plant.CalcRelativeTransform(context, workpiece, tool).translation())
    return 1e3 * np.linalg.norm(np.array(p_T) - np.asarray(preset["task"]["via_points_m"]), axis=1)


@pytest.mark.parametrize("preset", PRESETS)
def test_paper_timing_via_misses_are_the_plants_forward_kinematics(reproduced, preset):
    """summary.json's misses of the paper's via timing, recomputed from the optimum's file; the synchronized
    optimum passes every via-point, and its numbers are its file's."""
    out, summary = reproduced
    for c in CASES:
        sol = json.loads((out / preset / c / "optimum_redundant.json").read_text())
        miss = _via_misses_by_hand(sol["preset"], Evaluation.from_json(sol["evaluation"]))
        np.testing.assert_allclose(summary[preset]["paper_timing_via_miss_mm"][c], miss, rtol=1e-9, atol=1e-6)
        assert miss[0] < 1e-6 and miss[-1] < 1e-6 and miss[1:-1].min() > 1.0  # only the first and last are met
        synced = json.loads((out / preset / c / "optimum_redundant_synchronized.json").read_text())
        assert synced["status"] == "optimal" and synced["case"]["via_timing"] == "synchronized"
        assert _via_misses_by_hand(synced["preset"], Evaluation.from_json(synced["evaluation"])).max() < 1e-6
        s = summary[preset]["synchronized"][c]["redundant"]
        assert s["energy_J"] == synced["evaluation"]["energy_J"]["total"]
        assert s["cycle_time_s"] == synced["evaluation"]["cycle_time_s"]


def test_layout_best_is_the_least_of_its_grid(reproduced):
    """The layout study's best placement is the least energy of its grid in summary.json and in layout.csv;
    the preset's own layout, solved the same way, is the synchronized optimum of the study."""
    out, summary = reproduced
    layout = summary["layout"]
    E = np.array([[[o["energy_J"] if o["energy_J"] is not None else np.nan for o in row] for row in col]
                  for col in layout["redundant"]])  # fmt: skip
    assert E.shape == (SMALL_LAYOUT.nx, SMALL_LAYOUT.ny, SMALL_LAYOUT.nh) and np.isfinite(E).any()
    i, j, k = np.unravel_index(np.nanargmin(E), E.shape)
    best = layout["best"]
    assert (best["x_m"], best["y_m"], best["stroke_m"]) == (layout["x_m"][i], layout["y_m"][j], layout["stroke_m"][k])
    assert best["energy_J"] == np.nanmin(E)
    rows = [r for r in csv.DictReader((out / "layout" / "layout.csv").open()) if r["configuration"] == "redundant"]
    assert len(rows) == E.size
    assert min(float(r["energy_J"]) for r in rows if r["status"] == "optimal") == pytest.approx(
        best["energy_J"], rel=1e-8
    )
    own = layout["preset_layout"]["redundant"]
    preset, case = LAYOUT_CASE
    assert own["energy_J"] == pytest.approx(summary[preset]["synchronized"][case]["redundant"]["energy_J"], rel=1e-6)
    assert best["saving_vs_preset_layout"] == pytest.approx(1 - best["energy_J"] / own["energy_J"], rel=1e-12)
    assert (out / "layout" / "layout.png").is_file()


DRIVE_FOLDERS = {"regenerative": "regen", "shared-bus": "shared_bus", "per-drive": "non_regen"}


@pytest.mark.parametrize("preset", PRESETS)
def test_shared_bus_lies_between_regenerative_and_per_drive_at_the_optima(reproduced, preset):
    """regen <= shared bus <= per-drive for the optima, though they lie at different cycle times.

    Eq. 22's constraints do not involve the drives (the same peaks at a timing whatever the drives), so each
    optimum's timing is feasible under the other kinds. At one timing E_regen = int(sum P) <= E_bus =
    int(max(sum P, 0)) <= E_per_drive + R, where sum P includes the table's power and R = int(max(-P_table, 0))
    is the table's braking, which the per-drive case credits (its table's energy is Eq. 21, the integral of the
    signed power) and the bus may not (R = 0 for the robot alone, whose table stands still). Hence the bus
    optimum's timing is a regenerative timing with no more energy than the bus optimum, and the per-drive
    optimum's timing a bus timing with at most the per-drive optimum's energy plus R: checked by evaluating
    every optimum's timing under every kind of drive, which a solver's local optimum cannot fail."""
    out, summary = reproduced
    cell = Cell.from_yaml(MODELS / f"{preset}.yaml")
    for g in CONFIGS:
        entry = summary[preset]["shared_bus"][g]
        files = {d: json.loads((out / preset / f / f"optimum_{g}.json").read_text()) for d, f in DRIVE_FOLDERS.items()}
        assert files["shared-bus"]["case"]["drives"] == "shared-bus" and files["shared-bus"]["status"] == "optimal"
        assert f'href="{preset}/shared_bus/optimum_{g}.json"' in (out / "index.html").read_text()
        assert entry["energy_J"] == files["shared-bus"]["evaluation"]["energy_J"]["total"]
        assert entry["cycle_time_s"] == files["shared-bus"]["evaluation"]["cycle_time_s"]
        optimum = {o: files[o]["evaluation"]["energy_J"]["total"] for o in DRIVE_FOLDERS}
        E, braking = {}, {}  # E[drives][whose optimum's timing]
        for o, sol in files.items():
            timing = Timing.from_json(sol["timing"])
            runs = {
                d: evaluate(cell, Case(drives=d, robot_only=g == "robot_only", via_timing="paper"), timing)
                for d in DRIVE_FOLDERS
            }
            for d, e in runs.items():
                E.setdefault(d, {})[o] = e.energy_total_J
                np.testing.assert_array_equal(e.peaks.stacked(), runs["regenerative"].peaks.stacked())
            assert E[o][o] == pytest.approx(optimum[o], rel=1e-9)
            model = CaseModel.build(cell, Case(drives="per-drive", robot_only=g == "robot_only", via_timing="paper"))
            t = np.linspace(0.0, timing.cycle_time_s, 40001)
            braking[o] = -np.trapezoid(np.minimum(profiles(model, runs["per-drive"], t)["table_power"], 0.0), t)
            assert E["regenerative"][o] <= E["shared-bus"][o] + 1e-9 <= E["per-drive"][o] + braking[o] + 2e-9
        print(preset, g, "optima", optimum, "each optimum's timing under each kind of drive", E, "R", braking)
        # Hence the optima themselves: regen <= bus <= per-drive + R (each optimum no higher than any timing's).
        assert optimum["regenerative"] <= optimum["shared-bus"] + 1e-6 * optimum["shared-bus"]
        assert optimum["shared-bus"] <= (optimum["per-drive"] + braking["per-drive"]) * (1 + 1e-6)


def test_report_drives_table_is_the_summary_numbers(reproduced):
    """The three kinds of drive side by side in REPORT.md, and its sentence's ranges, are summary.json's."""
    out, summary = reproduced
    text = (out / "REPORT.md").read_text()
    num, pct = r"([\d.]+)", r"([+-][\d.]+) %"
    rows = re.findall(r"^\| (paper_\w+) \| ([\w ]+) \| " + " \\| ".join([num] * 6 + [pct] * 2) + " \\|$", text, re.M)
    assert len(rows) == len(PRESETS) * len(CONFIGS)
    saved, left, recovered = [], [], []
    for preset, config, *cells in rows:
        E = {k: summary[preset][k][CONFIG_OF[config]]["energy_J"] for k in ("regen", "shared_bus", "non_regen")}
        T = {k: summary[preset][k][CONFIG_OF[config]]["cycle_time_s"] for k in E}
        expected = [x for k in E for x in (round(E[k], 2), round(T[k], 3))]
        saved.append(100 * (1 - E["shared_bus"] / E["non_regen"]))
        left.append(100 * (E["shared_bus"] / E["regen"] - 1))
        recovered.append(100 * (E["non_regen"] - E["shared_bus"]) / (E["non_regen"] - E["regen"]))
        expected += [round(-saved[-1], 1), round(left[-1], 1)]
        np.testing.assert_allclose([float(c) for c in cells], expected, atol=1e-9)
    sentence = re.search(r"On the shared bus the optimum needs ([\d.]+) to ([\d.]+) % less energy .* still ([\d.]+) "
                         r"to ([\d.]+) % more .* recovers (\d+) to (\d+) %", text)  # fmt: skip
    assert sentence, "the drives section's sentence"
    spans = [(min(v), max(v)) for v in (saved, left)]
    np.testing.assert_allclose([float(g) for g in sentence.groups()[:4]], np.round(spans, 1).ravel(), atol=1e-9)
    assert [int(g) for g in sentence.groups()[4:]] == [round(min(recovered)), round(max(recovered))]


def test_paper_only_runs_the_paper_alone(tmp_path):
    """--paper-only: no synchronized via timing, no layout study, no shared DC bus."""
    summary = reproduce(tmp_path / "r", {"paper_literal": MODELS / "paper_literal.yaml"}, SweepRange(3.0, 2.5, 0.5),
                        animate=False, paper_only=True)  # fmt: skip
    assert "synchronized" not in summary["paper_literal"] and "layout" not in summary
    assert "claims_synchronized" not in summary and not (tmp_path / "r" / "layout").exists()
    assert (
        "shared_bus" not in summary["paper_literal"] and not (tmp_path / "r" / "paper_literal" / "shared_bus").exists()
    )
    assert summary["paper_literal"]["paper_timing_via_miss_mm"]["regen"] is not None
    assert "(synchronized)" not in (tmp_path / "r" / "REPORT.md").read_text()
    assert "beyond_434" not in summary and "## Beyond the 434" not in (tmp_path / "r" / "REPORT.md").read_text()


def test_a_bad_layout_grid_is_one_line(tmp_path, capsys):
    assert main(["reproduce", "-o", str(tmp_path / "r"), "--layout-grid", "7x7"]) == 2
    assert capsys.readouterr().err.strip() == (
        "drake-cell reproduce: error: layout grid '7x7': expected NXxNYxNH, e.g. 9x9x4"
    )
    assert not (tmp_path / "r").exists()


# ---- beyond the paper: the free form against the 434 ------------------------------------------------------
def test_beyond_the_434_section_reports_every_comparison(reproduced):
    """Every preset, case and configuration: all four solves optimal, the free form below the 434 at T (it starts
    from the 434's optimum refitted), its row in REPORT.md as in summary.json, and the three overlay figures;
    --paper-only has none of it (test_paper_only_runs_the_paper_alone's run)."""
    out, _ = reproduced
    data = json.loads((out / "summary.json").read_text())["beyond_434"]
    assert set(data) == {f"{p}/{c}/{g}" for p in PRESETS for c in CASES for g in CONFIGS}
    section = (out / "REPORT.md").read_text().split("## Beyond the 434", 1)[1]
    for key, v in data.items():
        p, c, g = key.split("/")
        assert set(v["status"].values()) == {"optimal"}, (key, v["status"])
        at, free = v["at_cycle_time"], v["free_cycle_time"]
        assert at["saving_J"] > 0 and free["saving_J"] > 0, key
        assert f"| {p} | {c} | {g} | {at['energy_434_J']:.4f} | {at['energy_free_form_J']:.4f} |" in section
        assert all(
            (out / "beyond_434" / p / c / g / f).is_file() for f in ("joint_speed.png", "path.png", "motor_power.png")
        )

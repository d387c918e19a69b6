"""No false "failed" (issue 11, item 5): wherever a cycle time is proved feasible, optimize returns optimal, and
a sweep stops where a free-cycle-time search finds nothing shorter.

The two cases of the issue, and random reachable tasks on the paper's cell: DRAKE_CELL_RANDOM_TASKS of them
(default 6; `make fuzz` runs 32), each with its own seed.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from drake_cell import Case, Cell, Solution, Status, optimize, sweep
from drake_cell.cell.case_model import FEASIBILITY_TOLERANCE, CaseModel
from drake_cell.cell.presets import MODELS_DIR
from drake_cell.optimization.cycle_time_sweep import SweepRange
from drake_cell.optimization.solve import default_starts, scale_to
from drake_cell.optimization.timing_program import TimingProblem
from drake_cell.paper.layout import least_energy, placed_cell
from drake_cell.pipeline.energy import cell_energy, velocity_pieces
from drake_cell.pipeline.motion import every_segment, fit_motion, samples_at

SMALL_SCARA = Path(__file__).resolve().parent / "data" / "small_scara_8via" / "small_scara_8via.yaml"
RANDOM_TASKS = int(os.environ.get("DRAKE_CELL_RANDOM_TASKS", "6"))
FREE_RANGE = (0.6, 24.0)  # s: wide enough for every random task (the slowest needs 20 s)


def test_paper_robot_alone_non_regenerative_sweep_stops_at_the_feasibility_bound(cell):
    """The sweep stopped at 1.59 s "failed" (SNOPT 1.3e-6 past the j3 power bound: the refined peak jumped by
    4e-7 as the timing moved) while optimize found optima down to 1.565 s. Now the sweep reaches 1.57 s and
    stops at 1.56 s infeasible, naming the j1 power, and a free-cycle-time search agrees: a feasible T in
    (1.56, 1.57], none at or below 1.56 s."""
    case = Case(robot_only=True, drives="per-drive", via_timing="paper")
    result = sweep(cell, case, SweepRange(1.62, 1.5, 0.01))
    assert result.shortest_feasible_s == pytest.approx(1.57)
    last = result.solutions[-1]
    assert result.stopped_at_s == pytest.approx(1.56) and last.status is Status.INFEASIBLE, last.detail
    assert "largest violation" in last.limits_text and "motor power of j1" in last.limits_text
    for T in (1.565, 1.58, 1.59):
        rec = optimize(cell, case, cycle_time=T)
        assert rec.success, f"{T} s: {rec.detail}"
    inside = optimize(cell, case, cycle_time_range=(1.56, 1.57))
    assert inside.success and inside.timing.cycle_time_s > 1.56, inside.detail
    assert not optimize(cell, case, cycle_time_range=(1.5, 1.56)).success


@pytest.fixture(scope="module")
def small_scara() -> Cell:
    return Cell.from_yaml(SMALL_SCARA)


def test_small_scara_synchronized_optima_at_fixed_cycle_times(small_scara):
    """optimize at 3.5, 4 and 4.5 s ended "failed (SNOPT info 41, a lower point nearby, after 4 restarts)":
    j3's velocity dips through zero over 0.35 % of segment 5, narrower than the root grid, so E jumped by
    1.4e-3 J; and where it only touches zero, the dip's energy has an infinite slope on which SNOPT stalls.
    Now each is optimal, the free-cycle-time optimum (11.62 J at 3.806 s) is below all of them, no random
    feasible step of up to 10 ms lowers the energy at 4 s, and IPOPT (which took 27-96 s a start and failed)
    reaches SNOPT's energy at 4.5 s."""
    case = Case(via_timing="synchronized")
    free = optimize(small_scara, case, cycle_time_range=(2.0, 7.0))
    assert free.success, free.detail
    assert free.energy_total_J == pytest.approx(11.62, abs=0.005)
    assert free.timing.cycle_time_s == pytest.approx(3.806, abs=0.002)
    model = CaseModel.build(small_scara, case)
    for T in (3.5, 4.0, 4.5):
        rec = optimize(small_scara, case, cycle_time=T)
        assert rec.success, f"{T} s: {rec.detail}"
        assert free.energy_total_J <= rec.energy_total_J
        if T == 4.0:
            problem = TimingProblem(model, cycle_time=T)
            x = model.vector(rec.timing)
            rng = np.random.default_rng(4)
            lowest = 0.0
            for h in (1e-5, 1e-4, 1e-3, 1e-2):
                for _ in range(25):
                    d = rng.standard_normal(x.size)
                    d[:-1] -= d[:-1].mean()  # keep the cycle time
                    y = x + h * d / np.linalg.norm(d)
                    if problem.check.violation(y)[0] <= 0:
                        lowest = min(lowest, problem.check.energy(y) / rec.energy_total_J - 1)
            print(f"lowest relative change of E at 4 s: {lowest:.1e}")
            assert lowest > -1e-7  # measured -1.4e-8 (the stall, 4 restarts in: a point 1e-4 lower)
    ipopt = optimize(small_scara, case, cycle_time=4.5, solver="ipopt")
    assert ipopt.success, ipopt.detail
    assert ipopt.energy_total_J == pytest.approx(rec.energy_total_J, rel=1e-6)  # rec: SNOPT's at 4.5 s


# Where SNOPT stalled at 4 s (4 restarts in): j3's velocity dips through zero in segment 5, over 0.35 % of it.
DIP = [0.44651, 0.33965, 0.62798, 0.75219, 1.08324, 0.35933, 0.39110, 1.78022]


def test_small_scara_energy_cuts_a_velocity_dip_narrower_than_the_root_grid(small_scara):
    """With roots looked for on a grid of 1/64 of a segment only, this dip was missed: j3's energy in segment 5
    was off by -1.6e-4 J here and by +1.2e-3 J 50 us away (E jumped as the timing moved), and two Newton steps
    left a root of j2 3e-6 off (its gradient 1e-4 off). Now each motor's energy in each segment equals a
    trapezoid on 200,000 points a segment, and the gradient equals central differences."""
    model = CaseModel.build(small_scara, Case(via_timing="synchronized"))
    nseg = model.num_segments
    s = np.linspace(0.0, 1.0, 200_001)
    d = np.append(np.eye(nseg)[1] - 1 / nseg, 0.0)  # T_2 down, the others up, T kept
    for x in (np.array(DIP), np.array(DIP) - 5e-5 * d):
        motion = fit_motion(model, x)
        power = samples_at(model, motion, *every_segment(nseg, s)).motor.power.reshape(3, nseg, -1)
        dense = np.trapezoid(power, s, axis=-1) * motion.spline.durations
        (root_seg, _, root_joint), (seg, s_q, w) = velocity_pieces(model, motion.spline)
        assert np.count_nonzero((root_seg == 4) & (root_joint == 2)) == 2  # the dip
        p = samples_at(model, motion, seg, s_q).motor.power * w * motion.spline.durations[seg]
        quad = np.stack([np.bincount(seg, p[j], minlength=nseg) for j in range(3)])
        print(f"largest |quadrature - trapezoid| of a motor in a segment: {np.abs(quad - dense).max():.1e} J")
        assert np.abs(quad - dense).max() < 1e-6  # measured 2e-7 (the trapezoid's own error at the jumps)
    x, h = np.array(DIP), 1e-8
    exact = cell_energy(model, fit_motion(model, x, gradient=True)).d_total
    energy = [
        cell_energy(model, fit_motion(model, x + h * e)).total - cell_energy(model, fit_motion(model, x - h * e)).total
        for e in np.eye(x.size)
    ]
    np.testing.assert_allclose(exact, np.array(energy) / (2 * h), rtol=1e-5)


def test_kept_tangency_gradient_matches_central_differences(small_scara):
    """At the optimum at 4 s, j3's velocity touches zero in segment 5: kept on its side, a constraint whose
    gradient (at the velocity's lowest point in its window) equals central differences."""
    case = Case(via_timing="synchronized")
    model = CaseModel.build(small_scara, case)
    x = model.vector(optimize(small_scara, case, cycle_time=4.0).timing)
    problem = TimingProblem(model, cycle_time=4.0)
    assert problem.keep_tangencies_at(x)
    rows = slice(problem.limits.n_g, None)
    g, dg = problem.functions.at(x)[2][rows], problem.functions.at(x)[3][rows]
    assert g.size == 1 and g[0] <= 0
    h = 1e-7
    fd = [
        (problem.functions.values(x + h * e)[1][rows] - problem.functions.values(x - h * e)[1][rows]) / (2 * h)
        for e in np.eye(x.size)
    ]
    np.testing.assert_allclose(dg, np.column_stack(fd), rtol=1e-5, atol=1e-9)


def test_small_scara_sweep_agrees_with_the_free_cycle_time_optimum(small_scara):
    """The sweep stopped at 4.4 s and reported a wrong shortest time and least energy; now every cycle time
    from 4.5 s to 3 s is optimal, and its least energy is at the free-cycle-time optimum, to its step: above
    the free optimum's, below the free optimum's timing slowed down to it."""
    case = Case(via_timing="synchronized")
    result = sweep(small_scara, case, SweepRange(4.5, 3.0, 0.5))
    assert result.stopped_at_s is None, result.solutions[-1].detail
    free = optimize(small_scara, case, cycle_time_range=(3.0, 4.5))
    best_T, best = result.best()
    assert abs(best_T - free.timing.cycle_time_s) <= 0.5
    model = CaseModel.build(small_scara, case)
    slowed = scale_to(model, model.vector(free.timing), best_T)
    slowed_energy = TimingProblem(model, cycle_time=best_T).check.energy(slowed)
    assert free.energy_total_J <= best.energy_total_J <= slowed_energy * (1 + 1e-9)


# ---- random reachable tasks -----------------------------------------------------------------------------------
R_IN, R_OUT = 0.15, 0.75  # the SCARA's annulus (0.1 to 0.8 m), 5 cm inside
Z_RANGE = (0.0, 0.35)  # the quill's stroke (-0.05 to 0.4 m), inside
CASES = [
    Case(robot_only=True, via_timing="paper"),
    Case(robot_only=True, drives="per-drive", via_timing="paper"),
    Case(via_timing="paper"),
    Case(drives="per-drive", via_timing="paper"),
    Case(via_timing="synchronized"),
    Case(via_timing="synchronized", drives="per-drive"),
]


# The largest angle (rad) between j1 and the direction to the tool: atan2(L2 sin b, L1 + L2 cos b) over the
# elbow angle b, 0.88 rad at cos b = -L2 / L1. A point whose direction from the base stays this much (and a
# little more) inside j1's limits of +-3.1 rad is reached within them on both elbows.
J1_MARGIN_RAD = 0.95


def random_task(seed: int, stroke: float) -> list[list[float]]:
    """4 to 8 via-points (table frame) that the robot reaches within its joint limits wherever the table is on
    its stroke along x (the direction to a point turns toward +x as the table moves: checked at its start)."""
    rng = np.random.default_rng([20190220, seed])
    n = int(rng.integers(4, 9))
    points = []
    while len(points) < n:
        x, y, z = rng.uniform(-R_OUT, 0.0), rng.uniform(-R_OUT, R_OUT), rng.uniform(*Z_RANGE)
        ends = np.hypot([x, x + stroke], y)
        nearest = abs(y) if x <= 0 <= x + stroke else ends.min()  # to the base, over the table's travel
        if ends.max() <= R_OUT and nearest >= R_IN and abs(np.arctan2(y, x)) <= np.pi - J1_MARGIN_RAD:
            points.append([round(x, 3), round(y, 3), round(z, 3)])
    return points


def test_layout_placement_whose_two_starts_fail_is_solved_from_the_spread_starts():
    """The layout study's placement (-0.783, -0.176) m with a 1 m stroke (calibrated preset, synchronized via
    timing, regenerative) came out "failed" from its two starts; its chord start still fails (a via-point out of
    reach). Where a start fails, the starts spread over the range that were not tried follow: optimal, and no
    higher than optimize's own best of all six."""
    cell = placed_cell(Cell.from_yaml(MODELS_DIR / "paper_calibrated.yaml"), (-0.782654, -0.176055), 1.0)
    model = CaseModel.build(cell, Case(via_timing="synchronized"))
    rng = SweepRange()
    got, _ = least_energy(model, rng)
    best = optimize(cell, Case(via_timing="synchronized"), cycle_time_range=(rng.t_to, rng.t_from))
    assert got.status == "optimal" and best.success, best.detail
    assert got.energy_J <= best.energy_total_J * (1 + 1e-9)


def test_layout_placement_at_the_edge_of_the_reach_is_solved_from_its_neighbours_optimum():
    """The same placement: its own starts end in a poor local optimum (optimize's six: 24.5 J, where the same place
    with a 0.8 m stroke needs 14.5 J). From the optimum of that neighbour in the layout grid it ends far nearer
    the neighbour's energy (16.6 J; `pytest -s` prints the three)."""
    base, case, rng = (
        Cell.from_yaml(MODELS_DIR / "paper_calibrated.yaml"),
        Case(via_timing="synchronized"),
        SweepRange(),
    )
    neighbour, x_neighbour = least_energy(CaseModel.build(placed_cell(base, (-0.782654, -0.176055), 0.8), case), rng)
    cell = placed_cell(base, (-0.782654, -0.176055), 1.0)
    got, _ = least_energy(CaseModel.build(cell, case), rng, [x_neighbour])
    six = optimize(cell, case, cycle_time_range=(rng.t_to, rng.t_from))
    assert got.status == "optimal" and neighbour.status == "optimal" and six.success, six.detail
    print(f"from the neighbour {got.energy_J:.4f} J, optimize {six.energy_total_J:.4f} J, ", end="")
    print(f"the neighbour itself {neighbour.energy_J:.4f} J")
    assert abs(got.energy_J - neighbour.energy_J) < 0.5 * abs(six.energy_total_J - neighbour.energy_J)


def test_layout_placement_beyond_a_joint_limit_is_infeasible_and_names_it():
    """The layout study's placement (-0.479, -0.432) m with a 0.8 m stroke: its place via-point, reached with
    the table at the end of its stroke, needs j2 = 2.950 rad on the preset's elbow, beyond the URDF's 2.9. Its
    optimum (16.15 J at 2.61 s from a neighbour's) was reported while the IK's limits went unchecked; now the
    via-points' joint limits are constraints, and the placement is infeasible, naming the joint."""
    cell = placed_cell(Cell.from_yaml(MODELS_DIR / "paper_calibrated.yaml"), (-0.478654, -0.432055), 0.8)
    model = CaseModel.build(cell, Case(via_timing="synchronized"))
    assert model.branch.q[-1, 1] == pytest.approx(2.950, abs=5e-4)
    alone, _ = least_energy(model, SweepRange())
    assert alone.status == "infeasible"
    problem = TimingProblem(model, cycle_time_range=(SweepRange().t_to, SweepRange().t_from))
    first = next(iter(default_starts(model, None, problem.cycle_time_range).values()))
    assert "j2 within its URDF limits" in problem.solve(first, "snopt", "chord").binding


def optimal_where_its_optimum_proves_it(cell: Cell, case: Case, what: str) -> tuple[Solution, CaseModel]:
    """The free-cycle-time optimum (asserted optimal) and the model on its IK branch, and `optimize` optimal at
    its T* and at 1.1 T*, cycle times its optimum, slowed down, proves feasible, with no more energy than that
    proof."""
    free = optimize(cell, case, cycle_time_range=FREE_RANGE)
    assert free.success, free.detail
    model = CaseModel.build(cell, case, branch=free.evaluation.branch)
    T_star, x_star = free.timing.cycle_time_s, model.vector(free.timing)
    print(f"{what}, {case.label}: T* = {T_star:.4f} s, E* = {free.energy_total_J:.5f} J")
    for T in (T_star, 1.1 * T_star):
        problem = TimingProblem(model, cycle_time=T)
        proof = scale_to(model, x_star, T)
        assert problem.check.violation(proof)[0] <= FEASIBILITY_TOLERANCE  # feasible: T is proved
        rec = optimize(cell, case, cycle_time=T)
        assert rec.success, f"{T:.4f} s: {rec.detail}"
        assert rec.energy_total_J <= problem.check.energy(proof) * (1 + 1e-6)
    return free, model


@pytest.mark.parametrize("seed", range(RANDOM_TASKS))
def test_random_task_has_no_false_failure(cell, seed):
    """A random task in one of the six cases: optimal at the free-cycle-time optimum T* and at cycle times that
    its solution, slowed down, proves feasible; a sweep from T* down does not stop above T*, its least energy
    is no lower than the free optimum's, and where it stops a free-cycle-time search a step below finds
    nothing."""
    case = CASES[seed % len(CASES)]
    via = random_task(seed, cell.config.linear_unit.stroke_m)
    task_cell = cell.with_changes(
        {
            "task.via_points_m": via,
            "task.via_point_frames": ["workpiece"] * len(via),
            "task.via_points_at_table_start": (len(via) + 1) // 2,  # the first half, the middle one included
        }
    )
    free, model = optimal_where_its_optimum_proves_it(task_cell, case, f"{len(via)} via-points")
    T_star = free.timing.cycle_time_s
    step = round(T_star / 4, 2)
    result = sweep(task_cell, case, SweepRange(round(T_star + step, 2), FREE_RANGE[0], step), branch=free.branch)
    assert result.shortest_feasible_s <= T_star, result.solutions[-1].detail
    assert result.best()[1].energy_total_J >= free.energy_total_J * (1 - 1e-6)
    if result.stopped_at_s is not None:  # a feasible T below it would prove it feasible (slowed down)
        lowest = model.num_segments * model.min_segment_time_s
        below = optimize(
            task_cell,
            case,
            cycle_time_range=(max(result.stopped_at_s - step, lowest), result.stopped_at_s),
            branch=free.branch,
        )
        assert not below.success, (
            f"feasible at {below.timing.cycle_time_s:.4f} s, the sweep stopped at {result.stopped_at_s}"
        )
        print(f"sweep: shortest feasible {result.shortest_feasible_s} s, stopped at {result.stopped_at_s} s")


@pytest.mark.parametrize("via_timing", ["paper", "synchronized"])
def test_the_six_axis_cell_has_no_false_failure(via_timing):
    """irb120_rail's own task, under both via timings: optimal at its free-cycle-time optimum T* and at 1.1 T*,
    cycle times that its solution, slowed down, proves feasible."""
    optimal_where_its_optimum_proves_it(Cell.from_yaml("irb120_rail"), Case(via_timing=via_timing), "irb120_rail")

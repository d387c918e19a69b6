"""The cell's electric energy: energy balance of an ideal cell, regenerative vs non-regenerative
drives, convergence of the quadrature of Eq. 5, and the exact gradient used by the optimiser."""

from __future__ import annotations

import numpy as np
import pytest

from drake_cell.case import Case
from drake_cell.cell.case_model import CaseModel
from drake_cell.cell.config import load_config
from drake_cell.cell.plant import Cell
from drake_cell.numerics.samples import Slots, dense, weighted_sum
from drake_cell.pipeline.energy import cell_energy
from drake_cell.pipeline.evaluation import evaluate, evaluate_vector, profiles
from drake_cell.pipeline.motion import fit_motion
from drake_cell.timing import Timing

G = 9.81  # docs/design.md
M3 = 2.0  # quill mass, paper Table 1 (link 3)
FAST = [0.4, 0.4, 0.6, 0.4, 0.4]  # T = 2.2 s
SLOW = [0.5, 0.5, 1.2, 0.5, 0.5]  # T = 3.2 s
# With synchronized via timing the table must not have left the workspace by via-point 3 (t = 0.6 s):
# q4(0.6) = 0.129 m < 0.175 m (reach of via-point 3 at x = 0.6 + q4, y = 0.2).
SYNC = [0.3, 0.3, 1.0, 0.3, 0.3]

CASES = {
    "robot_regen": Case(robot_only=True, drives="regenerative", via_timing="paper"),
    "redundant_regen": Case(robot_only=False, drives="regenerative", via_timing="paper"),
    "robot_nonregen": Case(robot_only=True, drives="per-drive", via_timing="paper"),
    "redundant_nonregen": Case(robot_only=False, drives="per-drive", via_timing="paper"),
}


def ideal(raw: dict) -> None:
    """No resistance and no friction anywhere: the drives turn electric power into mechanical power exactly
    (k_b = k_t numerically, 0.6 V s/rad and 0.6 N m/A, paper Table 1)."""
    for m in raw["motors"]:
        m["resistance_ohm"] = 0.0
        m["viscous_friction_Nms_per_rad"] = 0.0
        m["coulomb_friction_Nm"] = 0.0
    lu = raw["linear_unit"]
    lu["resistance_ohm"] = lu["viscous_friction_Ns_per_m"] = lu["coulomb_friction_N"] = 0.0


def vector(model: CaseModel, times, ta: float | None = None) -> np.ndarray:
    """The checked timing vector of segment times (and t_a, T/3 by default)."""
    return model.vector(Timing(tuple(times), ta))


def robot_energy(model: CaseModel, x: np.ndarray) -> np.ndarray:
    """E_robot per motor (3,) of the timing vector x."""
    return cell_energy(model, fit_motion(model, x)).per_motor


def energy(model: CaseModel, x: np.ndarray, gradient: bool = False):
    """E_robot + E_table of x, and its gradient if asked."""
    e = cell_energy(model, fit_motion(model, x, gradient=gradient))
    return e.total, e.d_total


def profiles_of(model: CaseModel, x: np.ndarray, t: np.ndarray) -> dict[str, np.ndarray]:
    """profiles() at absolute times t, from the evaluation's Drake trajectories."""
    return profiles(model, evaluate_vector(model, x), t)


def dense_energy(model: CaseModel, x: np.ndarray, per_segment: int = 20001) -> np.ndarray:
    """Per-motor energy by a dense trapezoid of the instantaneous power over every segment (breaks included)."""
    nseg = model.num_segments
    breaks = np.concatenate([[0.0], np.cumsum(x[:nseg])])
    evaluation = evaluate_vector(model, x)
    E = np.zeros(3)
    for i in range(nseg):
        t = np.linspace(breaks[i], breaks[i + 1], per_segment)
        P = profiles(model, evaluation, t)["motor_power"]  # (n, 3)
        if not model.case.regenerative:
            P = np.maximum(P, 0.0)  # each drive burns its own braking energy
        E += np.trapezoid(P, t, axis=0)
    return E


# ---- 5. energy balance ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "case, times",
    [
        (Case(robot_only=True, via_timing="paper"), FAST),
        (Case(via_timing="paper"), FAST),
        (Case(via_timing="paper"), SLOW),
        (Case(via_timing="synchronized"), SYNC),
    ],
    ids=["robot", "redundant", "redundant_slow", "redundant_sync"],
)
@pytest.mark.parametrize("rise, payload", [(0.0, 0.0), (0.1, 0.0), (0.1, 0.5)], ids=["closed", "rise", "payload"])
def test_ideal_cell_energy_is_potential_energy(write_preset, case, times, rise, payload):
    """R = 0, no friction: regenerative energy of a rest-to-rest cycle = change of potential energy."""

    def edit(raw):
        ideal(raw)
        raw["payload_kg"] = payload
        raw["task"]["via_points_m"][-1][2] = raw["task"]["via_points_m"][0][2] + rise

    cell = Cell(load_config(write_preset(edit)))
    result = evaluate(cell, case, Timing(tuple(times)))
    expected = (M3 + payload) * G * rise
    print(f"{case.label} rise {rise} payload {payload}: E = {result.energy_total_J:.12f} J, m g dz = {expected:.12f}")
    assert result.energy_table_J == pytest.approx(0.0, abs=1e-12)
    assert result.energy_total_J == pytest.approx(expected, abs=1e-6)
    # the check has teeth: the motors do exchange energy (j1 <-> j2) during the cycle
    assert np.max(np.abs(result.energy_per_motor_J[:2])) > 0.01


# ---- 6. non-regenerative >= regenerative, motor by motor ------------------------------------------


def test_non_regenerative_energy_exceeds_regenerative(cell, rng):
    for robot_only in (True, False):
        regen = Case(robot_only=robot_only, drives="regenerative", via_timing="paper")
        burn = Case(robot_only=robot_only, drives="per-drive", via_timing="paper")
        for _ in range(6):
            T = rng.uniform(0.25, 1.2, 5)
            ta = rng.uniform(0.05, 0.5) * T.sum()  # ignored by the robot alone
            a, b = evaluate(cell, regen, Timing(tuple(T), ta)), evaluate(cell, burn, Timing(tuple(T), ta))
            assert np.all(b.energy_per_motor_J >= a.energy_per_motor_J - 1e-12), (T, ta)
            assert np.any(b.energy_per_motor_J > a.energy_per_motor_J + 1e-3)  # some braking happens
            assert b.energy_table_J == a.energy_table_J


@pytest.mark.parametrize("robot_only", [True, False])
def test_non_regenerative_loss_is_per_drive_braking_energy(cell, robot_only):
    """E_nonregen - E_regen = integral of max(-P_j, 0), per motor (not of the summed power)."""
    x = vector(CaseModel.build(cell, Case(robot_only=robot_only, via_timing="paper")), FAST)
    fine_r = CaseModel.build(cell, Case(robot_only=robot_only, via_timing="paper"), nodes_per_segment=256)
    fine_n = CaseModel.build(
        cell, Case(robot_only=robot_only, drives="per-drive", via_timing="paper"), nodes_per_segment=256
    )
    diff = robot_energy(fine_n, x) - robot_energy(fine_r, x)
    nseg = 5
    breaks = np.concatenate([[0.0], np.cumsum(x[:nseg])])
    evaluation = evaluate_vector(fine_r, x)
    braking = np.zeros(3)
    for i in range(nseg):
        t = np.linspace(breaks[i], breaks[i + 1], 20001)
        P = profiles(fine_r, evaluation, t)["motor_power"]
        braking += np.trapezoid(np.maximum(-P, 0.0), t, axis=0)
    print(f"braking energy per motor: {braking}, E_nonregen - E_regen: {diff}")
    np.testing.assert_allclose(diff, braking, rtol=1e-4, atol=1e-4)


# ---- 7. convergence of the quadrature -------------------------------------------------------------

# The reported energy integrates on the smooth pieces of every segment (cut where a velocity or, without
# regeneration, a motor power changes sign), with Gauss-Legendre nodes on each piece.
KS = (2, 4, 6, 8, 12, 16)


def _convergence_params():
    return [
        pytest.param(cname, times, id=f"{tname}-{cname}")
        for tname, times in (("fast", FAST), ("slow", SLOW))
        for cname in CASES
    ]


@pytest.mark.parametrize("cname, times", _convergence_params())
def test_energy_converges_with_quadrature_nodes(cell, cname, times):
    case = CASES[cname]
    model = CaseModel.build(cell, case)
    x = vector(model, times)
    ref = robot_energy(CaseModel.build(cell, case, nodes_per_piece=64), x).sum()
    errs = {K: abs(robot_energy(CaseModel.build(cell, case, nodes_per_piece=K), x).sum() - ref) / abs(ref) for K in KS}
    default = cell.config.numerics.quadrature_nodes_per_piece
    err_default = abs(robot_energy(model, x).sum() - ref) / abs(ref)
    print(
        f"{cname} T={sum(times):.2f}: E(64) = {ref:.6f} J; rel err "
        + ", ".join(f"K={K}: {e:.1e}" for K, e in errs.items())
        + f"; default K={default}: {err_default:.1e}"
    )
    assert errs[16] < errs[2] and errs[16] <= 1e-5  # it converges
    assert err_default <= 1e-4  # the acceptance criterion at the preset's resolution


@pytest.mark.parametrize("cname", list(CASES))
@pytest.mark.parametrize("times", [FAST, SLOW], ids=["fast", "slow"])
def test_default_quadrature_equals_dense_trapezoid_of_profiles(cell, cname, times):
    """Eq. 5 at the default resolution = a dense trapezoid of profiles()['motor_power'] (20001 points a segment)."""
    model = CaseModel.build(cell, CASES[cname])
    x = vector(model, times)
    E = robot_energy(model, x)
    dense = dense_energy(model, x)
    print(f"{cname}: default quadrature {E.sum():.8f} J, dense trapezoid {dense.sum():.8f} J")
    np.testing.assert_allclose(E, dense, rtol=1e-5, atol=1e-5 * np.abs(dense).sum())


# ---- 8. exact gradient against finite differences -------------------------------------------------


@pytest.mark.parametrize(
    "case, times",
    [
        (CASES["robot_regen"], FAST),
        (CASES["redundant_regen"], FAST),
        (CASES["robot_nonregen"], FAST),
        (CASES["redundant_nonregen"], FAST),
        (CASES["robot_regen"], SLOW),
        (CASES["redundant_nonregen"], SLOW),
        (Case(via_timing="synchronized"), SYNC),
        (Case(via_timing="synchronized", drives="per-drive"), SYNC),
    ],
    ids=lambda p: p.label.replace(", ", "-") + f"-{p.via_timing}" if isinstance(p, Case) else f"T{sum(p):.1f}",
)
def test_energy_gradient_matches_finite_differences(cell, case, times):
    """The exact gradient handed to the solver (with the moving cuts at qd_j = 0) against central differences.

    The timing is made generic (not symmetric): at a symmetric timing of the symmetric task a joint can rest
    through a whole segment, where the Coulomb term sign(qd) makes E jump under any perturbation."""
    model = CaseModel.build(cell, case)
    ta = None if case.robot_only else 0.3 * sum(times)
    times = np.asarray(times) * np.array([1.0, 1.03, 0.98, 1.01, 0.97])
    x = vector(model, times, ta)
    if case.via_timing == "synchronized":  # every via-point in reach: IK succeeds, no exception
        model.plan.joint_targets(x)
    E, g = energy(model, x, gradient=True)
    assert g.shape == x.shape
    assert E == energy(model, x)[0]
    h = 1e-5
    fd = np.array([(energy(model, x + h * e)[0] - energy(model, x - h * e)[0]) / (2 * h) for e in np.eye(len(x))])
    rel = np.max(np.abs(g - fd)) / np.linalg.norm(g)
    print(f"{case.label} {case.via_timing}: E = {E:.6f}, |g - fd| / |g| = {rel:.1e}")
    np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-5 * np.linalg.norm(g))


# ---- reported peaks against a dense grid -----------------------------------------------------------


@pytest.mark.parametrize("times", [FAST, SLOW], ids=["fast", "slow"])
@pytest.mark.parametrize("cname", ["robot_regen", "redundant_nonregen"])
def test_peaks_equal_dense_grid_maxima(cell, cname, times):
    """Evaluation.peaks (the drive-limit check) = max |.| of profiles() on a dense grid, breaks included."""
    model = CaseModel.build(cell, CASES[cname])
    x = vector(model, times)
    evaluation = evaluate(cell, CASES[cname], Timing(tuple(times)))
    peaks = evaluation.peaks
    breaks = np.concatenate([[0.0], np.cumsum(times)])
    t = np.concatenate([np.linspace(breaks[i], breaks[i + 1], 20001) for i in range(5)])
    prof = profiles_of(model, x, t)
    for name, key in [
        ("motor_torque_Nm", "motor_torque"),
        ("motor_power_W", "motor_power"),
        ("speed", "qd"),
        ("acceleration", "qdd"),
        ("jerk", "qddd"),
    ]:
        dense = np.abs(prof[key]).max(axis=0)
        got = getattr(peaks, name)
        np.testing.assert_allclose(got, dense, rtol=1e-6, err_msg=name)
        # a peak over the continuum is not below a sample (measured: at most 4e-8 below, the refinement's tolerance)
        assert np.all(got >= dense * (1 - 1e-6)), name


@pytest.mark.parametrize("times", [FAST, SLOW], ids=["fast", "slow"])
@pytest.mark.parametrize("cname", ["robot_regen", "redundant_nonregen"])
def test_joint_range_equals_dense_grid_extremes(cell, cname, times):
    """Evaluation.joint_range (segment ends and velocity sign changes) = min / max of profiles()['q']."""
    model = CaseModel.build(cell, CASES[cname])
    x = vector(model, times)
    breaks = np.concatenate([[0.0], np.cumsum(times)])
    t = np.concatenate([np.linspace(breaks[i], breaks[i + 1], 20001) for i in range(5)])
    q = profiles_of(model, x, t)["q"]
    got = evaluate(cell, CASES[cname], Timing(tuple(times))).joint_range
    np.testing.assert_allclose(got, np.stack([q.min(axis=0), q.max(axis=0)]), atol=1e-9)


# ---- power sign changes that the nodes alone do not bracket -----------------------------------------

# The cell these timings came from: the literal preset with an earlier calibration's values (the links' mass
# moved out and their inertia tripled, a 0.54 ohm table winding), kept here so that the timings stay where SNOPT
# went whatever the current calibration is.
EARLIER_CALIBRATION = {
    "link_mass_distribution.com_shift_fraction": 0.3,
    "link_mass_distribution.inertia_scale": 3.0,
    "linear_unit.resistance_ohm": 0.543575,
}


def earlier_calibrated_cell() -> Cell:
    return Cell.from_yaml("paper_literal").with_changes(EARLIER_CALIBRATION)


# Timings of that cell, robot alone, non-regenerative drives, where SNOPT went:
# at END j1's power turns positive between the last node of segment 3 and the segment's end;
# at DIP j3's power dips just below zero in segment 3 (two roots next to a tangency).
END = [0.269398, 0.130013, 1.696747, 0.179758, 0.224084]
DIP = [0.32535157, 0.14792559, 2.69658435, 0.32018923, 0.50994926]


@pytest.mark.parametrize("times", [END, DIP], ids=["root-before-segment-end", "near-tangent-dip"])
def test_power_roots_next_to_segment_ends_and_tangencies(times):
    """The default quadrature equals 64 nodes a piece, and its gradient equals central differences, where
    the power changes sign between a segment's last node and its end or dips just through zero."""
    cell = earlier_calibrated_cell()
    case = Case(robot_only=True, drives="per-drive", via_timing="paper")
    model = CaseModel.build(cell, case)
    x = vector(model, times)
    exact = cell_energy(model, fit_motion(model, x, gradient=True))
    E, g = exact.per_motor, exact.d_per_motor
    ref = robot_energy(CaseModel.build(cell, case, nodes_per_piece=64), x)
    h = 1e-6
    fd = np.array([(robot_energy(model, x + h * e) - robot_energy(model, x - h * e)) / (2 * h) for e in np.eye(5)])
    print(f"E = {E.sum():.9f} J (64 nodes {ref.sum():.9f} J), |g - fd| = {np.abs(g - fd).max():.1e}")
    np.testing.assert_allclose(E, ref, rtol=1e-7)  # measured: 3e-9 and 1e-8 (1.3e-4 with the root missed)
    np.testing.assert_allclose(g, fd, atol=1e-5 * np.abs(g).max())  # measured 3e-6 (1e-2 with it missed)


def test_energy_has_no_jump_where_a_shallow_power_dip_crosses_zero():
    """At this timing (the earlier calibration, redundant cell, non-regenerative) the quill's power dips to
    -2.5e-4 W over 0.75 % of segment 3. When only dips that the parabola through the probes predicted
    were searched, this dip was cut or not as the timing moved by 1e-7 s and E jumped by 2e-6 J."""
    model = CaseModel.build(earlier_calibrated_cell(), Case(robot_only=False, drives="per-drive", via_timing="paper"))
    x = np.array([0.44778839, 0.16531778, 1.60974006, 0.5209332, 1.55622057, 1.43319765])
    d = np.append(np.array([4.0, -1, -1, -1, -1]) / np.sqrt(20), 0.0)  # T_1 up, the others down, T kept
    h = np.linspace(-2e-5, 2e-5, 81)
    E = np.array([energy(model, x + hk * d)[0] for hk in h])
    second = np.abs(E[:-2] - 2 * E[1:-1] + E[2:])  # a jump shows as a second difference of its size
    print(f"largest second difference {second.max():.1e} J at h = {h[1 + np.argmax(second)]:.1e} s")
    assert second.max() < 1e-8  # measured 6e-10 (2.0e-6 at h = -5e-7 s with the predicted dips only)


@pytest.mark.parametrize("n", [0, 1, 7, 300])
def test_a_slotted_gradients_weighted_sum_is_the_dense_ones(n):
    """samples.weighted_sum over slots (summing runs of points with the same slots first) against the plain sum of
    the dense gradient, with the points' segments in runs, out of order and repeated (distinct variables per point)."""
    rng = np.random.default_rng(n)
    num_vars, num_slots, nseg = 40, 6, 9
    per_segment = np.array([rng.choice(num_vars, num_slots, replace=False) for _ in range(nseg)]).T  # (slots, nseg)
    seg = np.repeat(rng.integers(0, nseg, size=n), rng.integers(1, 4, size=n))[:n]  # runs, then jumps back
    slots = Slots(per_segment[:, seg], num_vars)
    d, w = rng.normal(size=(num_slots, 3, n)), rng.normal(size=n)
    np.testing.assert_allclose(weighted_sum(d, w, slots), dense(d, slots) @ w, rtol=1e-12, atol=1e-12)

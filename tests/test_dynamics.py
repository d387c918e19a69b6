"""The plant's inverse dynamics against a hand-derived Lagrangian of the RRP SCARA, and the compiled
vectorised dynamics against the plant.

The hand model reads the mechanical numbers from the URDF as text (xml.etree), never from Drake:
link 1 14 kg, COM 0.225 m, Izz 0.23625; link 2 18 kg, COM 0.175 m, Izz 0.18375, L1 = 0.45;
quill 2 kg on the j3 axis at L2 = 0.35, Izz 1e-4 (paper Table 1, docs/design.md); reflected rotor
inertia n^2 J_m = 30^2 * 1e-4 = 0.09 on every robot joint; table 5.18 kg (paper Table 2).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from conftest import URDF
from pydrake.multibody.tree import MultibodyForces

from drake_cell.cell.plant import Cell

DRAKE_NS = "{http://drake.mit.edu}"
G = 9.81  # docs/design.md: gravity 9.81 m/s^2 along -z
NUM_STATES = 100


def urdf_numbers() -> dict:
    """Masses, COM offsets, Izz, joint offsets and drive numbers, read from the URDF text."""
    root = ET.parse(URDF).getroot()
    links = {}
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        xyz = [float(v) for v in inertial.find("origin").get("xyz").split()]
        links[link.get("name")] = {
            "m": float(inertial.find("mass").get("value")),
            "com": np.array(xyz),
            "izz": float(inertial.find("inertia").get("izz")),
        }
    joints = {
        j.get("name"): np.array([float(v) for v in j.find("origin").get("xyz").split()])
        for j in root.findall("joint")
        if j.get("type") != "fixed"
    }
    rotor = {}
    for tr in root.findall("transmission"):
        name = tr.find("joint").get("name")
        act = tr.find("actuator")
        n = float(act.find(DRAKE_NS + "gear_ratio").get("value"))
        jm = float(act.find(DRAKE_NS + "rotor_inertia").get("value"))
        rotor[name] = n * n * jm
    return {"links": links, "joints": joints, "rotor": rotor}


@pytest.fixture(scope="module")
def hand():
    u = urdf_numbers()
    L, J = u["links"], u["joints"]
    p = {
        "m1": L["link1"]["m"],
        "c1": L["link1"]["com"][0],
        "I1": L["link1"]["izz"],
        "m2": L["link2"]["m"],
        "c2": L["link2"]["com"][0],
        "I2": L["link2"]["izz"],
        "m3": L["link3"]["m"],
        "I3": L["link3"]["izz"],
        "L1": J["j2"][0],
        "L2": J["j3"][0],
        "Jr": np.array([u["rotor"]["j1"], u["rotor"]["j2"], u["rotor"]["j3"]]),
        "m4": L["table"]["m"],
    }
    # The numbers the brief and docs/design.md state: the URDF must hold them.
    expected = dict(m1=14.0, c1=0.225, I1=0.23625, m2=18.0, c2=0.175, I2=0.18375, m3=2.0, I3=1e-4)
    expected.update(L1=0.45, L2=0.35, m4=5.18)
    for k, v in expected.items():
        assert p[k] == pytest.approx(v, rel=1e-12), k
    np.testing.assert_allclose(p["Jr"], 0.09, rtol=1e-12)
    assert np.allclose(L["link3"]["com"], 0.0)  # quill COM on the j3 axis
    return p


def hand_mass_matrix(p: dict, q: np.ndarray) -> np.ndarray:
    """M(q) (n, 3, 3) of the RRP SCARA: two-link planar arm, quill as a point mass + Izz at the tip."""
    m1, c1, I1, m2, c2, I2, m3, I3, L1, L2 = (p[k] for k in "m1 c1 I1 m2 c2 I2 m3 I3 L1 L2".split())
    cos2 = np.cos(q[1])
    M = np.zeros((q.shape[1], 3, 3))
    M[:, 0, 0] = I1 + m1 * c1**2 + I2 + m2 * (L1**2 + c2**2 + 2 * L1 * c2 * cos2)
    M[:, 0, 0] += I3 + m3 * (L1**2 + L2**2 + 2 * L1 * L2 * cos2)
    M[:, 0, 1] = M[:, 1, 0] = I2 + m2 * (c2**2 + L1 * c2 * cos2) + I3 + m3 * (L2**2 + L1 * L2 * cos2)
    M[:, 1, 1] = I2 + m2 * c2**2 + I3 + m3 * L2**2
    M[:, 2, 2] = m3
    M += np.diag(p["Jr"])[None]  # reflected rotor inertia n^2 J_m
    return M


def hand_inverse_dynamics(p: dict, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """tau = M(q) a + C(q, v) + g(q), all (3, n); Lagrange's equations written out by hand."""
    M = hand_mass_matrix(p, q)
    beta = p["L1"] * (p["m2"] * p["c2"] + p["m3"] * p["L2"])  # dM11/dq2 = -2 beta sin q2
    s2 = np.sin(q[1])
    C = np.stack(
        [
            -beta * s2 * (2 * v[0] * v[1] + v[1] ** 2),
            beta * s2 * v[0] ** 2,
            np.zeros_like(v[0]),
        ]
    )
    g = np.stack([np.zeros_like(q[0]), np.zeros_like(q[0]), np.full_like(q[0], p["m3"] * G)])
    return np.einsum("nij,jn->in", M, a) + C + g


def random_states(rng: np.random.Generator, n: int):
    q = np.stack([rng.uniform(-np.pi, np.pi, n), rng.uniform(-np.pi, np.pi, n), rng.uniform(-0.05, 0.4, n)])
    v = rng.uniform(-4.0, 4.0, (3, n))
    a = rng.uniform(-30.0, 30.0, (3, n))
    table = np.stack([rng.uniform(-0.1, 1.0, n), rng.uniform(-2, 2, n), rng.uniform(-20, 20, n)])
    return q, v, a, table


def plant_inverse_dynamics(cell, q, v, a, table) -> np.ndarray:
    """Full generalized forces (4, n) from CalcForceElementsContribution (gravity) + CalcInverseDynamics."""
    plant = cell.plant
    context = cell.context.Clone()
    iq, it = cell.robot_q_index, cell.table_q_index
    nq = plant.num_positions()
    out = np.zeros((nq, q.shape[1]))
    for k in range(q.shape[1]):
        qf, vf, af = np.zeros(nq), np.zeros(nq), np.zeros(nq)
        qf[iq], vf[iq], af[iq] = q[:, k], v[:, k], a[:, k]
        qf[it], vf[it], af[it] = table[:, k]
        plant.SetPositions(context, qf)
        plant.SetVelocities(context, vf)
        forces = MultibodyForces(plant)
        plant.CalcForceElementsContribution(context, forces)
        out[:, k] = plant.CalcInverseDynamics(context, af, forces)
    return out


def test_urdf_is_what_the_plant_holds(cell, hand):
    """The plant's table mass and gear ratios are the URDF's (the hand model below relies on it)."""
    assert cell.table_mass_kg == pytest.approx(hand["m4"], rel=1e-12)
    np.testing.assert_array_equal(cell.gear_ratio, [30.0, 30.0, 30.0])
    np.testing.assert_allclose(cell.kinematics.link_lengths, [hand["L1"], hand["L2"]], rtol=1e-14)


def test_plant_inverse_dynamics_equals_hand_lagrangian(cell, hand, rng):
    q, v, a, table = random_states(rng, NUM_STATES)
    tau_plant = plant_inverse_dynamics(cell, q, v, a, table)
    tau_hand = hand_inverse_dynamics(hand, q, v, a)
    iq = cell.robot_q_index
    err = np.abs(tau_plant[iq] - tau_hand)
    scale = np.maximum(np.linalg.norm(tau_hand, axis=0), 1.0)
    print(f"max relative error plant vs hand Lagrangian: {np.max(err / scale):.2e}")
    assert np.all(err <= 1e-9 * scale)
    # The table translates horizontally: F4 = m a4, no gravity, no coupling with the robot.
    np.testing.assert_allclose(tau_plant[cell.table_q_index], hand["m4"] * table[2], rtol=1e-9, atol=1e-9)


def test_plant_mass_matrix_equals_hand(cell, hand, rng):
    """Same with the mass matrix alone (so that an error in M and one in C cannot cancel)."""
    q, _, _, table = random_states(rng, 20)
    context = cell.context.Clone()
    iq = cell.robot_q_index
    M_hand = hand_mass_matrix(hand, q)
    for k in range(q.shape[1]):
        qf = np.zeros(cell.plant.num_positions())
        qf[iq], qf[cell.table_q_index] = q[:, k], table[0, k]
        cell.plant.SetPositions(context, qf)
        M = cell.plant.CalcMassMatrix(context)
        np.testing.assert_allclose(M[np.ix_(iq, iq)], M_hand[k], rtol=1e-12, atol=1e-12)


def test_compiled_dynamics_equals_plant(cell, rng):
    q, v, a, table = random_states(rng, NUM_STATES)
    tau_plant = plant_inverse_dynamics(cell, q, v, a, table)[cell.robot_q_index]
    tau = cell.dynamics.tau(q, v, a)
    assert tau.shape == (3, NUM_STATES)
    scale = np.maximum(np.abs(tau_plant), 1.0)
    print(f"max relative error compiled vs plant: {np.max(np.abs(tau - tau_plant) / scale):.2e}")
    assert np.all(np.abs(tau - tau_plant) <= 1e-10 * scale)


def test_dynamics_without_the_base_symmetry_are_the_same(cfg, cell, rng):
    """The SCARA's j1 turns about gravity, so the compiled dynamics drop its angle; compiled with it
    (as for a base joint that is not vertical) they give the same torques and Jacobians."""
    assert cell.base_turns_about_gravity
    full = Cell(cfg)
    full.base_turns_about_gravity = False  # overrides the cached property
    q, v, a, _ = random_states(rng, NUM_STATES)
    np.testing.assert_allclose(full.dynamics.tau(q, v, a), cell.dynamics.tau(q, v, a), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(
        full.dynamics.tau_and_jacobians(q, v, a)[1], cell.dynamics.tau_and_jacobians(q, v, a)[1], rtol=1e-10, atol=1e-10
    )


def test_compiled_jacobians_match_finite_differences(cell, hand, rng):
    q, v, a, _ = random_states(rng, NUM_STATES)
    dyn = cell.dynamics
    J = dyn.tau_and_jacobians(q, v, a)[1]
    assert J.shape == (3, 3, 3, NUM_STATES)
    h = 1e-6
    for w in range(3):  # wrt q, v, a
        for j in range(3):
            args_p = [q.copy(), v.copy(), a.copy()]
            args_m = [q.copy(), v.copy(), a.copy()]
            args_p[w][j] += h
            args_m[w][j] -= h
            fd = (dyn.tau(*args_p) - dyn.tau(*args_m)) / (2 * h)
            np.testing.assert_allclose(J[w, :, j], fd, rtol=1e-6, atol=1e-6, err_msg=f"wrt {'qva'[w]}{j + 1}")
    # d tau / d a is the hand mass matrix (an exact, non-numerical check of the a-Jacobian).
    np.testing.assert_allclose(J[2].transpose(2, 0, 1), hand_mass_matrix(hand, q), rtol=1e-12, atol=1e-12)

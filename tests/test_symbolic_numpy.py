"""The compiled inverse dynamics and their forward-mode Jacobians (symbolic_numpy.compile_with_derivatives)
against the plant, central finite differences and the symbolic Jacobian: for the paper's SCARA and the 6-axis
IRB 120 arm (models/irb120_rail.urdf)."""

from __future__ import annotations

import time

import numpy as np
import pydrake.symbolic as sym
import pytest
from conftest import REPO
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Joint, MultibodyForces
from pydrake.symbolic import Expression, Jacobian, Variable
from pydrake.systems.framework import Context

from drake_cell import Cell
from drake_cell.numerics.symbolic_numpy import compile_expressions, compile_with_derivatives, symbolic_inverse_dynamics

NUM_STATES = 50
SIX_AXIS_JOINTS = [f"joint_{i}" for i in range(1, 7)]


def random_states(rng: np.random.Generator, nj: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions within +-pi (rad, or m for a prismatic joint: any value is a valid state), speeds, accelerations."""
    return rng.uniform(-np.pi, np.pi, (nj, n)), rng.uniform(-4.0, 4.0, (nj, n)), rng.uniform(-30.0, 30.0, (nj, n))


def plant_tau(plant: MultibodyPlant, context: Context, joints: list[Joint], q, v, a) -> np.ndarray:
    """tau (nj, n) of the joints from CalcForceElementsContribution (gravity) + CalcInverseDynamics, every other
    joint at rest at 0."""
    context = context.Clone()
    iq, iv = [j.position_start() for j in joints], [j.velocity_start() for j in joints]
    out = np.empty(q.shape)
    for k in range(q.shape[1]):
        qf, vf, af = np.zeros(plant.num_positions()), np.zeros(plant.num_velocities()), np.zeros(plant.num_velocities())
        qf[iq], vf[iv], af[iv] = q[:, k], v[:, k], a[:, k]
        plant.SetPositions(context, qf)
        plant.SetVelocities(context, vf)
        forces = MultibodyForces(plant)
        plant.CalcForceElementsContribution(context, forces)
        out[:, k] = plant.CalcInverseDynamics(context, af, forces)[iv]
    return out


def assert_tau_is_the_plants(tau: np.ndarray, expected: np.ndarray) -> None:
    """Equal to 1e-12 of each sample's largest torque."""
    scale = np.max(np.abs(expected), axis=0)
    err = np.max(np.abs(tau - expected), axis=0)
    print(f"max relative error of tau vs the plant: {np.max(err / scale):.1e}")
    assert np.all(err <= 1e-12 * scale)


def central_differences(tau, q, v, a, h: float = 1e-6) -> np.ndarray:
    """d tau / d (q, v, a) (3, nj, nj, n) by central differences of tau(q, v, a)."""
    nj, n = q.shape
    fd = np.empty((3, nj, nj, n))
    for w in range(3):
        for j in range(nj):
            plus, minus = [q.copy(), v.copy(), a.copy()], [q.copy(), v.copy(), a.copy()]
            plus[w][j] += h
            minus[w][j] -= h
            fd[w, :, j] = (tau(*plus) - tau(*minus)) / (2 * h)
    return fd


def assert_jacobians_match_differences(J: np.ndarray, fd: np.ndarray) -> None:
    scale = np.max(np.abs(J))
    print(f"max error of the Jacobians vs central differences: {np.max(np.abs(J - fd)) / scale:.1e} of their largest")
    np.testing.assert_allclose(J, fd, rtol=1e-6, atol=1e-7 * scale)


@pytest.fixture(scope="module")
def scara() -> tuple[Cell, np.ndarray, tuple]:
    cell = Cell.from_yaml("paper_literal")
    tau, qva = symbolic_inverse_dynamics(cell.plant, cell.context, cell.robot_joints, cell.base_turns_about_gravity)
    return cell, tau, qva


@pytest.fixture(scope="module")
def six_axis() -> tuple[MultibodyPlant, Context, list[Joint], np.ndarray, tuple]:
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(str(REPO / "models" / "irb120_rail.urdf"))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    joints = [plant.GetJointByName(name) for name in SIX_AXIS_JOINTS]
    tau, qva = symbolic_inverse_dynamics(plant, context, joints, first_angle_zero=True)  # joint_1 is about z
    return plant, context, joints, tau, qva


def test_scara_tau_and_jacobians(scara, rng):
    """Values to 1e-12 of the plant's; the Jacobians equal to the symbolic Jacobian's code and to differences."""
    cell, tau, qva = scara
    f, _ = compile_with_derivatives(tau, qva)
    q, v, a = random_states(rng, 3, NUM_STATES)
    values, J = f(q, v, a)
    assert values.shape == (3, NUM_STATES) and J.shape == (3, 3, 3, NUM_STATES)
    assert_tau_is_the_plants(values, plant_tau(cell.plant, cell.context, cell.robot_joints, q, v, a))
    symbolic, _ = compile_expressions(np.stack([Jacobian(tau, x) for x in qva]), qva)
    J_symbolic = symbolic(q, v, a)
    np.testing.assert_allclose(J, J_symbolic, rtol=1e-12, atol=1e-12 * np.max(np.abs(J_symbolic)))
    assert_jacobians_match_differences(J, central_differences(cell.dynamics.tau, q, v, a))
    J_again = cell.dynamics.tau_and_jacobians(q, v, a)[1]
    np.testing.assert_allclose(J_again, J, rtol=1e-12, atol=1e-12 * np.max(np.abs(J)))


def test_six_axis_tau_and_jacobians(six_axis, rng):
    """The 6-axis arm's values to 1e-12 of the plant's, its Jacobians against central differences; the compile
    time is reported (no bound on it)."""
    plant, context, joints, tau, qva = six_axis
    t0 = time.perf_counter()
    f, src = compile_with_derivatives(tau, qva)
    print(f"6-axis tau and Jacobians compiled in {time.perf_counter() - t0:.2f} s ({src.count(chr(10))} lines)")
    q, v, a = random_states(rng, 6, NUM_STATES)
    values, J = f(q, v, a)
    assert values.shape == (6, NUM_STATES) and J.shape == (3, 6, 6, NUM_STATES)
    assert_tau_is_the_plants(values, plant_tau(plant, context, joints, q, v, a))
    tau_f, _ = compile_expressions(tau, qva)
    np.testing.assert_array_equal(tau_f(q, v, a), values)  # one writer: the same code for the values
    assert_jacobians_match_differences(J, central_differences(tau_f, q, v, a))
    assert not J[0, :, 0].any()  # tau does not depend on joint_1's angle (turned about gravity)


def test_six_axis_cell_dynamics_are_the_plants(rng):
    """Cell.dynamics of the irb120_rail preset (its payload in the context), Jacobians by forward mode."""
    cell = Cell.from_yaml("irb120_rail")
    q, v, a = random_states(rng, 6, NUM_STATES)
    tau = cell.dynamics.tau(q, v, a)
    assert_tau_is_the_plants(tau, plant_tau(cell.plant, cell.context, cell.robot_joints, q, v, a))
    assert_jacobians_match_differences(
        cell.dynamics.tau_and_jacobians(q, v, a)[1], central_differences(cell.dynamics.tau, q, v, a)
    )


def test_every_kind_against_the_symbolic_jacobian(rng):
    """Each operation the writer knows, a constant and a variable as outputs, over samples of shape (4, 5); abs
    (whose symbolic derivative is a condition) against the sign."""
    x, y, z = Variable("x"), Variable("y"), Variable("z")
    exprs = np.array(
        [
            sym.sin(x) * sym.cos(y) + sym.tan(z) / (1 + x * x),
            sym.sqrt(x) + sym.exp(z) * sym.log(x),
            sym.tanh(x * y) + sym.sinh(x) * sym.cosh(z) + sym.asin(x) - sym.acos(z) + sym.atan(y),
            sym.atan2(y, x) * sym.pow(x, 3) + sym.pow(z, 2) - sym.pow(x, y),
            Expression(2.5),
            y,
        ]
    )
    groups = [[x], [y], [z]]
    f, _ = compile_with_derivatives(exprs, groups)
    x0, y0, z0 = (rng.uniform(0.1, 0.9, (1, 4, 5)) for _ in range(3))
    values, J = f(x0, y0, z0)
    assert values.shape == (6, 4, 5) and J.shape == (3, 6, 1, 4, 5)
    values_f, _ = compile_expressions(exprs, groups)
    np.testing.assert_array_equal(values, values_f(x0, y0, z0))
    symbolic, _ = compile_expressions(np.stack([Jacobian(exprs, g) for g in groups]), groups)
    np.testing.assert_allclose(J, symbolic(x0, y0, z0), rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(J[:, 4:, 0, 0, 0], [[0.0, 0.0], [0.0, 1.0], [0.0, 0.0]])  # d 2.5, d y
    f_abs, _ = compile_with_derivatives(np.array([sym.abs(y - z)]), groups)
    sign = np.sign(y0 - z0)
    np.testing.assert_array_equal(f_abs(x0, y0, z0)[1][:, 0], [0 * sign, sign, -sign])


def test_groups_of_unequal_size_are_refused():
    x, y = Variable("x"), Variable("y")
    with pytest.raises(ValueError, match="equal size"):
        compile_with_derivatives(np.array([x * y]), [[x, y], [y]])

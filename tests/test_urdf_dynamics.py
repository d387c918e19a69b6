"""A URDF's joint damping and friction are never added silently: robot.urdf_joint_damping decides, checked
against Drake's own inverse dynamics of the URDF."""

from __future__ import annotations

import re

import numpy as np
import pytest
import yaml
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces

from drake_cell import Case, Cell
from drake_cell.cell.case_model import CaseModel
from drake_cell.cell.presets import MODELS_DIR
from drake_cell.errors import PresetError

J1_DAMPING, RAIL_DAMPING = 0.5, 2.0  # N m s/rad, N s/m


def damped_cell(tmp_path, choice: str | None, friction: float = 0.0) -> Cell:
    """paper_literal with <dynamics> on j1 (damping, and ``friction``) and on the rail j4, and the preset's
    robot.urdf_joint_damping = ``choice`` (absent for None)."""
    urdf = (MODELS_DIR / "scara_cell.urdf").read_text()
    for name, damping, rub in (("j1", J1_DAMPING, friction), ("j4", RAIL_DAMPING, 0.0)):
        urdf = re.sub(
            rf'(<joint name="{name}" type="(?:revolute|prismatic)">)',
            rf'\1<dynamics damping="{damping}" friction="{rub}"/>',
            urdf,
            count=1,
        )
    path = tmp_path / "damped.urdf"
    path.write_text(urdf)
    data = yaml.safe_load((MODELS_DIR / "paper_literal.yaml").read_text())
    data["urdf"] = str(path)
    if choice is not None:
        data["robot"]["urdf_joint_damping"] = choice
    return Cell.from_dict(data)


def drake_tau(cell: Cell, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Drake's CalcInverseDynamics of the URDF as Drake parses it (its damping included), at one state."""
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(str(cell.config.urdf_path))
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -cell.config.gravity_m_per_s2])
    plant.Finalize()
    context = plant.CreateDefaultContext()
    qf, vf, af = (np.zeros(plant.num_positions()) for _ in range(3))
    qf[cell.robot_q_index], vf[cell.robot_q_index], af[cell.robot_q_index] = q, v, a
    plant.SetPositions(context, qf)
    plant.SetVelocities(context, vf)
    forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(context, forces)
    return plant.CalcInverseDynamics(context, af, forces)[cell.robot_q_index]


def test_a_urdf_with_damping_and_no_choice_is_one_line_naming_the_joints(tmp_path):
    with pytest.raises(PresetError) as info:
        damped_cell(tmp_path, None)
    message = str(info.value)
    assert "\n" not in message and message.startswith("robot.urdf_joint_damping: the URDF's <dynamics> give")
    assert "j1 (damping 0.5, friction 0)" in message and "j4 (damping 2, friction 0)" in message
    assert "'ignore'" in message and "'include'" in message


def test_a_wrong_choice_names_the_choices(tmp_path):
    with pytest.raises(PresetError, match=r"robot.urdf_joint_damping: expected one of ignore, include, got 'add'"):
        damped_cell(tmp_path, "add")


def test_ignore_leaves_the_presets_model_and_include_adds_exactly_drakes_damping(tmp_path):
    """At a state of the robot: ignored, the dynamics are the undamped URDF's; included, they are Drake's own
    inverse dynamics of the damped URDF, j1's larger by damping x speed; the rail's damping goes to the linear
    unit's viscous friction."""
    plain = Cell.from_yaml("paper_literal")
    ignored, included = damped_cell(tmp_path, "ignore"), damped_cell(tmp_path, "include")
    q, v, a = np.array([[0.3], [1.1], [0.1]]), np.array([[0.8], [-0.4], [0.2]]), np.array([[1.5], [0.7], [-2.0]])
    tau_plain = plain.dynamics.tau(q, v, a)[:, 0]
    np.testing.assert_allclose(ignored.dynamics.tau(q, v, a)[:, 0], tau_plain, rtol=1e-12, atol=1e-12)
    tau = included.dynamics.tau(q, v, a)[:, 0]
    np.testing.assert_allclose(tau, drake_tau(included, q[:, 0], v[:, 0], a[:, 0]), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(tau - tau_plain, [J1_DAMPING * 0.8, 0.0, 0.0], atol=1e-12)
    viscous = {c: CaseModel.build(c, Case(via_timing="paper")).linear_unit.viscous for c in (plain, ignored, included)}
    assert viscous[ignored] == viscous[plain] and viscous[included] == pytest.approx(viscous[plain] + RAIL_DAMPING)


def test_include_refuses_a_friction_the_plant_does_not_model(tmp_path):
    with pytest.raises(PresetError, match=r"'include' takes the URDF's damping, but j1's <dynamics friction>"):
        damped_cell(tmp_path, "include", friction=0.1)
    assert damped_cell(tmp_path, "ignore", friction=0.1).config.robot.urdf_joint_damping == "ignore"


@pytest.mark.parametrize(
    "edit, missing",
    [
        (lambda u: u.replace('<drake:rotor_inertia value="', '<rotor_inertia value="', 1), "rotor_inertia"),
        (lambda u: re.sub(r"drake:gear_ratio", "ns0:gear_ratio", u).replace("<robot ", '<robot xmlns:ns0="x" ', 1),
         "gear_ratio"),  # a namespace lost by an XML rewrite: Drake would drop the gear ratios without a word
    ],
)  # fmt: skip
def test_a_transmission_without_drakes_values_is_one_line_naming_the_joint(tmp_path, edit, missing):
    path = tmp_path / "cell.urdf"
    path.write_text(edit((MODELS_DIR / "scara_cell.urdf").read_text()))
    data = yaml.safe_load((MODELS_DIR / "paper_literal.yaml").read_text())
    data["urdf"] = str(path)
    expected = rf"^motors\[0\]\.joint: the URDF's transmission of 'j1' has no drake:{missing}"
    with pytest.raises(PresetError, match=expected):
        Cell.from_dict(data)

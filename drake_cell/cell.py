"""The cell: the URDF in a MultibodyPlant, with the preset's drives, and its dynamics compiled.

The plant (Drake's Parser on the URDF) is the one source of the mechanics: link
masses and inertias, gear ratios and rotor inertias (``drake:gear_ratio``,
``drake:rotor_inertia``; the plant adds the reflected inertia), the table's
moving mass. Its inverse dynamics (Eq. 1 without friction, gravity included) are
built once with the symbolic scalar type and compiled into vectorised numpy
functions over all time samples, with their Jacobians for exact gradients.
"""

from __future__ import annotations

import copy
import dataclasses as dc
from collections.abc import Callable, Mapping
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces_, RevoluteJoint, RotationalInertia, SpatialInertia
from pydrake.symbolic import Expression, Jacobian, MakeVectorVariable
from pydrake.systems.framework import Context

from drake_cell.config import CellConfig, config_from_dict, config_to_dict, load_config, validated, with_changes
from drake_cell.errors import DrakeCellError
from drake_cell.presets import preset_path
from drake_cell.symbolic_numpy import compile_expressions

ROBOT_JOINTS = ("j1", "j2", "j3")
PAYLOAD_BODY = "link3"  # the payload rides on the quill, at the end-effector E


@dc.dataclass(frozen=True)
class RobotDynamics:
    """Vectorised inverse dynamics of the SCARA joints, from the plant.

    ``tau(q, v, a)``: joint torques/forces (3, n) for states (3, n) each.
    ``jacobians(q, v, a)``: d tau/dq, d tau/dv, d tau/da, each (3, 3, n).
    """

    tau: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
    jacobians: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def build_plant(cfg: CellConfig) -> tuple[MultibodyPlant, Context]:
    """Parses the preset's URDF into a finalised plant; returns it with a context holding the preset."""
    plant = MultibodyPlant(time_step=0.0)
    Parser(plant).AddModels(str(cfg.urdf_path))
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -cfg.gravity_m_per_s2])
    plant.Finalize()
    context = plant.CreateDefaultContext()
    apply_preset_parameters(plant, context, cfg)
    return plant, context


def apply_preset_parameters(plant: MultibodyPlant, context: Context, cfg: CellConfig) -> None:
    """Sets the preset's changes to the URDF's mechanics in the context's parameters.

    The payload adds to the quill's mass (its COM is on the j3 axis, as the quill's). The links'
    mass distribution moves each link's COM along the link and scales its inertia about the COM.
    """
    body = plant.GetBodyByName(PAYLOAD_BODY)
    body.SetMass(context, body.default_mass() + cfg.payload_kg)
    dist = cfg.link_mass_distribution
    for joint_name, next_joint in zip(ROBOT_JOINTS[:2], ROBOT_JOINTS[1:], strict=True):
        link = plant.GetJointByName(joint_name).child_body()
        p_LJ = plant.GetJointByName(next_joint).frame_on_parent().GetFixedPoseInBodyFrame().translation()
        M = link.default_spatial_inertia()
        p_com = M.get_com()
        I_com = M.Shift(p_com).CalcRotationalInertia()
        moments, products = I_com.get_moments(), I_com.get_products()
        k = dist.inertia_scale
        I_new = RotationalInertia(*(k * moments), *(k * products))
        M_new = SpatialInertia.MakeFromCentralInertia(M.get_mass(), p_com + dist.com_shift_fraction * p_LJ, I_new)
        link.SetSpatialInertiaInBodyFrame(context, M_new)


class Cell:
    """A robotic cell: its URDF in a MultibodyPlant, the preset's drives, limits and task, and the plant's
    inverse dynamics compiled once for all samples.

    Build one with :meth:`from_yaml` (a preset file), :meth:`from_dict` (the same data in memory) or
    ``Cell(config)``; :meth:`with_changes` gives a changed copy. Every way validates the preset with the
    same one-line DrakeCellError naming the field. The config is read-only: ``cell.config`` is a copy.
    """

    def __init__(self, config: CellConfig):
        cfg = validated(config)
        self._config = cfg
        self.plant, self.context = build_plant(cfg)
        plant = self.plant
        self.robot_joints = [plant.GetJointByName(m.joint) for m in cfg.motors]
        self.table_joint = plant.GetJointByName(cfg.linear_unit.joint)
        self.robot_q_index = np.array([j.position_start() for j in self.robot_joints])
        self.table_q_index = self.table_joint.position_start()
        by_joint = {
            plant.get_joint_actuator(i).joint().name(): plant.get_joint_actuator(i)
            for i in plant.GetJointActuatorIndices()
        }
        self.gear_ratio = np.array([by_joint[j.name()].default_gear_ratio() for j in self.robot_joints])
        # The URDF's position limits of the SCARA joints, (2, 3): lower, upper (rad, rad, m).
        self.position_limits = np.array(
            [
                [j.position_lower_limits()[0] for j in self.robot_joints],
                [j.position_upper_limits()[0] for j in self.robot_joints],
            ]
        )
        if np.any(self.gear_ratio == 0):
            raise DrakeCellError("a SCARA actuator in the URDF has a zero drake:gear_ratio")
        # Link lengths from the URDF: j2 on link 1, j3 on link 2 (planar offsets).
        self.link_lengths = np.array(
            [
                np.linalg.norm(j.frame_on_parent().GetFixedPoseInBodyFrame().translation()[:2])
                for j in self.robot_joints[1:]
            ]
        )

    @classmethod
    def from_yaml(cls, path: str | Path) -> Cell:
        """The cell of a preset YAML file (its URDF is found relative to the file), or of a packaged preset
        by name: ``Cell.from_yaml("paper_literal")``."""
        return cls(load_config(preset_path(path)))

    @classmethod
    def from_dict(cls, data: dict, base_dir: str | Path = ".") -> Cell:
        """The cell of a preset given as plain data (the YAML file's content); a relative URDF is found
        from ``base_dir``."""
        return cls(config_from_dict(data, base_dir))

    def with_changes(self, changes: Mapping[str, Any] | None = None, **fields: Any) -> Cell:
        """A new cell with preset values replaced, by dotted path or keyword: ``cell.with_changes(payload_kg=1.0)``,
        ``cell.with_changes({"linear_unit.resistance_ohm": 0.78, "motors[2].peak_torque_Nm": 2.0})``."""
        return Cell(with_changes(self._config, {**(changes or {}), **fields}))

    @property
    def config(self) -> CellConfig:
        """A copy of the validated preset (changing it changes nothing here: use :meth:`with_changes`)."""
        return copy.deepcopy(self._config)

    @property
    def name(self) -> str:
        return self._config.name

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The robot's driven joints, in the preset's motor order."""
        return tuple(m.joint for m in self._config.motors)

    @property
    def num_via(self) -> int:
        return len(self._config.task.via_points_m)

    def to_dict(self) -> dict:
        """The preset as plain data, with the URDF's absolute path: ``Cell.from_dict`` rebuilds this cell."""
        return {**config_to_dict(self._config), "urdf": str(self._config.urdf_path)}

    @cached_property
    def table_mass_kg(self) -> float:
        """The moving mass of the linear unit: its diagonal entry of the plant's mass matrix."""
        M = self.plant.CalcMassMatrix(self.context)
        return float(M[self.table_q_index, self.table_q_index])

    @cached_property
    def base_turns_about_gravity(self) -> bool:
        """Whether j1 is revolute about the gravity direction (a SCARA's base joint): the robot's inverse
        dynamics are then the same at every j1 angle, the whole arm turning with gravity unchanged."""
        j1 = self.robot_joints[0]
        if not isinstance(j1, RevoluteJoint):
            return False
        R_WF = self.plant.CalcRelativeTransform(self.context, self.plant.world_frame(), j1.frame_on_parent())
        axis_W = R_WF.rotation() @ j1.revolute_axis()
        g_W = self.plant.gravity_field().gravity_vector()
        return bool(np.linalg.norm(np.cross(axis_W, g_W)) <= 1e-12 * np.linalg.norm(g_W))

    @cached_property
    def dynamics(self) -> RobotDynamics:
        """The plant's inverse dynamics of the robot joints, compiled once for all samples."""
        plant_sym = self.plant.ToSymbolic()
        context = plant_sym.CreateDefaultContext()
        context.SetTimeStateAndParametersFrom(self.context)
        n = plant_sym.num_positions()
        q, v, a = (MakeVectorVariable(3, name) for name in ("q", "v", "a"))
        idx = self.robot_q_index
        q_full, v_full, a_full = (np.full(n, Expression(0.0), dtype=object) for _ in range(3))
        q_full[idx], v_full[idx], a_full[idx] = q, v, a
        if self.base_turns_about_gravity:  # the dynamics do not depend on j1's angle: set it to 0
            q_full[idx[0]] = Expression(0.0)  # (about half the operations; checked against the plant in tests)
        plant_sym.SetPositions(context, q_full)
        plant_sym.SetVelocities(context, v_full)
        forces = MultibodyForces_[Expression](plant_sym)
        plant_sym.CalcForceElementsContribution(context, forces)  # gravity
        tau = plant_sym.CalcInverseDynamics(context, a_full, forces)[idx]
        jac = np.stack([Jacobian(tau, x) for x in (q, v, a)])  # (3 wrt, 3 tau, 3 var)
        tau_f, _ = compile_expressions(tau, [q, v, a])
        jac_f, _ = compile_expressions(jac, [q, v, a])
        return RobotDynamics(tau_f, jac_f)

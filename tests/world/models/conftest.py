"""Built-in robots set up like the bundled demos, with a can on a pedestal between the pads."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pytest

from mj_manipulator.arms.franka import (
    add_franka_ee_site,
    add_franka_finger_exclude,
    add_franka_gravcomp,
    add_franka_pad_friction,
    create_franka_arm,
    fix_franka_grip_force,
)
from mj_manipulator.arms.iiwa14 import add_iiwa14_gravcomp, create_iiwa14_arm
from mj_manipulator.arms.ur5e import add_ur5e_gravcomp, create_ur5e_arm
from mj_manipulator.collision.grasp_manager import GraspManager
from mj_manipulator.grippers.base import stiffen_finger_contacts
from mj_manipulator.grippers.franka import FRANKA_FINGER_LENGTH, FrankaGripper
from mj_manipulator.grippers.robotiq import (
    ROBOTIQ_2F85_FINGER_LENGTH,
    RobotiqGripper,
    fix_robotiq_grip_force,
)
from mj_manipulator.model.arm import Arm
from mj_manipulator.world.environment import Environment
from mj_manipulator.world.models import (
    BUILTIN_2F85_TRAJECTORY,
    BUILTIN_2F85_TRAJECTORY_JOINTS,
    attach_builtin_2f85,
    builtin_scene_spec,
)

#: The catalog can: radius, half-height (m).
CAN_RADIUS, CAN_HALF_HEIGHT = 0.033, 0.0615
#: Wrist-down home of the iiwa with a gripper (the tests' usual pose).
IIWA_GRASP_HOME = np.array([0.0, 0.6, 0.0, -1.4, 0.0, 1.1, 0.0])
#: Wrist-down pose of the UR5e with a gripper.
UR5E_GRASP_HOME = np.array([-1.5708, -1.9, 1.9, -1.5708, -1.5708, 0.0])
GRIPPER_PREFIX = "gripper/"


@dataclass
class BuiltinRobot:
    """One built-in arm in its environment, homed, with its gripper (if any)."""

    env: Environment
    arm: Arm
    grasp_manager: GraspManager
    finger_length: float

    def place_can(self) -> None:
        """Stand the can on its pedestal between the open pads."""
        place_can_between_pads(self)

    def move_to(self, q: np.ndarray) -> None:
        """Teleport the arm to ``q`` (servo targets too, velocities zeroed)."""
        move_to(self, q)

    def wrist_down(self, drop: float) -> np.ndarray:
        """The wrist-down configuration ``drop`` m below the current EE pose."""
        return wrist_down_configuration(self.arm, drop)


def _add_can(spec: mujoco.MjSpec, mass: float) -> None:
    can = spec.worldbody.add_body(name="can", pos=[2.0, 0.0, 0.4])
    can.add_freejoint(name="can_free")
    can.add_geom(
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[CAN_RADIUS, CAN_HALF_HEIGHT, 0.0],
        mass=mass,
        friction=[1.5, 0.05, 0.001],
    )
    pedestal = spec.worldbody.add_body(name="pedestal", pos=[2.0, 0.0, 0.0])
    pedestal.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.05, 0.05, 0.1])


def place_can_between_pads(robot: BuiltinRobot) -> None:
    """Stand the can on its pedestal with its top 2 cm above the pad centres."""
    env, arm = robot.env, robot.arm
    model, data = env.model, env.data
    T = arm.get_ee_pose()
    centre = T[:3, 3] + T[:3, 2] * (robot.finger_length + CAN_HALF_HEIGHT - 0.02)
    bottom = centre[2] - CAN_HALF_HEIGHT
    model.body_pos[model.body("pedestal").id] = [centre[0], centre[1], bottom - 0.1005]
    adr = model.jnt_qposadr[model.joint("can_free").id]
    data.qpos[adr : adr + 3] = centre
    data.qpos[adr + 3 : adr + 7] = [1.0, 0.0, 0.0, 0.0]
    mujoco.mj_forward(model, data)


def wrist_down_configuration(arm: Arm, drop: float) -> np.ndarray:
    """IK of the current EE pose turned to point straight down and moved ``drop`` m lower."""
    q = arm.get_joint_positions()
    T = arm.forward_kinematics(q)
    x = T[:3, 0] - T[2, 0] * np.array([0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    z = np.array([0.0, 0.0, -1.0])
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[2, 3] -= drop
    solutions = arm.inverse_kinematics(T, q)
    if not solutions:
        raise RuntimeError(f"no wrist-down IK solution {drop} m below the home pose")
    return solutions[0]


def move_to(robot: BuiltinRobot, q: np.ndarray) -> None:
    """Teleport the arm to ``q`` with matching servo targets and zero velocities."""
    env = robot.env
    robot.arm.set_joint_positions(q)
    env.data.ctrl[robot.arm.actuator_ids] = q
    env.data.qvel[:] = 0.0
    mujoco.mj_forward(env.model, env.data)


def _home(env: Environment, arm: Arm, q: np.ndarray) -> None:
    arm.config.home = np.array(q, dtype=float)
    arm.set_joint_positions(arm.config.home)
    env.data.ctrl[arm.actuator_ids] = arm.config.home
    if arm.gripper is not None:
        arm.gripper.set_kinematic_position(0.0)
    mujoco.mj_forward(env.model, env.data)


def build_franka(can_mass: float = 0.2) -> BuiltinRobot:
    """The built-in Panda set up like ``demos/franka_setup.py``, at its home keyframe."""
    spec = builtin_scene_spec("franka_emika_panda")
    add_franka_ee_site(spec)
    add_franka_gravcomp(spec)
    add_franka_finger_exclude(spec)
    add_franka_pad_friction(spec)
    stiffen_finger_contacts(spec, ["left_finger", "right_finger"])
    spec.option.timestep = 0.001
    _add_can(spec, can_mass)
    env = Environment(spec)
    fix_franka_grip_force(env.model)
    gm = GraspManager(env.model, env.data)
    gripper = FrankaGripper(env.model, env.data, arm_name="franka")
    arm = create_franka_arm(env, gripper=gripper, grasp_manager=gm)
    key = env.model.key("home")
    _home(env, arm, key.qpos[:7])
    return BuiltinRobot(env, arm, gm, FRANKA_FINGER_LENGTH)


def build_with_gripper(arm_name: str, can_mass: float = 0.2) -> BuiltinRobot:
    """The built-in iiwa 14 or UR5e with the built-in 2F-85 attached, like the iiwa demo."""
    folder = {"iiwa14": "kuka_iiwa_14", "ur5e": "universal_robots_ur5e"}[arm_name]
    spec = builtin_scene_spec(folder)
    site = attach_builtin_2f85(spec, "attachment_site", prefix=GRIPPER_PREFIX)
    (add_iiwa14_gravcomp if arm_name == "iiwa14" else add_ur5e_gravcomp)(spec)
    _add_can(spec, can_mass)
    env = Environment(spec)
    fix_robotiq_grip_force(env.model, prefix=GRIPPER_PREFIX)
    gm = GraspManager(env.model, env.data)
    gripper = RobotiqGripper(
        env.model,
        env.data,
        prefix=GRIPPER_PREFIX,
        arm_name=arm_name,
        trajectory=BUILTIN_2F85_TRAJECTORY,
        trajectory_joints=BUILTIN_2F85_TRAJECTORY_JOINTS,
    )
    factory = create_iiwa14_arm if arm_name == "iiwa14" else create_ur5e_arm
    arm = factory(env, ee_site=site, gripper=gripper, grasp_manager=gm)
    _home(env, arm, IIWA_GRASP_HOME if arm_name == "iiwa14" else UR5E_GRASP_HOME)
    return BuiltinRobot(env, arm, gm, ROBOTIQ_2F85_FINGER_LENGTH)


@pytest.fixture
def builtin_robot():
    """Factory: ``builtin_robot("franka" | "iiwa14" | "ur5e", can_mass=...)``."""

    def make(name: str, **kw) -> BuiltinRobot:
        return build_franka(**kw) if name == "franka" else build_with_gripper(name, **kw)

    return make

"""Universal Robots UR5e with a Robotiq 2F-85 attached, in front of a worktop.

The same steps as ``iiwa14_setup.py`` on a 6-DOF arm with closed-form IK: arm and gripper
come from one source (the MuJoCo Menagerie UR5e and 2F-85, or the built-in UR5e and
2F-85-class gripper; ``model=``), the gripper is attached at the flange with ``MjSpec.attach``
and its palm-frame grasp site becomes the EE site.
"""

from __future__ import annotations

import logging
from typing import Any

import mujoco
import numpy as np

from mj_manipulator.arms.ur5e import add_ur5e_gravcomp, create_ur5e_arm
from mj_manipulator.collision.grasp_manager import GraspManager
from mj_manipulator.demos.setup_common import (
    WORKTOP_GEOM,
    TabletopRobot,
    add_worktop_table,
    scenario_pools,
)
from mj_manipulator.grippers.robotiq import (
    RobotiqGripper,
    attach_robotiq_2f85,
    fix_robotiq_grip_force,
)
from mj_manipulator.world.environment import Environment
from mj_manipulator.world.model_source import model_spec, resolve_model_source

logger = logging.getLogger(__name__)

#: Worktop surface centre in the robot base frame (m) and its size (x away, y across).
UR5E_WORKTOP_CENTRE = (0.50, 0.0, 0.10)
UR5E_WORKTOP_SIZE = (0.40, 0.60)
#: Tabletop home: the Menagerie ``home`` keyframe, gripper pointing down over the worktop.
UR5E_TABLETOP_HOME = np.array([-1.5708, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])
#: Prefix under which the gripper is attached.
GRIPPER_PREFIX = "gripper/"
#: Model folders of the arm and the gripper (Menagerie and built-in names).
UR5E_MODELS = ("universal_robots_ur5e", "robotiq_2f85")


class UR5eRobot(TabletopRobot):
    """The bundled UR5e: one arm named ``"ur5e"`` with a RobotiqGripper."""


def build_ur5e_robot(
    scenario: Any = None, *, seed: int | None = None, model: str = "auto"
) -> UR5eRobot:
    """Build the UR5e + 2F-85 tabletop robot; pools are sized for ``scenario``.

    ``model`` is ``"auto"`` (the Menagerie when available, else built-in), ``"menagerie"``
    or ``"builtin"``.
    """
    # 1. Load the model (arm and gripper from the same source), attach the gripper at the
    #    flange and compensate gravity on the arm.
    source = resolve_model_source(UR5E_MODELS, model)
    spec = model_spec(UR5E_MODELS[0], source)
    ee_site = attach_robotiq_2f85(spec, "attachment_site", prefix=GRIPPER_PREFIX, model=source)
    add_ur5e_gravcomp(spec)

    # 2. Add a worktop surface so the scenario system knows where to scatter objects.
    add_worktop_table(spec, UR5E_WORKTOP_CENTRE, UR5E_WORKTOP_SIZE)

    # 3. Build the environment with pre-allocated pools; make the grip force constant.
    env = Environment.from_spec(spec, objects=scenario_pools(scenario))
    fix_robotiq_grip_force(env.model, prefix=GRIPPER_PREFIX)

    # 4. Construct the gripper, grasp manager and arm.
    grasp_manager = GraspManager(env.model, env.data)
    gripper = RobotiqGripper(env.model, env.data, prefix=GRIPPER_PREFIX, arm_name="ur5e")
    arm = create_ur5e_arm(env, ee_site=ee_site, gripper=gripper, grasp_manager=grasp_manager)
    arm.config.home = UR5E_TABLETOP_HOME.copy()

    # 5. Home the robot: arm at its home pose with matching servo targets, gripper open.
    arm.set_joint_positions(arm.config.home)
    env.data.ctrl[arm.actuator_ids] = arm.config.home
    gripper.set_kinematic_position(0.0)
    mujoco.mj_forward(env.model, env.data)

    # 6. Wrap it in a RobotBase subclass and apply the scene.
    robot = UR5eRobot(
        env, {"ur5e": arm}, grasp_manager=grasp_manager, seed=seed, worktop_geom=WORKTOP_GEOM
    )
    if scenario is not None:
        robot.reset(scenario, seed=seed)
    return robot

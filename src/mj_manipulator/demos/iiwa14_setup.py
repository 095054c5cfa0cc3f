"""KUKA LBR iiwa 14 with a Robotiq 2F-85 attached: the template for a bare arm.

The same six steps as ``franka_setup.py``, plus attaching a gripper from another model with
``MjSpec.attach`` (``grippers.robotiq.attach_robotiq_2f85`` does it and copies the gripper's
contact options, which ``attach`` does not merge). Arm and gripper come from one source:
the MuJoCo Menagerie or the built-in models (``model=``), chosen once for both.
"""

from __future__ import annotations

import logging
from typing import Any

import mujoco
import numpy as np

from mj_manipulator.arms.iiwa14 import add_iiwa14_gravcomp, create_iiwa14_arm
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
IIWA14_WORKTOP_CENTRE = (0.55, 0.0, 0.10)
IIWA14_WORKTOP_SIZE = (0.40, 0.60)
#: Tabletop home: elbow up, gripper pointing down over the worktop.
IIWA14_TABLETOP_HOME = np.array([0.0, 0.45, 0.0, -1.55, 0.0, 1.15, 0.0])
#: Prefix under which the gripper is attached.
GRIPPER_PREFIX = "gripper/"
#: Model folders of the arm and the gripper (Menagerie and built-in names).
IIWA14_MODELS = ("kuka_iiwa_14", "robotiq_2f85")


class Iiwa14Robot(TabletopRobot):
    """The bundled iiwa 14: one arm named ``"iiwa14"`` with a RobotiqGripper."""


def build_iiwa14_robot(
    scenario: Any = None, *, seed: int | None = None, model: str = "auto"
) -> Iiwa14Robot:
    """Build the iiwa 14 + 2F-85 tabletop robot; pools are sized for ``scenario``.

    ``model`` is ``"auto"`` (the Menagerie when available, else built-in), ``"menagerie"``
    or ``"builtin"``.
    """
    # 1. Load the model (arm and gripper from the same source) and inject gravity compensation.
    source = resolve_model_source(IIWA14_MODELS, model)
    spec = model_spec(IIWA14_MODELS[0], source)

    # 1b. Attach the gripper at the flange site; its palm-frame grasp site becomes the EE site.
    ee_site = attach_robotiq_2f85(spec, "attachment_site", prefix=GRIPPER_PREFIX, model=source)
    add_iiwa14_gravcomp(spec)

    # 2. Add a worktop surface so the scenario system knows where to scatter objects.
    add_worktop_table(spec, IIWA14_WORKTOP_CENTRE, IIWA14_WORKTOP_SIZE)

    # 3. Build the environment with pre-allocated pools; make the grip force constant.
    env = Environment.from_spec(spec, objects=scenario_pools(scenario))
    fix_robotiq_grip_force(env.model, prefix=GRIPPER_PREFIX)

    # 4. Construct the gripper, grasp manager and arm.
    grasp_manager = GraspManager(env.model, env.data)
    gripper = RobotiqGripper(env.model, env.data, prefix=GRIPPER_PREFIX, arm_name="iiwa14")
    arm = create_iiwa14_arm(env, ee_site=ee_site, gripper=gripper, grasp_manager=grasp_manager)
    arm.config.home = IIWA14_TABLETOP_HOME.copy()

    # 5. Home the robot: arm at its home pose with matching servo targets, gripper open.
    arm.set_joint_positions(arm.config.home)
    env.data.ctrl[arm.actuator_ids] = arm.config.home
    gripper.set_kinematic_position(0.0)
    mujoco.mj_forward(env.model, env.data)

    # 6. Wrap it in a RobotBase subclass and apply the scene.
    robot = Iiwa14Robot(
        env, {"iiwa14": arm}, grasp_manager=grasp_manager, seed=seed, worktop_geom=WORKTOP_GEOM
    )
    if scenario is not None:
        robot.reset(scenario, seed=seed)
    return robot

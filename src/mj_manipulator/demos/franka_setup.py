"""Franka Emika Panda with its own hand, in front of a worktop: the template for your own arm.

Six steps, each commented below. Copy this file into your own package to bring a new arm:
swap the Franka factory, gripper and home pose for yours and keep everything else. The model
comes from the MuJoCo Menagerie or is the built-in one (``model=``, see
:mod:`mj_manipulator.world.model_source`); every later step is the same for both.
"""

from __future__ import annotations

import logging
from typing import Any

import mujoco
import numpy as np

from mj_manipulator.arms.franka import (
    FRANKA_HOME,
    add_franka_ee_site,
    add_franka_finger_exclude,
    add_franka_gravcomp,
    add_franka_pad_friction,
    create_franka_arm,
    fix_franka_grip_force,
    set_franka_wrist_damping,
)
from mj_manipulator.collision.grasp_manager import GraspManager
from mj_manipulator.demos.setup_common import (
    WORKTOP_GEOM,
    TabletopRobot,
    add_worktop_table,
    scenario_pools,
)
from mj_manipulator.grippers.base import stiffen_finger_contacts
from mj_manipulator.grippers.franka import FrankaGripper
from mj_manipulator.world.environment import Environment
from mj_manipulator.world.model_source import model_spec

logger = logging.getLogger(__name__)

#: Worktop surface centre in the robot base frame (m) and its size (x away, y across).
FRANKA_WORKTOP_CENTRE = (0.5, 0.0, 0.10)
FRANKA_WORKTOP_SIZE = (0.40, 0.60)
#: Physics timestep of the bundled Franka (s): the Menagerie's 2 ms, with the wrist servo
#: damping of ``arms.franka.FRANKA_WRIST_SERVO_KD``.
FRANKA_TIMESTEP = 0.002


class FrankaRobot(TabletopRobot):
    """The bundled Franka: one arm named ``"franka"`` with a FrankaGripper."""


#: Model folder of the bundled Franka (Menagerie and built-in name).
FRANKA_MODEL = "franka_emika_panda"


def build_franka_robot(
    scenario: Any = None, *, seed: int | None = None, model: str = "auto"
) -> FrankaRobot:
    """Build the Franka tabletop robot; pools are sized for ``scenario`` (name, path or spec).

    ``model`` is ``"auto"`` (the Menagerie when available, else built-in), ``"menagerie"``
    or ``"builtin"``.
    """
    # 1. Load the model: the scene, grasp site at the palm, gravity compensation on the
    #    arm so the position servos do not fight gravity, and the hand's contact fixes.
    spec = model_spec(FRANKA_MODEL, model)
    add_franka_ee_site(spec)
    add_franka_gravcomp(spec)
    add_franka_finger_exclude(spec)
    add_franka_pad_friction(spec)
    stiffen_finger_contacts(spec, ["left_finger", "right_finger"])
    # 500 Hz physics. With the Menagerie's wrist damping (kd = 200, 12 Nm force limit) the
    # wrist servos go unstable whenever a fast start saturates them: kd * h / inertia = 3.75
    # > 2 once the force is clamped and the damping turns explicit; kd = 100 keeps it at 1.87.
    set_franka_wrist_damping(spec)
    spec.option.timestep = FRANKA_TIMESTEP

    # 2. Add a worktop surface so the scenario system knows where to scatter objects.
    add_worktop_table(spec, FRANKA_WORKTOP_CENTRE, FRANKA_WORKTOP_SIZE)

    # 3. Build the environment with pre-allocated pools of the scenario's objects.
    env = Environment.from_spec(spec, objects=scenario_pools(scenario))
    fix_franka_grip_force(env.model)

    # 4. Construct the gripper, grasp manager and arm.
    grasp_manager = GraspManager(env.model, env.data)
    gripper = FrankaGripper(env.model, env.data, arm_name="franka")
    arm = create_franka_arm(env, gripper=gripper, grasp_manager=grasp_manager)
    arm.config.home = np.array(FRANKA_HOME, dtype=float)

    # 5. Home the robot: arm at its home pose with matching servo targets, gripper open.
    arm.set_joint_positions(arm.config.home)
    env.data.ctrl[arm.actuator_ids] = arm.config.home
    gripper.set_kinematic_position(0.0)
    mujoco.mj_forward(env.model, env.data)

    # 6. Wrap it in a RobotBase subclass and apply the scene.
    robot = FrankaRobot(
        env, {"franka": arm}, grasp_manager=grasp_manager, seed=seed, worktop_geom=WORKTOP_GEOM
    )
    if scenario is not None:
        robot.reset(scenario, seed=seed)
    return robot

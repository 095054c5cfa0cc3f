"""KUKA LBR iiwa 14 with a Robotiq 2F-85 attached: the template for a bare arm.

The same six steps as ``franka_setup.py``, plus attaching a gripper from another model with
``MjSpec.attach`` (``grippers.robotiq.attach_robotiq_2f85`` does it and copies the gripper's
contact options, which ``attach`` does not merge). The steps are
:func:`build_attached_gripper_robot`, which the UR5e setup shares: an arm brings only its
:class:`AttachedGripperArm`. Arm and gripper come from one source: the MuJoCo Menagerie or the
built-in models (``model=``), chosen once for both.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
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


@dataclass(frozen=True)
class AttachedGripperArm:
    """What one bare arm brings to :func:`build_attached_gripper_robot` (the rest is shared)."""

    name: str  # the arm's name in ``robot.arms``
    models: tuple[str, str]  # model folders of the arm and the gripper
    add_gravcomp: Callable[[mujoco.MjSpec], Any]
    create_arm: Callable[..., Any]  # (env, ee_site=, gripper=, grasp_manager=) -> Arm
    worktop_centre: tuple[float, float, float]
    worktop_size: tuple[float, float]
    home: np.ndarray
    robot_class: type[TabletopRobot]


IIWA14 = AttachedGripperArm(
    "iiwa14", IIWA14_MODELS, add_iiwa14_gravcomp, create_iiwa14_arm,
    IIWA14_WORKTOP_CENTRE, IIWA14_WORKTOP_SIZE, IIWA14_TABLETOP_HOME, Iiwa14Robot,
)  # fmt: skip


def build_iiwa14_robot(
    scenario: Any = None, *, seed: int | None = None, model: str = "auto"
) -> Iiwa14Robot:
    """Build the iiwa 14 + 2F-85 tabletop robot; pools are sized for ``scenario``.

    ``model`` is ``"auto"`` (the Menagerie when available, else built-in), ``"menagerie"``
    or ``"builtin"``.
    """
    return build_attached_gripper_robot(IIWA14, scenario, seed=seed, model=model)


def build_attached_gripper_robot(
    arm_setup: AttachedGripperArm,
    scenario: Any = None,
    *,
    seed: int | None = None,
    model: str = "auto",
) -> Any:
    """Build a bare arm with a 2F-85 at its flange site in front of a worktop (six steps)."""
    # 1. Load the model (arm and gripper from the same source) and inject gravity compensation.
    source = resolve_model_source(arm_setup.models, model)
    spec = model_spec(arm_setup.models[0], source)

    # 1b. Attach the gripper at the flange site; its palm-frame grasp site becomes the EE site.
    ee_site = attach_robotiq_2f85(spec, "attachment_site", prefix=GRIPPER_PREFIX, model=source)
    arm_setup.add_gravcomp(spec)

    # 2. Add a worktop surface so the scenario system knows where to scatter objects.
    add_worktop_table(spec, arm_setup.worktop_centre, arm_setup.worktop_size)

    # 3. Build the environment with pre-allocated pools; make the grip force constant.
    env = Environment.from_spec(spec, objects=scenario_pools(scenario))
    fix_robotiq_grip_force(env.model, prefix=GRIPPER_PREFIX)

    # 4. Construct the gripper, grasp manager and arm.
    grasp_manager = GraspManager(env.model, env.data)
    gripper = RobotiqGripper(env.model, env.data, prefix=GRIPPER_PREFIX, arm_name=arm_setup.name)
    arm = arm_setup.create_arm(env, ee_site=ee_site, gripper=gripper, grasp_manager=grasp_manager)
    arm.config.home = np.array(arm_setup.home, dtype=float)

    # 5. Home the robot: arm at its home pose with matching servo targets, gripper open.
    arm.set_joint_positions(arm.config.home)
    env.data.ctrl[arm.actuator_ids] = arm.config.home
    gripper.set_kinematic_position(0.0)
    mujoco.mj_forward(env.model, env.data)

    # 6. Wrap it in a RobotBase subclass and apply the scene.
    robot = arm_setup.robot_class(
        env,
        {arm_setup.name: arm},
        grasp_manager=grasp_manager,
        seed=seed,
        worktop_geom=WORKTOP_GEOM,
    )
    if scenario is not None:
        robot.reset(scenario, seed=seed)
    return robot

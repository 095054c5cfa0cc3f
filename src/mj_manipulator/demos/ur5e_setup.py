"""Universal Robots UR5e with a Robotiq 2F-85 attached, in front of a worktop.

The steps of ``iiwa14_setup.py`` (its :func:`build_attached_gripper_robot`) on a 6-DOF arm
with closed-form IK: arm and gripper come from one source (the MuJoCo Menagerie UR5e and 2F-85,
or the built-in UR5e and 2F-85-class gripper; ``model=``), the gripper is attached at the flange
with ``MjSpec.attach`` and its palm-frame grasp site becomes the EE site.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mj_manipulator.arms.ur5e import add_ur5e_gravcomp, create_ur5e_arm
from mj_manipulator.demos.iiwa14_setup import (
    GRIPPER_PREFIX,
    AttachedGripperArm,
    build_attached_gripper_robot,
)
from mj_manipulator.demos.setup_common import TabletopRobot

__all__ = ["GRIPPER_PREFIX", "UR5E", "UR5eRobot", "build_ur5e_robot"]

#: Worktop surface centre in the robot base frame (m) and its size (x away, y across).
UR5E_WORKTOP_CENTRE = (0.50, 0.0, 0.10)
UR5E_WORKTOP_SIZE = (0.40, 0.60)
#: Tabletop home: the Menagerie ``home`` keyframe, gripper pointing down over the worktop.
UR5E_TABLETOP_HOME = np.array([-1.5708, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])
#: Model folders of the arm and the gripper (Menagerie and built-in names).
UR5E_MODELS = ("universal_robots_ur5e", "robotiq_2f85")


class UR5eRobot(TabletopRobot):
    """The bundled UR5e: one arm named ``"ur5e"`` with a RobotiqGripper."""


UR5E = AttachedGripperArm(
    "ur5e", UR5E_MODELS, add_ur5e_gravcomp, create_ur5e_arm,
    UR5E_WORKTOP_CENTRE, UR5E_WORKTOP_SIZE, UR5E_TABLETOP_HOME, UR5eRobot,
)  # fmt: skip


def build_ur5e_robot(
    scenario: Any = None, *, seed: int | None = None, model: str = "auto"
) -> UR5eRobot:
    """Build the UR5e + 2F-85 tabletop robot; pools are sized for ``scenario``.

    ``model`` is ``"auto"`` (the Menagerie when available, else built-in), ``"menagerie"``
    or ``"builtin"``.
    """
    return build_attached_gripper_robot(UR5E, scenario, seed=seed, model=model)

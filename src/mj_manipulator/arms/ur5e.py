"""Universal Robots UR5e (Menagerie ``universal_robots_ur5e``): 6-DOF, analytic IK.

The Menagerie base body is yawed 90° about z; IK works in that base frame, so poses
are plain world poses. The default EE site is the Menagerie ``attachment_site`` (tool
flange, z out of the flange).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from mj_manipulator.arms.factory import ArmDescription, arm_factory
from mj_manipulator.core.mujoco_model import add_subtree_gravcomp

if TYPE_CHECKING:  # pragma: no cover
    pass

UR5E_JOINT_NAMES = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
UR5E_ACTUATOR_NAMES = ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3")
#: Menagerie ``home`` keyframe.
UR5E_HOME = np.array([-1.5708, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])
#: UR5e datasheet: every joint 180 °/s; halved.
UR5E_VELOCITY_LIMITS = np.full(6, math.pi) * 0.5
#: UR publishes no joint acceleration limits. Assumed 2π rad/s² per joint (full speed in
#: 0.5 s, a typical teach-pendant setting), halved like the velocities.
UR5E_ACCELERATION_LIMITS = np.full(6, 2.0 * math.pi) * 0.5
UR5E_EE_SITE = "attachment_site"
UR5E_BASE_BODY = "base"

UR5E = ArmDescription(
    name="ur5e",
    joint_names=UR5E_JOINT_NAMES,
    actuator_names=UR5E_ACTUATOR_NAMES,
    velocity_limits=UR5E_VELOCITY_LIMITS,
    acceleration_limits=UR5E_ACCELERATION_LIMITS,
    home=UR5E_HOME,
    default_ee_site=UR5E_EE_SITE,
)


def add_ur5e_gravcomp(spec: mujoco.MjSpec, prefix: str = "") -> int:
    """Enable gravity compensation on the UR5e subtree; returns the number of bodies."""
    return add_subtree_gravcomp(spec, prefix + UR5E_BASE_BODY)


create_ur5e_arm = arm_factory(
    UR5E,
    "create_ur5e_arm",
    'UR5e Arm with analytic EAIK IK ("auto"/"eaik"), numerical IK, or none.',
)

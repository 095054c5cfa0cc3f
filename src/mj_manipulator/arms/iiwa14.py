"""KUKA LBR iiwa 14 R820 (Menagerie ``kuka_iiwa_14``): 7-DOF, analytic IK, bare flange.

The Menagerie model ends in ``attachment_site`` on ``link7`` (the flange, z outwards);
:func:`add_iiwa14_ee_site` adds a ``grasp_site`` further along the flange z for a tool.
EAIK locks joint 5 (index 4): with 16 lock values it solved 99.9 % of random in-limit
poses in our measurement (joint 3: 99.75 %, joint 1: 96 %, joint 7: 96.9 %); locking the
elbow (joint 4) does not work.
"""

from __future__ import annotations

import mujoco
import numpy as np

from mj_manipulator.arms.factory import ArmDescription, arm_factory
from mj_manipulator.core.mujoco_model import add_subtree_gravcomp, spec_body
from mj_manipulator.core.validation import number

IIWA14_JOINT_NAMES = tuple(f"joint{i}" for i in range(1, 8))
IIWA14_ACTUATOR_NAMES = tuple(f"actuator{i}" for i in range(1, 8))
#: Menagerie ``home`` keyframe.
IIWA14_HOME = np.array([0.0, 0.785398, 0.0, -1.5708, 0.0, 0.0, 0.0])
#: LBR iiwa 14 R820 datasheet axis speeds 85/85/100/75/130/135/135 °/s; halved.
IIWA14_VELOCITY_LIMITS = np.radians([85.0, 85.0, 100.0, 75.0, 130.0, 135.0, 135.0]) * 0.5
#: KUKA publishes no joint accelerations. Estimated as reaching full datasheet speed in
#: 0.25 s (4x the velocity figures, rad/s²), then halved.
IIWA14_ACCELERATION_LIMITS = np.radians([85.0, 85.0, 100.0, 75.0, 130.0, 135.0, 135.0]) * 4.0 * 0.5
IIWA14_FLANGE_SITE = "attachment_site"
IIWA14_EE_SITE = "grasp_site"
IIWA14_TIP_BODY = "link7"
IIWA14_BASE_BODY = "base"
#: Flange position on link7 (z of the Menagerie ``attachment_site``), metres.
IIWA14_FLANGE_Z = 0.045
IIWA14_LOCKED_JOINT = 4

IIWA14 = ArmDescription(
    name="iiwa14",
    joint_names=IIWA14_JOINT_NAMES,
    actuator_names=IIWA14_ACTUATOR_NAMES,
    velocity_limits=IIWA14_VELOCITY_LIMITS,
    acceleration_limits=IIWA14_ACCELERATION_LIMITS,
    home=IIWA14_HOME,
    default_ee_site=IIWA14_FLANGE_SITE,
    locked_joint_index=IIWA14_LOCKED_JOINT,
)


def add_iiwa14_ee_site(
    spec: mujoco.MjSpec,
    site_name: str = IIWA14_EE_SITE,
    offset: float = 0.0,
    prefix: str = "",
) -> mujoco.MjsSite:
    """Add a site on ``link7`` at ``offset`` metres along the flange z beyond the flange."""
    offset = number(offset, "offset")
    if spec.site(prefix + site_name) is not None:
        raise ValueError(f"the spec already has a site named {prefix + site_name!r}")
    return spec_body(spec, prefix + IIWA14_TIP_BODY).add_site(
        name=prefix + site_name, pos=[0.0, 0.0, IIWA14_FLANGE_Z + offset], quat=[1, 0, 0, 0]
    )


def add_iiwa14_gravcomp(spec: mujoco.MjSpec, prefix: str = "") -> int:
    """Enable gravity compensation on the iiwa subtree; returns the number of bodies."""
    return add_subtree_gravcomp(spec, prefix + IIWA14_BASE_BODY)


create_iiwa14_arm = arm_factory(
    IIWA14,
    "create_iiwa14_arm",
    'iiwa 14 Arm; the EE defaults to the flange site (pass ``ee_site="grasp_site"``).',
)

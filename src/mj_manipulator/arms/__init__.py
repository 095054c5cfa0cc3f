"""Arms: the per-robot factories and the inverse-kinematics solvers they inject.

``create_ur5e_arm``, ``create_franka_arm`` and ``create_iiwa14_arm`` (and the Gen3 / xArm 7
factories) build a generic ``Arm`` from a robot description: joint names, limits, home, EE
site. ``MuJoCoEAIKSolver`` extracts the joint axes from the MuJoCo model and solves IK in
closed form (6-DOF directly, 7-DOF by locking and sweeping one joint);
``NumericalIKSolver`` covers arms whose kinematics do not decompose.
"""

from mj_manipulator.arms.eaik_solver import (
    KinematicsNotDecomposableError,
    MuJoCoEAIKSolver,
    find_locked_joint_index,
)
from mj_manipulator.arms.factory import ArmDescription, build_arm, make_ik_solver
from mj_manipulator.arms.franka import (
    FRANKA_ACCELERATION_LIMITS,
    FRANKA_ACTUATOR_NAMES,
    FRANKA_CTRL_CLOSED,
    FRANKA_CTRL_OPEN,
    FRANKA_EE_SITE,
    FRANKA_HOME,
    FRANKA_JOINT_NAMES,
    FRANKA_LOCKED_JOINT,
    FRANKA_VELOCITY_LIMITS,
    add_franka_ee_site,
    add_franka_finger_exclude,
    add_franka_gravcomp,
    add_franka_pad_friction,
    create_franka_arm,
    fix_franka_grip_force,
)
from mj_manipulator.arms.gen3 import (
    GEN3_ACCELERATION_LIMITS,
    GEN3_ACTUATOR_NAMES,
    GEN3_EE_SITE,
    GEN3_HOME,
    GEN3_JOINT_NAMES,
    GEN3_VELOCITY_LIMITS,
    create_gen3_arm,
)
from mj_manipulator.arms.iiwa14 import (
    IIWA14_ACCELERATION_LIMITS,
    IIWA14_ACTUATOR_NAMES,
    IIWA14_EE_SITE,
    IIWA14_FLANGE_SITE,
    IIWA14_HOME,
    IIWA14_JOINT_NAMES,
    IIWA14_LOCKED_JOINT,
    IIWA14_VELOCITY_LIMITS,
    add_iiwa14_ee_site,
    add_iiwa14_gravcomp,
    create_iiwa14_arm,
)
from mj_manipulator.arms.numerical_ik import NumericalIKSolver
from mj_manipulator.arms.poe import PoEChain
from mj_manipulator.arms.ur5e import (
    UR5E_ACCELERATION_LIMITS,
    UR5E_ACTUATOR_NAMES,
    UR5E_EE_SITE,
    UR5E_HOME,
    UR5E_JOINT_NAMES,
    UR5E_VELOCITY_LIMITS,
    add_ur5e_gravcomp,
    create_ur5e_arm,
)
from mj_manipulator.arms.xarm7 import (
    XARM7_ACCELERATION_LIMITS,
    XARM7_ACTUATOR_NAMES,
    XARM7_EE_SITE,
    XARM7_HOME,
    XARM7_JOINT_NAMES,
    XARM7_LOCKED_JOINT,
    XARM7_VELOCITY_LIMITS,
    create_xarm7_arm,
)

__all__ = [
    "FRANKA_ACCELERATION_LIMITS",
    "FRANKA_ACTUATOR_NAMES",
    "FRANKA_CTRL_CLOSED",
    "FRANKA_CTRL_OPEN",
    "FRANKA_EE_SITE",
    "FRANKA_HOME",
    "FRANKA_JOINT_NAMES",
    "FRANKA_LOCKED_JOINT",
    "FRANKA_VELOCITY_LIMITS",
    "GEN3_ACCELERATION_LIMITS",
    "GEN3_ACTUATOR_NAMES",
    "GEN3_EE_SITE",
    "GEN3_HOME",
    "GEN3_JOINT_NAMES",
    "GEN3_VELOCITY_LIMITS",
    "IIWA14_ACCELERATION_LIMITS",
    "IIWA14_ACTUATOR_NAMES",
    "IIWA14_EE_SITE",
    "IIWA14_FLANGE_SITE",
    "IIWA14_HOME",
    "IIWA14_JOINT_NAMES",
    "IIWA14_LOCKED_JOINT",
    "IIWA14_VELOCITY_LIMITS",
    "UR5E_ACCELERATION_LIMITS",
    "UR5E_ACTUATOR_NAMES",
    "UR5E_EE_SITE",
    "UR5E_HOME",
    "UR5E_JOINT_NAMES",
    "UR5E_VELOCITY_LIMITS",
    "XARM7_ACCELERATION_LIMITS",
    "XARM7_ACTUATOR_NAMES",
    "XARM7_EE_SITE",
    "XARM7_HOME",
    "XARM7_JOINT_NAMES",
    "XARM7_LOCKED_JOINT",
    "XARM7_VELOCITY_LIMITS",
    "ArmDescription",
    "KinematicsNotDecomposableError",
    "MuJoCoEAIKSolver",
    "NumericalIKSolver",
    "PoEChain",
    "add_franka_ee_site",
    "add_franka_finger_exclude",
    "add_franka_gravcomp",
    "add_franka_pad_friction",
    "add_iiwa14_ee_site",
    "add_iiwa14_gravcomp",
    "add_ur5e_gravcomp",
    "build_arm",
    "create_franka_arm",
    "create_gen3_arm",
    "create_iiwa14_arm",
    "create_ur5e_arm",
    "create_xarm7_arm",
    "find_locked_joint_index",
    "fix_franka_grip_force",
    "make_ik_solver",
]

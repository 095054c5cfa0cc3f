"""Grippers: parallel-jaw gripper runtimes and each gripper's measured constants.

``ParallelGripper`` reads finger positions, contacts and speed from MuJoCo and commands
the actuator (physics) or replays a recorded linkage table (kinematic mode);
``FrankaGripper`` and ``RobotiqGripper`` configure it for the Franka hand and the Robotiq
2F-85 / 2F-140. The per-gripper modules hold the geometry constants the TSR hand templates
use and the model fixes (constant grip force, finger excludes, pad friction).
"""

from mj_manipulator.grippers.base import GripperContacts, ParallelGripper, stiffen_finger_contacts
from mj_manipulator.grippers.franka import FrankaGripper
from mj_manipulator.grippers.robotiq import (
    RobotiqGripper,
    add_robotiq_finger_exclude,
    add_robotiq_pad_friction,
    attach_robotiq_2f85,
    fix_robotiq_grip_force,
)

__all__ = [
    "FrankaGripper",
    "GripperContacts",
    "ParallelGripper",
    "RobotiqGripper",
    "add_robotiq_finger_exclude",
    "add_robotiq_pad_friction",
    "attach_robotiq_2f85",
    "fix_robotiq_grip_force",
    "stiffen_finger_contacts",
]

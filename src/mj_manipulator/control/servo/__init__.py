"""Closed-loop Cartesian primitives run through an execution context, one control period a step.

* :func:`servo_to_pose` drives the end effector (EE) to a pose, closing the loop on the
  measured pose and holding both a linear and an angular speed cap.
* :func:`ft_guarded_move` moves along a twist until the wrist wrench crosses
  :class:`ForceThresholds` (contact found) or a distance is covered.
* :func:`safe_retract` backs away along a twist and stops early, keeping what it gained,
  when the next step would collide or the arm runs into its limits.

Every primitive computes joint commands with the
:class:`~mj_manipulator.control.cartesian.CartesianController` QP from a commanded reference
configuration, sends them with ``ctx.step_cartesian`` (so they work in kinematic and physics
simulation and on hardware alike) and returns an :class:`Outcome` that says how it ended.
While running, a primitive owns the arm at ``OwnerLevel.TRAJECTORY``: teleoperation or a
gripper action preempts it (``SAFETY_ABORT``), an E-stop ends it (``ESTOP``).

- :mod:`.types`: speed profiles and ramps, force thresholds, outcome types;
- :mod:`.loop`: the shared servo loop and :class:`CollisionGate`;
- :mod:`.pose`: :func:`servo_to_pose`;
- :mod:`.line`: straight-line moves, :func:`ft_guarded_move` and :func:`safe_retract`.
"""

from mj_manipulator.control.servo.line import ft_guarded_move, safe_retract
from mj_manipulator.control.servo.loop import CollisionGate, arm_name_in
from mj_manipulator.control.servo.pose import servo_to_pose
from mj_manipulator.control.servo.types import (
    ForceThresholds,
    Outcome,
    OutcomeKind,
    SpeedProfile,
    SpeedRamp,
    WrenchUnavailableError,
)

__all__ = [
    "CollisionGate",
    "ForceThresholds",
    "Outcome",
    "OutcomeKind",
    "SpeedProfile",
    "SpeedRamp",
    "WrenchUnavailableError",
    "arm_name_in",
    "ft_guarded_move",
    "safe_retract",
    "servo_to_pose",
]

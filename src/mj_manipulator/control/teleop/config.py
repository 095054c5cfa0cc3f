"""Teleop configuration and states: speed caps and timing, safety modes, step results."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

from mj_manipulator.control.cartesian import CartesianControllerConfig, CollisionAvoidance


class SafetyMode(enum.Enum):
    """What teleop does with a command that leads into a collision."""

    ALLOW = "allow"  # move there and report TRACKING_COLLISION (simulation, debugging)
    REJECT = "reject"  # never enter a colliding configuration (real robots)


class TeleopState(enum.IntEnum):
    """Result of one teleop step; the integer values are the codes stored in recordings."""

    IDLE = 0  # inactive, or no live command
    TRACKING = 1  # following the command (or holding a reached pose target)
    TRACKING_COLLISION = 2  # ALLOW: moved into a collision; REJECT: held before one
    UNREACHABLE = 3  # no IK solution for the pose, or the twist cannot be followed


@dataclass
class TeleopConfig:
    """Limits and timing of :class:`TeleopController`."""

    #: Cartesian speed caps of the EE point (m/s) and of the hand's rotation (rad/s).
    linear_speed: float = 0.10
    angular_speed: float = 1.0
    #: Fraction of the caps kept in reserve for servo overshoot: a physics (or real) arm
    #: tracking a ramped twist briefly runs a few percent faster than commanded.
    speed_margin: float = 0.03
    #: Ramp-up and braking rates of the commanded Cartesian speed (m/s², rad/s²) and the
    #: jerk with which the ramp's acceleration fades in and out (m/s³, rad/s³).
    linear_accel: float = 0.5
    angular_accel: float = 5.0
    linear_jerk: float = 5.0
    angular_jerk: float = 50.0
    #: Seconds without a new twist after which twist control stops.
    twist_timeout: float = 0.2
    safety_mode: SafetyMode = SafetyMode.ALLOW
    #: Largest joint gap (rad) the command may run ahead of the measured arm (anti wind-up).
    max_tracking_error: float = 0.05
    #: Upper bound (s) on the period one step integrates when a background loop runs.
    max_step_dt: float = 0.1
    #: A twist whose achieved fraction falls below this reports UNREACHABLE.
    unreachable_fraction: float = 0.05
    #: A pose target counts as reached inside this joint distance (rad).
    goal_tolerance: float = 1e-6
    #: Tuning of the Cartesian QP used for twist input.
    cartesian: CartesianControllerConfig = field(default_factory=CartesianControllerConfig)
    #: Clearance constraints on every step (twist and pose input): the hand slides along
    #: obstacles instead of entering them. None turns them off.
    collision_avoidance: CollisionAvoidance | None = field(default_factory=CollisionAvoidance)

    def __post_init__(self) -> None:
        for name in (
            "linear_speed",
            "angular_speed",
            "linear_accel",
            "angular_accel",
            "linear_jerk",
            "angular_jerk",
            "twist_timeout",
            "max_tracking_error",
            "max_step_dt",
            "goal_tolerance",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not (math.isfinite(float(value)) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        if not 0.0 <= self.speed_margin < 0.5:
            raise ValueError(f"speed_margin must be in [0, 0.5), got {self.speed_margin!r}")
        if not 0.0 <= self.unreachable_fraction < 1.0:
            raise ValueError(
                f"unreachable_fraction must be in [0, 1), got {self.unreachable_fraction!r}"
            )
        if self.collision_avoidance is not None and not isinstance(
            self.collision_avoidance, CollisionAvoidance
        ):
            raise TypeError("collision_avoidance must be a CollisionAvoidance or None")
        if not isinstance(self.safety_mode, SafetyMode):
            raise TypeError(f"safety_mode must be a SafetyMode, got {self.safety_mode!r}")

"""Configuration and result types of the Cartesian controller, and the conventions it shares.

The twist frames (:data:`FRAMES`) and the count of control periods in a duration
(:func:`steps_within`) are used by the servo primitives and teleop as well.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mj_manipulator.control.cartesian_qp import (
    SOLVER_NAMES,
    OsqpSettings,
    ProjectedGradientSettings,
)
from mj_manipulator.core import validation as check

#: Frames a twist can be expressed in: world axes, or the end-effector's own axes.
FRAMES = ("world", "hand")

LIMIT_JOINT = "joint_limit"
LIMIT_VELOCITY = "velocity"

#: A callback ``apply(q, qd)`` that sends one control period's command to the robot.
Executor = Callable[[np.ndarray, np.ndarray], Any]


#: Shortest and longest control period (s) a Cartesian step accepts.
MIN_DT, MAX_DT = 1e-6, 1.0

#: Most control steps one Cartesian motion may take.
MAX_MOTION_STEPS = 1_000_000


def control_period(dt: Any) -> float:
    """``dt`` as a float in [MIN_DT, MAX_DT] seconds, or an error naming ``dt``."""
    dt = check.positive(dt, "dt")
    if not MIN_DT <= dt <= MAX_DT:
        raise ValueError(f"dt must be in [{MIN_DT}, {MAX_DT}] s, got {dt}")
    return dt


def steps_within(duration: float, dt: float, name: str = "duration") -> int:
    """Number of whole control periods that fit in ``duration`` (at least one).

    More than ``MAX_MOTION_STEPS`` is a ValueError naming ``name`` and ``dt`` (bounded work).
    """
    ratio = duration / dt
    if ratio > MAX_MOTION_STEPS:
        raise ValueError(
            f"{name} {duration:g} s at dt {dt:g} s would be {ratio:.3g} control steps, more "
            f"than {MAX_MOTION_STEPS}; use a longer dt or a shorter {name}"
        )
    return max(1, math.floor(ratio + 1e-9))


@dataclass
class CartesianControllerConfig:
    """Tuning of :class:`CartesianController`; the defaults suit 125-1000 Hz loops."""

    #: λ of the damping term λ||qd||² (m²/rad²: weighted twists are m/s, qd is rad/s).
    damping: float = 1e-4
    #: Metres that count as much as one radian when weighing rotation against translation.
    length_scale: float = 0.1
    #: Fraction of the arm's velocity limits the controller may use, in (0, 1].
    velocity_scale: float = 1.0
    #: Fraction of the arm's acceleration limits assumed when braking before a limit.
    acceleration_scale: float = 1.0
    #: Radians kept free at both ends of every limited joint's range.
    position_margin: float = 0.0
    #: Cap speeds near a position limit so the joint could still stop in time.
    brake_at_limits: bool = True
    #: Largest joint motion per step in radians (None: only the velocity limits apply).
    max_joint_step: float | None = None
    #: QP solver: "boxqp" (MuJoCo projected Newton), "osqp" or "pgd" (projected gradient).
    solver: str = "boxqp"
    osqp: OsqpSettings = field(default_factory=OsqpSettings)
    pgd: ProjectedGradientSettings = field(default_factory=ProjectedGradientSettings)
    #: Proportional gain (1/s) of move_to's pose servo; capped at 1/dt.
    servo_gain: float = 10.0
    #: No progress: move() advanced less than this fraction of the commanded step, or
    #: move_to()'s step had an achieved_fraction below it.
    stall_fraction: float = 0.01
    #: Consecutive no-progress steps after which move() and move_to() give up.
    stall_steps: int = 25

    def __post_init__(self) -> None:
        checks = (
            ("damping", self.damping, self.damping > 0),
            ("length_scale", self.length_scale, self.length_scale > 0),
            ("velocity_scale", self.velocity_scale, 0 < self.velocity_scale <= 1),
            ("acceleration_scale", self.acceleration_scale, 0 < self.acceleration_scale <= 1),
            ("position_margin", self.position_margin, self.position_margin >= 0),
            ("servo_gain", self.servo_gain, self.servo_gain > 0),
            ("stall_fraction", self.stall_fraction, 0 <= self.stall_fraction < 1),
            ("stall_steps", self.stall_steps, self.stall_steps >= 1),
        )
        for name, value, ok in checks:
            if not (ok and math.isfinite(value)):
                raise ValueError(f"{name} has an invalid value {value!r}")
        if self.max_joint_step is not None and not (
            math.isfinite(self.max_joint_step) and self.max_joint_step > 0
        ):
            raise ValueError(f"max_joint_step must be > 0 or None, got {self.max_joint_step!r}")
        if self.solver not in SOLVER_NAMES:
            raise ValueError(f"solver must be one of {SOLVER_NAMES}, got {self.solver!r}")


class CartesianTermination(enum.StrEnum):
    """Why a multi-step Cartesian motion ended."""

    DISTANCE_REACHED = "distance_reached"
    CONVERGED = "converged"
    STOP_CONDITION = "stop_condition"
    DURATION_EXCEEDED = "duration_exceeded"
    NO_PROGRESS = "no_progress"


@dataclass(slots=True)
class CartesianStepResult:
    """Outcome of one control step; twists are in the frame the command was given in."""

    qd: np.ndarray
    q_next: np.ndarray
    twist_achieved: np.ndarray
    twist_error: np.ndarray
    achieved_fraction: float
    limiting_factor: str | None
    status: str


@dataclass
class CartesianMoveResult:
    """Outcome of move / move_to / move_until_contact (truthy when it succeeded)."""

    termination: CartesianTermination
    success: bool
    #: move: progress along the twist (m, or rad for a pure rotation); move_to: EE path (m).
    distance: float
    steps: int
    #: Commanded time, steps * dt (s).
    duration: float
    #: Last commanded joint configuration.
    q_final: np.ndarray
    #: move_to only: remaining position (m) and rotation (rad) error of the commanded pose.
    position_error: float | None = None
    rotation_error: float | None = None
    last_step: CartesianStepResult | None = None

    def __bool__(self) -> bool:
        return self.success

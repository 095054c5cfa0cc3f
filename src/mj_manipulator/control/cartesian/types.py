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
LIMIT_COLLISION = "collision"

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


def _clearance_osqp() -> OsqpSettings:
    return OsqpSettings(eps_abs=1e-6, eps_rel=1e-6, max_iter=400)


@dataclass(frozen=True)
class CollisionAvoidance:
    """Clearance constraints of the Cartesian QP: a velocity damper on each near geom pair.

    Every pair closer than ``margin`` (of the collision checker's clearance pairs) gets
    the row ``ḋ >= -gain (d - d_safe) / dt``: a step may close at most ``gain`` of the gap
    above ``d_safe``; inside ``d_safe`` the pair must not get closer and is pushed back
    out (at most at ``escape_speed``) as far as the other limits allow. See
    ``docs/cartesian-control.md``.
    """

    #: Pairs closer than this (m) get a constraint row; beyond it they are ignored. It must
    #: exceed d_safe plus the farthest any point moves in one step (3 cm: 3 m/s at 125 Hz).
    margin: float = 0.03
    #: Clearance (m) the damper keeps between the two surfaces of a pair.
    d_safe: float = 0.005
    #: Fraction of the gap above d_safe one control period may close, in (0, 1].
    gain: float = 0.2
    #: Fastest push-out (m/s) of a pair found inside d_safe (e.g. a grasped object resting
    #: on the table, or after a disturbance), so recovering clearance is gentle.
    escape_speed: float = 0.01
    #: Most constraint rows per step (the closest pairs win).
    max_pairs: int = 8
    #: Leave out the gripper's and held objects' pairs with the environment (for guarded
    #: approaches that are meant to touch); the arm links still keep their clearance.
    hand_contact: bool = False
    #: Cost per m/s of a row's slack (a push-out that the other limits do not allow).
    slack_penalty: float = 10.0
    #: OSQP options of the constrained solve.
    osqp: OsqpSettings = field(default_factory=_clearance_osqp)

    def __post_init__(self) -> None:
        for name in ("margin", "d_safe", "gain", "escape_speed", "slack_penalty"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise TypeError(f"{name} must be a number, got {type(value).__name__}")
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value!r}")
        if not self.margin > 0:
            raise ValueError(f"margin must be > 0 (m), got {self.margin!r}")
        if not 0 <= self.d_safe < self.margin:
            raise ValueError(f"d_safe must be in [0, margin), got {self.d_safe!r}")
        if not 0 < self.gain <= 1:
            raise ValueError(f"gain must be in (0, 1], got {self.gain!r}")
        if not self.escape_speed >= 0:
            raise ValueError(f"escape_speed must be >= 0 (m/s), got {self.escape_speed!r}")
        if not self.slack_penalty > 0:
            raise ValueError(f"slack_penalty must be > 0, got {self.slack_penalty!r}")
        if isinstance(self.max_pairs, bool) or not isinstance(self.max_pairs, int):
            raise TypeError(f"max_pairs must be an int, got {type(self.max_pairs).__name__}")
        if self.max_pairs < 1:
            raise ValueError(f"max_pairs must be >= 1, got {self.max_pairs}")
        if not isinstance(self.osqp, OsqpSettings):
            raise TypeError(f"osqp must be OsqpSettings, got {type(self.osqp).__name__}")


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
    #: Clearance constraints used when a call does not say (None: off).
    collision_avoidance: CollisionAvoidance | None = None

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
        if self.collision_avoidance is not None and not isinstance(
            self.collision_avoidance, CollisionAvoidance
        ):
            raise TypeError("collision_avoidance must be a CollisionAvoidance or None")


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

"""Types of the servo primitives: speed profiles and ramps, force thresholds, outcomes."""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mj_manipulator.core import validation as check


class WrenchUnavailableError(RuntimeError):
    """A force-guarded primitive was asked to run without any wrench reading."""


@dataclass
class SpeedProfile:
    """Cartesian speed caps (m/s, rad/s) and the ramp to reach them (m/s², rad/s² and jerk)."""

    linear: float = 0.05
    angular: float = 0.5
    linear_accel: float = 0.5
    angular_accel: float = 5.0
    linear_jerk: float = 10.0
    angular_jerk: float = 100.0

    def __post_init__(self) -> None:
        for name in (
            "linear",
            "angular",
            "linear_accel",
            "angular_accel",
            "linear_jerk",
            "angular_jerk",
        ):
            setattr(self, name, check.positive(getattr(self, name), name))


class SpeedRamp:
    """Jerk-limited ramp of one commanded speed magnitude.

    The speed rises with at most ``accel`` and the acceleration itself fades in and out at
    ``jerk``, so it reaches the cap with zero acceleration: a servoed (physics or real) arm
    that lags during the ramp then catches up without overshooting the cap. Slowing down
    is never limited here (callers brake toward targets themselves).
    """

    def __init__(self, accel: float, jerk: float) -> None:
        self.accel = check.positive(accel, "accel")
        self.jerk = check.positive(jerk, "jerk")
        self.speed = 0.0
        self._acc = 0.0

    def reset(self) -> None:
        """Back to standstill."""
        self.speed = 0.0
        self._acc = 0.0

    def limit(self, cap: float, dt: float) -> float:
        """Largest speed allowed this step on the way to ``cap``."""
        gap = max(cap - self.speed, 0.0)
        acc = min(self._acc + self.jerk * dt, self.accel, math.sqrt(2.0 * self.jerk * gap))
        return min(cap, self.speed + acc * dt)

    def update(self, speed: float, dt: float) -> None:
        """Record the speed actually commanded this step."""
        self._acc = min(max((speed - self.speed) / dt, 0.0), self.accel)
        self.speed = speed


def _axis_limits(values: Sequence[float | None] | None, name: str) -> np.ndarray | None:
    if values is None:
        return None
    if isinstance(values, (str, bytes)) or len(values) != 3:
        raise ValueError(f"{name} must hold 3 limits (x, y, z; None = unbounded), got {values!r}")
    out = np.array([np.inf if v is None else float(v) for v in values])
    if np.any(np.isnan(out)) or np.any(out <= 0):
        raise ValueError(f"{name} limits must be > 0 or None, got {values!r}")
    return out


@dataclass
class ForceThresholds:
    """Limits on the wrist wrench [f; τ]: magnitudes and optional per-axis bounds.

    Forces are in newtons, torques in newton-metres, in the sensor frame, measured relative
    to the reading when the motion started (the tool's weight is tared away). A limit counts
    as crossed after ``samples`` consecutive readings beyond it (debounces sensor noise).
    """

    force: float | None = 10.0
    torque: float | None = None
    force_axes: tuple[float | None, float | None, float | None] | None = None
    torque_axes: tuple[float | None, float | None, float | None] | None = None
    samples: int = 1

    def __post_init__(self) -> None:
        for name in ("force", "torque"):
            value = getattr(self, name)
            if value is not None:
                setattr(self, name, check.positive(value, name))
        self._force_axes = _axis_limits(self.force_axes, "force_axes")
        self._torque_axes = _axis_limits(self.torque_axes, "torque_axes")
        if isinstance(self.samples, bool) or not isinstance(self.samples, int) or self.samples < 1:
            raise ValueError(f"samples must be an int >= 1, got {self.samples!r}")
        if all(v is None for v in (self.force, self.torque, self._force_axes, self._torque_axes)):
            raise ValueError("ForceThresholds needs at least one limit (force, torque or axes)")

    def violation(self, wrench) -> str | None:
        """A message naming the first limit ``wrench`` [fx, fy, fz, tx, ty, tz] exceeds, or None."""
        w = np.asarray(wrench, dtype=float).reshape(6)
        f, t = w[:3], w[3:]
        if self.force is not None and np.linalg.norm(f) > self.force:
            return f"force {np.linalg.norm(f):.2f} N > {self.force:.2f} N"
        if self.torque is not None and np.linalg.norm(t) > self.torque:
            return f"torque {np.linalg.norm(t):.3f} N·m > {self.torque:.3f} N·m"
        for limits, values, label, unit in (
            (self._force_axes, f, "f", "N"),
            (self._torque_axes, t, "t", "N·m"),
        ):
            if limits is None:
                continue
            over = np.flatnonzero(np.abs(values) > limits)
            if over.size:
                i = int(over[0])
                return f"{label}{'xyz'[i]} {values[i]:.2f} {unit} beyond ±{limits[i]:.2f} {unit}"
        return None


class OutcomeKind(enum.StrEnum):
    """How a servo primitive ended."""

    SUCCESS = "success"
    TIMEOUT = "timeout"
    COLLISION = "collision"  # the next step would have entered a collision; held before it
    NO_PROGRESS = "no_progress"  # joint limits, a singularity, or the arm is blocked
    CONTACT = "contact"  # the wrench crossed the thresholds while contact was the goal
    FORCE_LIMIT = "force_limit"  # the wrench crossed the thresholds while it was not
    NO_CONTACT = "no_contact"  # the full distance was covered without finding contact
    SAFETY_ABORT = "safety_abort"  # the arm was owned or taken by another controller
    UNREACHABLE = "unreachable"  # the target pose has no IK solution inside the limits
    ESTOP = "estop"


@dataclass
class Outcome:
    """Result of a servo primitive (truthy when it succeeded).

    ``position_error`` / ``rotation_error`` are between the measured EE pose at the end and
    the motion's goal pose (servo target, or the end of the requested line). ``distance``
    is the measured EE path length for :func:`servo_to_pose` and the measured progress
    along the motion direction for line moves. ``duration`` is commanded time (s).
    """

    kind: OutcomeKind
    success: bool
    message: str
    position_error: float
    rotation_error: float
    distance: float
    duration: float
    steps: int
    q_final: np.ndarray | None = None
    wrench: np.ndarray | None = None

    def __bool__(self) -> bool:
        return self.success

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
"""

from __future__ import annotations

import enum
import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mj_manipulator.control.cartesian import CartesianController, CartesianStepResult
from mj_manipulator.core import validation as check
from mj_manipulator.core.transforms import rotation_from_vector, rotation_log, validate_pose
from mj_manipulator.execution.ownership import OwnerLevel

logger = logging.getLogger(__name__)

#: Proportional gain (1/s) that pulls the commanded pose back onto a straight line.
_LINE_GAIN = 10.0
#: Steps in a row with too little progress before NO_PROGRESS: below 1 % of the commanded
#: twist for the QP (servo_to_pose), below 10 % of the commanded step along a line.
_STALL_STEPS = 25
_STALL_FRACTION = 0.01
_LINE_STALL_FRACTION = 0.1
#: Largest joint lag (rad) of the measured arm behind its command before it counts as blocked.
_MAX_LAG = 0.15
#: Control periods a line move may wait at its end for the measured arm to catch up.
_SETTLE_STEPS = 40
#: Allowance (m) for the penetration of an escape step to grow through rounding.
_ESCAPE_SLACK = 1e-9


class WrenchUnavailableError(RuntimeError):
    """A force-guarded primitive was asked to run without any wrench reading."""


# ---------------------------------------------------------------------------- configuration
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


# ---------------------------------------------------------------------------- helpers
def arm_name_in(ctx: Any, arm: Any) -> str:
    """The name under which ``ctx`` commands ``arm``; ValueError when it does not."""
    arms = getattr(ctx, "arms", None)
    if isinstance(arms, dict):
        for key, candidate in arms.items():
            if candidate is arm:
                return key
        if getattr(arm, "name", None) in arms:
            return arm.name
        raise ValueError(f"arm {getattr(arm, 'name', arm)!r} is not one of ctx.arms {list(arms)}")
    return arm.name


class CollisionGate:
    """Decides which commanded configurations may be entered, using a collision checker.

    A collision-free configuration is always admitted. A colliding one is admitted only
    while the arm is already in collision and the step does not push deeper (the worst
    disallowed penetration must not grow), so an arm that starts in contact can back out
    but never dig in, and an arm that is free never enters a collision.
    """

    def __init__(self, checker: Any) -> None:
        if not callable(getattr(checker, "is_valid", None)):
            raise TypeError("checker must have an is_valid(q) method (e.g. a CollisionChecker)")
        self.checker = checker
        self._depth: float | None = None

    def penetration(self, q: np.ndarray) -> float:
        """Deepest disallowed penetration (m) at ``q``; 0 when free, inf when unknown."""
        if self.checker.is_valid(q):
            return 0.0
        contacts = getattr(self.checker, "get_contacts", None)
        if contacts is None:
            return math.inf
        bad = contacts(q, include_allowed=False)
        return max((c.penetration for c in bad), default=0.0)

    def reset(self, q: np.ndarray) -> bool:
        """Start from ``q``; returns True when ``q`` itself is collision-free."""
        free = bool(self.checker.is_valid(q))
        self._depth = None if free else self.penetration(q)
        return free

    def admits(self, q: np.ndarray) -> bool:
        """True when the arm may move to ``q`` (updates the escape state when it may)."""
        if self.checker.is_valid(q):
            self._depth = None
            return True
        if self._depth is None or math.isinf(self._depth):
            return False
        depth = self.penetration(q)
        if depth <= self._depth + _ESCAPE_SLACK:
            self._depth = min(self._depth, depth)
            return True
        return False


def _resolve_wrench_fn(arm: Any, wrench_fn: Callable[[], Any] | None, who: str) -> Callable:
    """A callable returning the wrench, checked once; WrenchUnavailableError if there is none."""
    fn = wrench_fn if wrench_fn is not None else getattr(arm, "get_ft_wrench", None)
    if fn is None or not callable(fn):
        raise WrenchUnavailableError(f"{who} needs a wrench source: pass wrench_fn=")
    try:
        w = np.asarray(fn(), dtype=float).reshape(6)
    except RuntimeError as exc:
        raise WrenchUnavailableError(
            f"{who} needs a wrench source, and none is available: {exc}. Use a physics "
            "SimContext with an arm whose ArmConfig names ft_force_sensor/ft_torque_sensor, "
            "a HardwareContext whose driver reads a wrench, or pass wrench_fn=."
        ) from exc
    if not np.all(np.isfinite(w)):
        raise WrenchUnavailableError(f"{who}: the wrench source returned {w}")
    return fn


class _ServoLoop:
    """Shared machinery: ownership, commanded reference, speed shaping, gated stepping."""

    def __init__(
        self,
        arm: Any,
        ctx: Any,
        speed: SpeedProfile,
        *,
        controller: CartesianController | None,
        checker: Any | None,
        thresholds: ForceThresholds | None = None,
        wrench_fn: Callable[[], Any] | None = None,
        expect_contact: bool = False,
        who: str = "this primitive",
    ) -> None:
        if not isinstance(speed, SpeedProfile):
            raise TypeError(f"speed must be a SpeedProfile, got {type(speed).__name__}")
        if thresholds is not None and not isinstance(thresholds, ForceThresholds):
            raise TypeError(f"thresholds must be ForceThresholds, got {type(thresholds).__name__}")
        self.arm, self.ctx, self.speed = arm, ctx, speed
        self.name = arm_name_in(ctx, arm)
        self.dt = float(ctx.control_dt)
        self.controller = controller if controller is not None else CartesianController(arm)
        self.controller.reset()
        self.gate = None if checker is None else CollisionGate(checker)
        self.q_cmd = arm.get_joint_positions()
        if self.gate is not None:
            self.gate.reset(self.q_cmd)
        self.lin_ramp = SpeedRamp(speed.linear_accel, speed.linear_jerk)
        self.ang_ramp = SpeedRamp(speed.angular_accel, speed.angular_jerk)
        self.steps = 0
        self.thresholds = thresholds
        self.expect_contact = expect_contact
        if thresholds is not None:  # force limits need a wrench: resolve and check it once
            wrench_fn = _resolve_wrench_fn(arm, wrench_fn, who)
        self.wrench_fn = wrench_fn
        self.baseline = None if wrench_fn is None else np.asarray(wrench_fn(), float).reshape(6)
        self.last_wrench: np.ndarray | None = None
        self._over = 0
        self._token = object()
        self._preempted = False
        self._owned = False

    # ------------------------------------------------------------------ ownership
    def acquire(self) -> str | None:
        """Take the arm at TRAJECTORY level; a reason string when refused."""
        ownership = getattr(self.ctx, "ownership", None)
        if ownership is None:
            return None
        ok = ownership.acquire(self.name, OwnerLevel.TRAJECTORY, self._token, self._on_preempt)
        if not ok:
            owner = ownership.owner(self.name)
            level = owner.level.name if owner is not None else "?"
            return f"arm {self.name!r} is owned at level {level}"
        self._owned = True
        return None

    def _on_preempt(self) -> None:
        self._preempted = True

    def release(self) -> None:
        """Give the arm back."""
        ownership = getattr(self.ctx, "ownership", None)
        if ownership is not None and self._owned:
            ownership.release(self.name, self._token)
        self._owned = False

    def interruption(self) -> tuple[OutcomeKind, str] | None:
        """ESTOP / SAFETY_ABORT reason when the motion must end now."""
        if getattr(self.ctx, "is_estopped", False):
            return OutcomeKind.ESTOP, "E-stop engaged"
        if self._preempted:
            return OutcomeKind.SAFETY_ABORT, f"arm {self.name!r} was taken by another controller"
        return None

    # ------------------------------------------------------------------ commands
    def scale_for(self, lin: float, ang: float, lin_cap: float, ang_cap: float) -> float:
        """Largest k <= 1 so that k*lin and k*ang respect the caps and the acceleration ramp."""
        lin_cap = min(lin_cap, self.lin_ramp.limit(self.speed.linear, self.dt))
        ang_cap = min(ang_cap, self.ang_ramp.limit(self.speed.angular, self.dt))
        k = 1.0
        if lin > 0.0:
            k = min(k, lin_cap / lin)
        if ang > 0.0:
            k = min(k, ang_cap / ang)
        return max(k, 0.0)

    def send(self, twist: np.ndarray) -> tuple[CartesianStepResult, tuple[OutcomeKind, str] | None]:
        """QP step from the commanded reference; step the context unless the gate refuses."""
        self.lin_ramp.update(float(np.linalg.norm(twist[:3])), self.dt)
        self.ang_ramp.update(float(np.linalg.norm(twist[3:])), self.dt)
        result = self.controller.step(twist, self.dt, q=self.q_cmd)
        if self.gate is not None and not self.gate.admits(result.q_next):
            self.lin_ramp.reset()
            self.ang_ramp.reset()
            return result, (OutcomeKind.COLLISION, "the next step would enter a collision")
        self.ctx.step_cartesian(self.name, result.q_next, result.qd)
        self.q_cmd = result.q_next
        self.steps += 1
        return result, self.check_wrench()

    def check_wrench(self) -> tuple[OutcomeKind, str] | None:
        """CONTACT / FORCE_LIMIT when the tared wrench has crossed the thresholds."""
        if self.thresholds is None or self.wrench_fn is None:
            return None
        w = np.asarray(self.wrench_fn(), dtype=float).reshape(6) - self.baseline
        self.last_wrench = w
        reason = self.thresholds.violation(w)
        self._over = self._over + 1 if reason else 0
        if reason is None or self._over < self.thresholds.samples:
            return None
        kind = OutcomeKind.CONTACT if self.expect_contact else OutcomeKind.FORCE_LIMIT
        return kind, reason

    def lag(self) -> float:
        """Largest joint gap (rad) between the command and the measured arm."""
        return float(np.max(np.abs(self.q_cmd - self.arm.get_joint_positions())))

    def hold(self, q: np.ndarray | None = None) -> None:
        """One control period holding ``q`` (default: the measured arm) at zero velocity."""
        q = self.arm.get_joint_positions() if q is None else q
        self.q_cmd = np.asarray(q, dtype=float).copy()
        self.ctx.step_cartesian(self.name, self.q_cmd, np.zeros_like(self.q_cmd))
        self.lin_ramp.reset()
        self.ang_ramp.reset()

    def outcome(
        self,
        kind: OutcomeKind,
        success: bool,
        message: str,
        goal: np.ndarray,
        distance: float,
    ) -> Outcome:
        """Outcome with the measured pose error to ``goal``."""
        T = self.arm.get_ee_pose()
        pos_err = float(np.linalg.norm(goal[:3, 3] - T[:3, 3]))
        rot_err = float(np.linalg.norm(rotation_log(goal[:3, :3] @ T[:3, :3].T)))
        logger.debug("%s on %s: %s (%s)", kind.value, self.name, message, self.steps)
        return Outcome(
            kind=kind,
            success=success,
            message=message,
            position_error=pos_err,
            rotation_error=rot_err,
            distance=distance,
            duration=self.steps * self.dt,
            steps=self.steps,
            q_final=self.arm.get_joint_positions(),
            wrench=None if self.last_wrench is None else self.last_wrench.copy(),
        )


# ---------------------------------------------------------------------------- servo_to_pose
def servo_to_pose(
    arm: Any,
    ctx: Any,
    target_pose: Any,
    *,
    speed: SpeedProfile | None = None,
    tolerance_pos: float = 0.005,
    tolerance_rot: float = 0.05,
    timeout: float = 10.0,
    checker: Any | None = None,
    gain: float = 4.0,
    thresholds: ForceThresholds | None = None,
    wrench_fn: Callable[[], Any] | None = None,
    check_reachable: bool = True,
    controller: CartesianController | None = None,
) -> Outcome:
    """Servo the EE to ``target_pose`` (4x4, world) through ``ctx``; an Outcome says how it ended.

    Each period the error between the measured EE pose and the target becomes a twist
    ``gain * [p_err; rot_err]``, scaled down uniformly (so position and rotation arrive
    together on a straight line) until the linear and angular caps of ``speed``, its
    acceleration ramp and a braking bound ``sqrt(2 a d)`` all hold. Succeeds with the
    measured pose within ``tolerance_pos`` m and ``tolerance_rot`` rad: it keeps servoing
    toward half the tolerances (a margin for a lagging physical arm) and stops there, or
    inside the tolerances once the error stops shrinking. With a
    ``checker`` no step enters a collision (``COLLISION``); with ``thresholds`` a wrench
    beyond them ends the motion (``FORCE_LIMIT``). With ``check_reachable`` and an IK
    solver, a target without any IK solution returns ``UNREACHABLE`` before moving.
    """
    T_goal = validate_pose(target_pose, "target_pose")
    speed = SpeedProfile() if speed is None else speed
    tolerance_pos = check.positive(tolerance_pos, "tolerance_pos")
    tolerance_rot = check.positive(tolerance_rot, "tolerance_rot")
    timeout = check.positive(timeout, "timeout")
    gain = check.positive(gain, "gain")
    loop = _ServoLoop(
        arm,
        ctx,
        speed,
        controller=controller,
        checker=checker,
        thresholds=thresholds,
        wrench_fn=wrench_fn,
        who="servo_to_pose with thresholds",
    )
    gain = min(gain, 0.5 / loop.dt)
    solver = getattr(arm, "ik_solver", None) if check_reachable else None
    if solver is not None and not solver.solve_valid(T_goal, loop.q_cmd):
        return loop.outcome(
            OutcomeKind.UNREACHABLE,
            False,
            "target_pose has no IK solution inside the joint limits",
            T_goal,
            0.0,
        )
    refused = loop.acquire()
    if refused is not None:
        return loop.outcome(OutcomeKind.SAFETY_ABORT, False, refused, T_goal, 0.0)
    try:
        return _servo_loop(loop, T_goal, tolerance_pos, tolerance_rot, timeout, gain)
    finally:
        loop.release()


def _servo_loop(
    loop: _ServoLoop, T_goal: np.ndarray, tol_pos: float, tol_rot: float, timeout: float, gain
) -> Outcome:
    arm, s = loop.arm, loop.speed
    max_steps = max(1, math.floor(timeout / loop.dt + 1e-9))
    path = 0.0
    prev = None
    best, since_best, stall = math.inf, 0, 0
    no_progress_steps = max(_STALL_STEPS, round(1.0 / loop.dt))
    while True:
        T = arm.get_ee_pose()
        if prev is not None:
            path += float(np.linalg.norm(T[:3, 3] - prev))
        prev = T[:3, 3].copy()
        err_p = T_goal[:3, 3] - T[:3, 3]
        err_r = rotation_log(T_goal[:3, :3] @ T[:3, :3].T)
        dp, dr = float(np.linalg.norm(err_p)), float(np.linalg.norm(err_r))
        score = dp + 0.1 * dr
        if score < best * (1.0 - 1e-3):
            best, since_best = score, 0
        else:
            since_best += 1
        within = dp <= tol_pos and dr <= tol_rot
        # Inside the tolerance, keep servoing toward half of it (margin for a lagging
        # physical arm) until the error stops shrinking or time runs out.
        tight = dp <= 0.5 * tol_pos and dr <= 0.5 * tol_rot
        if within and (tight or since_best >= _SETTLE_STEPS or loop.steps >= max_steps):
            loop.hold(loop.q_cmd)
            return loop.outcome(OutcomeKind.SUCCESS, True, "converged", T_goal, path)
        stop = loop.interruption()
        if stop is None and loop.steps >= max_steps:
            stop = (OutcomeKind.TIMEOUT, f"not converged within {timeout:.2f} s")
        if stop is None:
            if since_best >= no_progress_steps:
                stop = (OutcomeKind.NO_PROGRESS, "the pose error stopped shrinking")
            elif loop.lag() > _MAX_LAG:
                stop = (OutcomeKind.NO_PROGRESS, "the measured arm lags far behind (blocked?)")
        if stop is None:
            lin_cap = min(gain * dp, math.sqrt(2.0 * s.linear_accel * dp))
            ang_cap = min(gain * dr, math.sqrt(2.0 * s.angular_accel * dr))
            k = loop.scale_for(dp, dr, lin_cap, ang_cap)
            result, stop = loop.send(np.concatenate((err_p, err_r)) * k)
            if stop is None and k > 0:
                stall = stall + 1 if result.achieved_fraction < _STALL_FRACTION else 0
                if stall >= _STALL_STEPS:
                    factor = result.limiting_factor or "singularity"
                    stop = (OutcomeKind.NO_PROGRESS, f"the QP cannot move toward it ({factor})")
        if stop is not None:
            kind, message = stop
            contact_like = kind in (OutcomeKind.FORCE_LIMIT, OutcomeKind.NO_PROGRESS)
            loop.hold(None if contact_like else loop.q_cmd)
            return loop.outcome(kind, False, message, T_goal, path)


# ---------------------------------------------------------------------------- line moves
@dataclass
class _Line:
    """A straight EE line: start pose, unit direction, rotation rate per metre, length."""

    T0: np.ndarray
    direction: np.ndarray
    rate: np.ndarray
    length: float
    speed: float
    omega: np.ndarray

    def pose_at(self, s: float) -> np.ndarray:
        """Reference pose after ``s`` metres along the line."""
        T = np.eye(4)
        T[:3, 3] = self.T0[:3, 3] + self.direction * s
        T[:3, :3] = rotation_from_vector(self.rate * s) @ self.T0[:3, :3]
        return T


def _make_line(arm: Any, q: np.ndarray, twist: np.ndarray, frame: str, length: float) -> _Line:
    if frame not in ("world", "hand"):
        raise ValueError(f"frame must be 'world' or 'hand', got {frame!r}")
    T0 = arm.forward_kinematics(q)
    lin, ang = twist[:3].copy(), twist[3:].copy()
    if frame == "hand":
        lin, ang = T0[:3, :3] @ lin, T0[:3, :3] @ ang
    speed = float(np.linalg.norm(lin))
    if speed <= 0.0:
        raise ValueError("twist must have a non-zero linear part (the direction to move along)")
    return _Line(T0, lin / speed, ang / speed, length, speed, ang)


def _follow_line(
    loop: _ServoLoop,
    line: _Line,
    timeout: float,
    *,
    end_kind: OutcomeKind,
    end_success: bool,
    end_message: str,
) -> Outcome:
    """Drive the commanded EE along ``line`` until its end, a stop reason or the timeout."""
    arm = loop.arm
    T_end = line.pose_at(line.length)
    max_steps = max(1, math.floor(timeout / loop.dt + 1e-9))
    gain = min(_LINE_GAIN, 0.5 / loop.dt)
    stall = 0

    def measured_progress() -> float:
        return float((arm.get_ee_pose()[:3, 3] - line.T0[:3, 3]) @ line.direction)

    while True:
        T_cmd = arm.forward_kinematics(loop.q_cmd)
        s_cmd = float((T_cmd[:3, 3] - line.T0[:3, 3]) @ line.direction)
        remaining = line.length - s_cmd
        if remaining <= 1e-6:
            break
        stop = loop.interruption()
        if stop is None and loop.steps >= max_steps:
            stop = (OutcomeKind.TIMEOUT, f"line not finished within {timeout:.2f} s")
        if stop is None and loop.lag() > _MAX_LAG:
            stop = (OutcomeKind.NO_PROGRESS, "the measured arm lags far behind (blocked?)")
        if stop is None:
            T_ref = line.pose_at(min(max(s_cmd, 0.0), line.length))
            correction = gain * np.concatenate(
                (T_ref[:3, 3] - T_cmd[:3, 3], rotation_log(T_ref[:3, :3] @ T_cmd[:3, :3].T))
            )
            nominal = np.concatenate((line.direction * line.speed, line.omega))
            twist = nominal + correction
            brake = min(math.sqrt(2.0 * loop.speed.linear_accel * remaining), remaining / loop.dt)
            lin, ang = float(np.linalg.norm(twist[:3])), float(np.linalg.norm(twist[3:]))
            k = loop.scale_for(lin, ang, brake, math.inf)
            step_len = line.speed * k * loop.dt
            result, stop = loop.send(twist * k)
            if stop is None:
                T_new = arm.forward_kinematics(loop.q_cmd)
                gained = float((T_new[:3, 3] - T_cmd[:3, 3]) @ line.direction)
                stall = stall + 1 if gained < _LINE_STALL_FRACTION * step_len else 0
                if stall >= _STALL_STEPS:
                    factor = result.limiting_factor or "singularity"
                    stop = (OutcomeKind.NO_PROGRESS, f"the arm cannot continue ({factor})")
        if stop is not None:
            kind, message = stop
            pressing = kind in (OutcomeKind.CONTACT, OutcomeKind.FORCE_LIMIT)
            loop.hold(None if pressing or kind is OutcomeKind.NO_PROGRESS else loop.q_cmd)
            done = measured_progress()
            text = f"{message} after {done:.4f} of {line.length:.4f} m"
            return loop.outcome(kind, kind is OutcomeKind.CONTACT, text, T_end, done)
    # Commanded end reached: hold there until the measured arm catches up.
    q_end = loop.q_cmd.copy()
    for _ in range(_SETTLE_STEPS):
        if measured_progress() >= line.length * 0.999 or loop.interruption() is not None:
            break
        loop.hold(q_end)
        stop = loop.check_wrench()
        if stop is not None:
            loop.hold()
            done = measured_progress()
            return loop.outcome(stop[0], stop[0] is OutcomeKind.CONTACT, stop[1], T_end, done)
    done = measured_progress()
    return loop.outcome(end_kind, end_success, f"{end_message} ({done:.4f} m)", T_end, done)


def ft_guarded_move(
    arm: Any,
    ctx: Any,
    twist: Any,
    *,
    max_distance: float,
    thresholds: ForceThresholds | None = None,
    speed: SpeedProfile | None = None,
    timeout: float = 10.0,
    frame: str = "world",
    expect_contact: bool = True,
    checker: Any | None = None,
    wrench_fn: Callable[[], Any] | None = None,
    controller: CartesianController | None = None,
) -> Outcome:
    """Move along ``twist`` until the wrist wrench crosses ``thresholds`` or ``max_distance``.

    The EE follows a straight line in the twist's linear direction (turning at the twist's
    angular rate per metre) at up to ``speed``; the twist's magnitude sets the nominal
    speed. The wrench is tared at the start. With ``expect_contact`` (a guarded approach)
    crossing the thresholds is the goal: ``CONTACT``, success; covering the distance is
    ``NO_CONTACT``. Without it (a guarded transit) the distance is ``SUCCESS`` and a
    threshold crossing is ``FORCE_LIMIT``. After a crossing the arm holds its measured
    configuration so it stops pressing. Raises :class:`WrenchUnavailableError` when no
    wrench can be read (kinematic simulation, an arm without an F/T sensor) unless
    ``wrench_fn`` supplies one.
    """
    v = check.twist(twist)
    max_distance = check.positive(max_distance, "max_distance")
    timeout = check.positive(timeout, "timeout")
    thresholds = ForceThresholds() if thresholds is None else thresholds
    speed = SpeedProfile() if speed is None else speed
    loop = _ServoLoop(
        arm,
        ctx,
        speed,
        controller=controller,
        checker=checker,
        thresholds=thresholds,
        wrench_fn=wrench_fn,
        expect_contact=expect_contact,
        who="ft_guarded_move",
    )
    if expect_contact:
        end = (OutcomeKind.NO_CONTACT, False, "no contact within max_distance")
    else:
        end = (OutcomeKind.SUCCESS, True, "max_distance covered")
    return _run_line(loop, v, frame, max_distance, timeout, end)


def safe_retract(
    arm: Any,
    ctx: Any,
    twist: Any,
    max_distance: float,
    *,
    speed: SpeedProfile | None = None,
    checker: Any | None = None,
    timeout: float = 10.0,
    frame: str = "world",
    thresholds: ForceThresholds | None = None,
    wrench_fn: Callable[[], Any] | None = None,
    controller: CartesianController | None = None,
) -> Outcome:
    """Back away along ``twist`` for up to ``max_distance`` m; stop early and keep what it got.

    ``SUCCESS`` when the full distance is covered. Otherwise the motion stops before the
    first colliding step (``COLLISION``; an arm that starts in contact may still back out,
    see :class:`CollisionGate`), at joint limits or singularities (``NO_PROGRESS``), on a
    wrench beyond ``thresholds`` (``FORCE_LIMIT``) or on ``TIMEOUT``; ``distance`` reports
    how far it got and ``message`` says why it stopped.
    """
    v = check.twist(twist)
    max_distance = check.positive(max_distance, "max_distance")
    timeout = check.positive(timeout, "timeout")
    speed = SpeedProfile() if speed is None else speed
    loop = _ServoLoop(
        arm,
        ctx,
        speed,
        controller=controller,
        checker=checker,
        thresholds=thresholds,
        wrench_fn=wrench_fn,
        who="safe_retract with thresholds",
    )
    end = (OutcomeKind.SUCCESS, True, "retracted the full distance")
    return _run_line(loop, v, frame, max_distance, timeout, end)


def _run_line(
    loop: _ServoLoop,
    twist: np.ndarray,
    frame: str,
    max_distance: float,
    timeout: float,
    end: tuple[OutcomeKind, bool, str],
) -> Outcome:
    """Own the arm, follow the twist's straight line, give the arm back; ``end`` = full length."""
    line = _make_line(loop.arm, loop.q_cmd, twist, frame, max_distance)
    refused = loop.acquire()
    if refused is not None:
        return loop.outcome(OutcomeKind.SAFETY_ABORT, False, refused, line.pose_at(max_distance), 0)
    try:
        return _follow_line(
            loop, line, timeout, end_kind=end[0], end_success=end[1], end_message=end[2]
        )
    finally:
        loop.release()

"""The machinery every servo primitive shares: ownership, commanded reference, gated steps.

:class:`CollisionGate` decides which commanded configurations may be entered;
``_ServoLoop`` owns the arm while a primitive runs, shapes the commanded speed, sends
each QP step through ``ctx.step_cartesian`` and watches the wrench, the E-stop and
preemption.
"""

from __future__ import annotations

import contextlib
import logging
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from mj_manipulator.collision.checker import CollisionChecker
from mj_manipulator.control.cartesian import (
    AvoidanceOption,
    CartesianController,
    CartesianStepResult,
    CollisionAvoidance,
)
from mj_manipulator.control.servo.types import (
    ForceThresholds,
    Outcome,
    OutcomeKind,
    SpeedProfile,
    SpeedRamp,
    WrenchUnavailableError,
)
from mj_manipulator.core.protocols import ExecutionContext
from mj_manipulator.core.results import CommandRefusedError
from mj_manipulator.core.transforms import rotation_log
from mj_manipulator.execution.ownership import OwnerLevel

if TYPE_CHECKING:  # pragma: no cover
    from mj_manipulator.model.arm import Arm

logger = logging.getLogger(__name__)

#: Steps in a row with too little progress before a primitive reports NO_PROGRESS.
STALL_STEPS = 25
#: Largest joint lag (rad) of the measured arm behind its command before it counts as blocked.
MAX_LAG = 0.15
#: Control periods a primitive may wait at its goal for the measured arm to catch up.
SETTLE_STEPS = 40
#: Allowance (m) for the penetration of an escape step to grow through rounding.
_ESCAPE_SLACK = 1e-9


def arm_name_in(ctx: ExecutionContext, arm: Arm) -> str:
    """The name under which ``ctx`` commands ``arm``; ValueError when it does not."""
    arms = ctx.arms
    for key, candidate in arms.items():
        if candidate is arm:
            return key
    if arm.name in arms:
        return arm.name
    raise ValueError(f"arm {arm.name!r} is not one of ctx.arms {list(arms)}")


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


def _resolve_wrench_fn(
    arm: Arm, wrench_fn: Callable[[], Any] | None, who: str
) -> Callable[[], Any]:
    """A callable returning the wrench, checked once; WrenchUnavailableError if there is none."""
    fn = wrench_fn if wrench_fn is not None else arm.get_ft_wrench
    if not callable(fn):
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


def _avoidance_checker(arm: Arm, ctx: ExecutionContext, checker: Any | None) -> CollisionChecker:
    """The checker whose pairs the clearance constraints keep apart: the given one when it
    is a CollisionChecker, else a grasp-aware one for ``arm``."""
    if isinstance(checker, CollisionChecker):
        return checker
    return CollisionChecker.for_arm(arm, ctx.grasp_manager or arm.grasp_manager)


def _avoidance_option(option: AvoidanceOption) -> bool | CollisionAvoidance:
    """The primitives' ``collision_avoidance``: None means on (their default)."""
    if option is None:
        return True
    if not isinstance(option, (bool, CollisionAvoidance)):
        raise TypeError(
            f"collision_avoidance must be a bool or a CollisionAvoidance, got {option!r}"
        )
    return option


class _ServoLoop:
    """Shared machinery: ownership, commanded reference, speed shaping, gated stepping."""

    def __init__(
        self,
        arm: Arm,
        ctx: ExecutionContext,
        speed: SpeedProfile,
        *,
        controller: CartesianController | None,
        checker: Any | None,
        thresholds: ForceThresholds | None = None,
        wrench_fn: Callable[[], Any] | None = None,
        expect_contact: bool = False,
        who: str = "this primitive",
        collision_avoidance: AvoidanceOption = True,
    ) -> None:
        if not isinstance(speed, SpeedProfile):
            raise TypeError(f"speed must be a SpeedProfile, got {type(speed).__name__}")
        if thresholds is not None and not isinstance(thresholds, ForceThresholds):
            raise TypeError(f"thresholds must be ForceThresholds, got {type(thresholds).__name__}")
        self.arm, self.ctx, self.speed = arm, ctx, speed
        self.name = arm_name_in(ctx, arm)
        self.dt = float(ctx.control_dt)
        self.avoidance = _avoidance_option(collision_avoidance)
        if controller is None:
            own = _avoidance_checker(arm, ctx, checker) if self.avoidance is not False else None
            controller = CartesianController(arm, checker=own)
        self.controller = controller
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
        ownership = self.ctx.ownership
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
        if self._owned:
            self.ctx.ownership.release(self.name, self._token)
        self._owned = False

    def interruption(self) -> tuple[OutcomeKind, str] | None:
        """ESTOP / SAFETY_ABORT reason when the motion must end now."""
        if self.ctx.is_estopped:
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
        result = self.controller.step(
            twist, self.dt, q=self.q_cmd, collision_avoidance=self.avoidance
        )
        if self.gate is not None and not self.gate.admits(result.q_next):
            self.lin_ramp.reset()
            self.ang_ramp.reset()
            return result, (OutcomeKind.COLLISION, "the next step would enter a collision")
        try:
            self.ctx.step_cartesian(self.name, result.q_next, result.qd)
        except CommandRefusedError as exc:  # E-stopped from another thread
            return result, (OutcomeKind.ESTOP, str(exc))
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
        with contextlib.suppress(CommandRefusedError):  # E-stopped: the context holds the arm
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

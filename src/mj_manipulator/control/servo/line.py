"""Straight-line servo moves: force-guarded approaches and transits, safe retreats."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from mj_manipulator.control.cartesian import (
    FRAMES,
    AvoidanceOption,
    CartesianController,
    CollisionAvoidance,
    steps_within,
)
from mj_manipulator.control.servo.loop import MAX_LAG, SETTLE_STEPS, STALL_STEPS, _ServoLoop
from mj_manipulator.control.servo.types import ForceThresholds, Outcome, OutcomeKind, SpeedProfile
from mj_manipulator.core import validation as check
from mj_manipulator.core.protocols import ExecutionContext
from mj_manipulator.core.transforms import rotation_from_vector, rotation_log

if TYPE_CHECKING:  # pragma: no cover
    from mj_manipulator.model.arm import Arm

#: Proportional gain (1/s) that pulls the commanded pose back onto a straight line.
_LINE_GAIN = 10.0
#: Progress along the line, as a fraction of the commanded step, below which a step stalls.
_LINE_STALL_FRACTION = 0.1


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


def _make_line(arm: Arm, q: np.ndarray, twist: np.ndarray, frame: str, length: float) -> _Line:
    """The straight line ``twist`` traces from the EE pose at ``q``, ``length`` metres long."""
    frame = check.choice(frame, "frame", FRAMES)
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
    max_steps = steps_within(timeout, loop.dt, "timeout")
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
        if stop is None and loop.lag() > MAX_LAG:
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
                if stall >= STALL_STEPS:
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
    for _ in range(SETTLE_STEPS):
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
    arm: Arm,
    ctx: ExecutionContext,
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
    collision_avoidance: AvoidanceOption = None,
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
        collision_avoidance=_guarded_avoidance(collision_avoidance, expect_contact),
    )
    if expect_contact:
        end = (OutcomeKind.NO_CONTACT, False, "no contact within max_distance")
    else:
        end = (OutcomeKind.SUCCESS, True, "max_distance covered")
    return _run_line(loop, v, frame, max_distance, timeout, end)


def safe_retract(
    arm: Arm,
    ctx: ExecutionContext,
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
    collision_avoidance: AvoidanceOption = True,
) -> Outcome:
    """Back away along ``twist`` for up to ``max_distance`` m; stop early and keep what it got.

    ``SUCCESS`` when the full distance is covered. Otherwise the motion stops before the
    first colliding step (``COLLISION``; an arm that starts in contact may still back out,
    see :class:`CollisionGate`), at joint limits or singularities (``NO_PROGRESS``), on a
    wrench beyond ``thresholds`` (``FORCE_LIMIT``) or on ``TIMEOUT``; ``distance`` reports
    how far it got and ``message`` says why it stopped. With ``collision_avoidance`` (on by
    default) the clearance constraints stop it in front of an obstacle first
    (``NO_PROGRESS``, "collision"); the ``checker`` gate remains as a second line.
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
        collision_avoidance=collision_avoidance,
    )
    end = (OutcomeKind.SUCCESS, True, "retracted the full distance")
    return _run_line(loop, v, frame, max_distance, timeout, end)


def _guarded_avoidance(option: AvoidanceOption, expect_contact: bool) -> AvoidanceOption:
    """ft_guarded_move's default: the hand may touch when contact is the goal."""
    if option is None:
        return CollisionAvoidance(hand_contact=True) if expect_contact else True
    return option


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

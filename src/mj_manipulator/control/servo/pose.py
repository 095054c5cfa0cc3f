"""servo_to_pose: drive the end effector to a pose, closing the loop on the measured pose."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from mj_manipulator.control.cartesian import AvoidanceOption, CartesianController, steps_within
from mj_manipulator.control.servo.loop import MAX_LAG, SETTLE_STEPS, STALL_STEPS, _ServoLoop
from mj_manipulator.control.servo.types import ForceThresholds, Outcome, OutcomeKind, SpeedProfile
from mj_manipulator.core import validation as check
from mj_manipulator.core.protocols import ExecutionContext
from mj_manipulator.core.transforms import rotation_log, validate_pose

if TYPE_CHECKING:  # pragma: no cover
    from mj_manipulator.model.arm import Arm

#: Achieved fraction of the commanded twist below which a QP step counts as no progress.
_STALL_FRACTION = 0.01


def servo_to_pose(
    arm: Arm,
    ctx: ExecutionContext,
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
    collision_avoidance: AvoidanceOption = True,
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
    ``collision_avoidance`` (on by default; False, or a ``CollisionAvoidance``) keeps the
    QP's clearance constraints: a target behind an obstacle ends in ``NO_PROGRESS`` in
    front of it, the last step limited by ``"collision"``.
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
        collision_avoidance=collision_avoidance,
    )
    gain = min(gain, 0.5 / loop.dt)
    solver = arm.ik_solver if check_reachable else None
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
    loop: _ServoLoop,
    T_goal: np.ndarray,
    tol_pos: float,
    tol_rot: float,
    timeout: float,
    gain: float,
) -> Outcome:
    """servo_to_pose's loop: one twist from the measured pose error per control period."""
    arm, s = loop.arm, loop.speed
    max_steps = steps_within(timeout, loop.dt, "timeout")
    path = 0.0
    prev = None
    best, since_best, stall = math.inf, 0, 0
    no_progress_steps = max(STALL_STEPS, round(1.0 / loop.dt))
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
        if within and (tight or since_best >= SETTLE_STEPS or loop.steps >= max_steps):
            loop.hold(loop.q_cmd)
            return loop.outcome(OutcomeKind.SUCCESS, True, "converged", T_goal, path)
        stop = loop.interruption()
        if stop is None and loop.steps >= max_steps:
            stop = (OutcomeKind.TIMEOUT, f"not converged within {timeout:.2f} s")
        if stop is None:
            if since_best >= no_progress_steps:
                stop = (OutcomeKind.NO_PROGRESS, "the pose error stopped shrinking")
            elif loop.lag() > MAX_LAG:
                stop = (OutcomeKind.NO_PROGRESS, "the measured arm lags far behind (blocked?)")
        if stop is None:
            lin_cap = min(gain * dp, math.sqrt(2.0 * s.linear_accel * dp))
            ang_cap = min(gain * dr, math.sqrt(2.0 * s.angular_accel * dr))
            k = loop.scale_for(dp, dr, lin_cap, ang_cap)
            result, stop = loop.send(np.concatenate((err_p, err_r)) * k)
            if stop is None and k > 0:
                stall = stall + 1 if result.achieved_fraction < _STALL_FRACTION else 0
                if stall >= STALL_STEPS:
                    factor = result.limiting_factor or "singularity"
                    stop = (OutcomeKind.NO_PROGRESS, f"the QP cannot move toward it ({factor})")
        if stop is not None:
            kind, message = stop
            contact_like = kind in (OutcomeKind.FORCE_LIMIT, OutcomeKind.NO_PROGRESS)
            loop.hold(None if contact_like else loop.q_cmd)
            return loop.outcome(kind, False, message, T_goal, path)

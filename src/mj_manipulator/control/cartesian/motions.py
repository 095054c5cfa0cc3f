"""Multi-step Cartesian motions: follow a twist, stop on contact, servo to a pose.

:class:`CartesianController` adds ``move``, ``move_until_contact`` and ``move_to`` to the
single QP steps of :class:`~mj_manipulator.control.cartesian.step.CartesianStepper`; each
motion integrates its commands from the measured start and sends them through an
executor callback every control period.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from mj_manipulator.control.cartesian.clearance import AvoidanceOption
from mj_manipulator.control.cartesian.step import CartesianStepper
from mj_manipulator.control.cartesian.types import (
    FRAMES,
    CartesianMoveResult,
    CartesianStepResult,
    CartesianTermination,
    Executor,
    control_period,
    steps_within,
)
from mj_manipulator.core import validation as check
from mj_manipulator.core.transforms import rotation_log, skew, validate_pose

logger = logging.getLogger(__name__)

# Distance (m or rad) left at which move() counts max_distance as reached.
_DISTANCE_TOL = 1e-7


def _twist_motion(
    start_pos: np.ndarray, start_rot: np.ndarray, twist: np.ndarray, frame: str, t: float
) -> tuple[np.ndarray, np.ndarray]:
    """EE position and rotation after following a constant ``twist`` for ``t`` seconds.

    World frame: the EE point moves on a straight line while the hand turns about a fixed
    world axis. Hand frame: the body twist's screw motion ``T0 · exp(t [v; ω]^)``.
    """
    lin, ang = twist[:3] * t, twist[3:] * t
    K = skew(ang)
    theta = float(np.linalg.norm(ang))
    if theta < 1e-6:  # Taylor expansions of the Rodrigues and SE(3) coefficients
        a, b, c = 1.0 - theta**2 / 6.0, 0.5 - theta**2 / 24.0, 1.0 / 6.0 - theta**2 / 120.0
    else:
        a = math.sin(theta) / theta
        b = (1.0 - math.cos(theta)) / theta**2
        c = (theta - math.sin(theta)) / theta**3
    KK = K @ K
    R = np.eye(3) + a * K + b * KK
    if frame == "world":
        return start_pos + lin, R @ start_rot
    V = np.eye(3) + b * K + c * KK
    return start_pos + start_rot @ (V @ lin), start_rot @ R


class CartesianController(CartesianStepper):
    """Moves an arm's end effector along commanded twists within its joint limits.

    One controller serves one control loop (it keeps the QP solver's warm start); it is
    not thread-safe. Kinematics are evaluated in a private ``MjData``, so ``step`` never
    touches the simulation; ``move`` and friends apply their commands through an
    executor callback ``apply(q, qd)`` (default: teleport with ``arm.set_joint_positions``).
    """

    def _resolve_executor(self, executor) -> Callable[[np.ndarray, np.ndarray], Any]:
        if executor is None:
            arm = self.arm
            return lambda q, qd: arm.set_joint_positions(q)
        apply = getattr(executor, "apply", None)
        if callable(apply):
            return apply
        if callable(executor):
            return executor
        raise TypeError(
            "executor must be None, a callable apply(q, qd) or an object with .apply(q, qd)"
        )

    def _pose_error(self, T_target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World-frame position error and rotation vector from the cached EE pose to target."""
        return T_target[:3, 3] - self._pos, rotation_log(T_target[:3, :3] @ self._rot.T)

    def move(
        self,
        twist,
        dt: float,
        *,
        frame: str = "world",
        max_distance: float | None = None,
        max_duration: float = 10.0,
        stop_condition: Callable[[], bool] | None = None,
        executor: Executor | Any | None = None,
        collision_avoidance: AvoidanceOption = None,
    ) -> CartesianMoveResult:
        """Follow a constant twist until max_distance, max_duration, stop_condition or a stall.

        The EE tracks the ideal motion of the twist (a straight line for a world-frame
        linear twist, a screw about the tool for a hand-frame one): the reference pose
        advances with the progress actually made and a proportional correction pulls the
        EE back onto it, so integration error and damping do not make it drift sideways.
        Distance is counted along the twist's linear direction in metres (for a pure
        rotation: radians about its axis). Commands are integrated from the measured start
        configuration and sent through ``executor`` every step; an executor must advance
        the robot by one control period ``dt``. ``stop_condition()`` is checked before the
        first step and after every applied step. Gives up (``NO_PROGRESS``) when progress
        stays below ``stall_fraction`` of the commanded step for ``stall_steps`` steps.
        ``collision_avoidance`` (see :meth:`step`) keeps near geom pairs apart: the EE
        slides along an obstacle, or stalls against it (``NO_PROGRESS``, the last step's
        ``limiting_factor`` is ``"collision"``).
        """
        v = check.twist(twist)
        dt = control_period(dt)
        frame = check.choice(frame, "frame", FRAMES)
        avoidance = self._avoidance(collision_avoidance)
        max_duration = check.positive(max_duration, "max_duration")
        if max_distance is not None:
            max_distance = check.positive(max_distance, "max_distance")
        linear_speed = float(np.linalg.norm(v[:3]))
        angular_speed = float(np.linalg.norm(v[3:]))
        if linear_speed == 0.0 and angular_speed == 0.0:
            raise ValueError("twist must be non-zero for move()")
        use_linear = linear_speed > 0.0
        speed = linear_speed if use_linear else angular_speed
        unit = (v[:3] if use_linear else v[3:]) / speed
        apply = self._resolve_executor(executor)
        max_steps = steps_within(max_duration, dt, "max_duration")
        gain = min(self.config.servo_gain, 0.5 / dt)
        w = self._weights
        max_correction = float(np.linalg.norm(v * w))

        self.reset()
        q = self.arm.get_joint_positions()
        self._update_kinematics(q)
        start_pos, start_rot = self._pos.copy(), self._rot.copy()
        progress_time = 0.0  # seconds of the ideal motion covered so far
        distance, steps, stall = 0.0, 0, 0
        last: CartesianStepResult | None = None
        termination = None
        if stop_condition is not None and stop_condition():
            termination = CartesianTermination.STOP_CONDITION
        while termination is None:
            remaining = None if max_distance is None else max_distance - distance
            if remaining is not None and remaining <= _DISTANCE_TOL:
                termination = CartesianTermination.DISTANCE_REACHED
                break
            if steps >= max_steps:
                termination = CartesianTermination.DURATION_EXCEEDED
                break
            scale = 1.0
            if remaining is not None and speed * dt > remaining:
                scale = remaining / (speed * dt)
            ref_pos, ref_rot = _twist_motion(start_pos, start_rot, v, frame, progress_time)
            nominal = np.concatenate((ref_rot @ v[:3], ref_rot @ v[3:])) if frame == "hand" else v
            direction = ref_rot @ unit if frame == "hand" else unit
            correction = gain * np.concatenate(
                (ref_pos - self._pos, rotation_log(ref_rot @ self._rot.T))
            )
            size = float(np.linalg.norm(correction * w))
            if size > max_correction:
                correction *= max_correction / size
            prev_pos, prev_rot = self._pos.copy(), self._rot.copy()
            last = self._solve(nominal * scale + correction, dt, "world", q, avoidance)
            apply(last.q_next, last.qd)
            q = last.q_next
            steps += 1
            self._update_kinematics(q)
            if use_linear:
                progress = float((self._pos - prev_pos) @ direction)
            else:
                progress = float(rotation_log(self._rot @ prev_rot.T) @ direction)
            distance += progress
            progress_time += progress / speed
            if stop_condition is not None and stop_condition():
                termination = CartesianTermination.STOP_CONDITION
                break
            stalled = progress < self.config.stall_fraction * speed * dt * scale
            stall = stall + 1 if stalled else 0
            if stall >= self.config.stall_steps:
                termination = CartesianTermination.NO_PROGRESS
        success = termination in (
            CartesianTermination.DISTANCE_REACHED,
            CartesianTermination.STOP_CONDITION,
        ) or (termination is CartesianTermination.DURATION_EXCEEDED and max_distance is None)
        if steps:
            apply(q, np.zeros_like(q))  # come to rest: do not leave the last velocity commanded
        logger.debug("move ended: %s after %d steps, %.4f", termination.value, steps, distance)
        return CartesianMoveResult(
            termination=termination,
            success=success,
            distance=distance,
            steps=steps,
            duration=steps * dt,
            q_final=q.copy(),
            last_step=last,
        )

    def move_until_contact(
        self,
        twist,
        dt: float,
        contact_fn: Callable[[], bool],
        *,
        frame: str = "world",
        max_distance: float | None = None,
        max_duration: float = 10.0,
        executor: Executor | Any | None = None,
        collision_avoidance: AvoidanceOption = None,
    ) -> CartesianMoveResult:
        """Follow ``twist`` until ``contact_fn()`` is true; success only when contact happened.

        Clearance constraints keep the hand from touching anything, so with
        ``collision_avoidance`` use ``CollisionAvoidance(hand_contact=True)``.
        """
        if not callable(contact_fn):
            raise TypeError("contact_fn must be a callable returning bool")
        result = self.move(
            twist,
            dt,
            frame=frame,
            max_distance=max_distance,
            max_duration=max_duration,
            stop_condition=contact_fn,
            executor=executor,
            collision_avoidance=collision_avoidance,
        )
        result.success = result.termination is CartesianTermination.STOP_CONDITION
        return result

    def move_to(
        self,
        target_pose,
        dt: float,
        *,
        speed: float = 0.05,
        angular_speed: float = 0.5,
        tolerance_pos: float = 1e-3,
        tolerance_rot: float = 1e-2,
        timeout: float = 10.0,
        gain: float | None = None,
        stop_condition: Callable[[], bool] | None = None,
        executor: Executor | Any | None = None,
        collision_avoidance: AvoidanceOption = None,
    ) -> CartesianMoveResult:
        """Servo the EE to ``target_pose`` (4x4, world) with a clipped proportional twist.

        The twist is ``gain * [p_err; rot_err]`` scaled down uniformly so that neither
        ``speed`` (m/s) nor ``angular_speed`` (rad/s) is exceeded, which moves on a straight
        line in position and a single axis in rotation. Converged when the commanded pose
        is within ``tolerance_pos`` metres and ``tolerance_rot`` radians of the target.
        With ``collision_avoidance`` (see :meth:`step`) a target behind an obstacle ends in
        ``NO_PROGRESS`` against it instead of a collision.
        """
        T_target = validate_pose(target_pose, "target_pose")
        dt = control_period(dt)
        speed = check.positive(speed, "speed")
        angular_speed = check.positive(angular_speed, "angular_speed")
        tolerance_pos = check.positive(tolerance_pos, "tolerance_pos")
        tolerance_rot = check.positive(tolerance_rot, "tolerance_rot")
        avoidance = self._avoidance(collision_avoidance)
        timeout = check.positive(timeout, "timeout")
        gain = self.config.servo_gain if gain is None else check.positive(gain, "gain")
        gain = min(gain, 1.0 / dt)
        apply = self._resolve_executor(executor)
        max_steps = steps_within(timeout, dt, "timeout")

        self.reset()
        q = self.arm.get_joint_positions()
        steps, stall, path = 0, 0, 0.0
        last: CartesianStepResult | None = None
        termination = None
        prev_pos = None
        while True:
            self._update_kinematics(q)
            if prev_pos is not None:
                path += float(np.linalg.norm(self._pos - prev_pos))
            err_pos, err_rot = self._pose_error(T_target)
            pos_norm = float(np.linalg.norm(err_pos))
            rot_norm = float(np.linalg.norm(err_rot))
            if pos_norm <= tolerance_pos and rot_norm <= tolerance_rot:
                termination = CartesianTermination.CONVERGED
                break
            if termination is not None:
                break
            if stop_condition is not None and stop_condition():
                termination = CartesianTermination.STOP_CONDITION
                break
            if steps >= max_steps:
                termination = CartesianTermination.DURATION_EXCEEDED
                break
            scale = 1.0
            if gain * pos_norm > speed:
                scale = speed / (gain * pos_norm)
            if gain * rot_norm * scale > angular_speed:
                scale = angular_speed / (gain * rot_norm)
            command = np.concatenate((err_pos, err_rot)) * (gain * scale)
            prev_pos = self._pos.copy()
            last = self._solve(command, dt, "world", q, avoidance)
            apply(last.q_next, last.qd)
            q = last.q_next
            steps += 1
            stall = stall + 1 if last.achieved_fraction < self.config.stall_fraction else 0
            if stall >= self.config.stall_steps:
                termination = CartesianTermination.NO_PROGRESS  # re-check convergence first
        if steps:
            apply(q, np.zeros_like(q))  # come to rest: do not leave the last velocity commanded
        logger.debug(
            "move_to ended: %s after %d steps (%.2e m, %.2e rad)",
            termination.value,
            steps,
            pos_norm,
            rot_norm,
        )
        return CartesianMoveResult(
            termination=termination,
            success=termination is CartesianTermination.CONVERGED,
            distance=path,
            steps=steps,
            duration=steps * dt,
            q_final=q.copy(),
            position_error=pos_norm,
            rotation_error=rot_norm,
            last_step=last,
        )

"""Cartesian (twist) control: a box-constrained damped least-squares QP per control step.

Each :meth:`CartesianController.step` solves::

    min_qd  ||S (J qd - v)||² + λ ||qd||²     s.t.  lb <= qd <= ub

where ``S = diag(1, 1, 1, L, L, L)`` weighs rotation against translation with the length
scale ``L`` and the box ``[lb, ub]`` combines the joint velocity limits with the joint
position limits turned into velocity limits for the step ``dt``. The solution is clipped
into the box and the position bounds are shrunk by a few ulps, so the returned ``qd`` and
``q_next = q + qd * dt`` respect the limits exactly, whatever the solver tolerance.
See ``docs/cartesian-control.md`` for the derivation.
"""

from __future__ import annotations

import enum
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from mj_manipulator.control.cartesian_qp import (
    SOLVER_NAMES,
    OsqpSettings,
    ProjectedGradientSettings,
    make_box_qp_solver,
)
from mj_manipulator.core import validation as check
from mj_manipulator.core.transforms import rotation_log, skew, validate_pose

if TYPE_CHECKING:  # pragma: no cover
    from mj_manipulator.model.arm import Arm

logger = logging.getLogger(__name__)

#: Frames a twist can be expressed in: world axes, or the end-effector's own axes.
FRAMES = ("world", "hand")

LIMIT_JOINT = "joint_limit"
LIMIT_VELOCITY = "velocity"

# Position-derived bounds are multiplied by this so that q + qd * dt stays inside the
# limit after the three roundings of (limit - q) / dt * dt + q (see the docs).
_SHRINK = 1.0 - 8.0 * np.finfo(float).eps
# Stand-in range for continuous joints: far beyond any velocity bound, still finite.
_UNBOUNDED = 1e100
# Distance (m or rad) left at which move() counts max_distance as reached.
_DISTANCE_TOL = 1e-7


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


Executor = Callable[[np.ndarray, np.ndarray], Any]


def _as_index(indices) -> np.ndarray | slice:
    """A slice when ``indices`` are consecutive (cheaper to apply), else an int array."""
    idx = np.asarray(indices, dtype=int)
    if idx.size and np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size)):
        return slice(int(idx[0]), int(idx[0]) + idx.size)
    return idx


def _validate_frame(frame) -> str:
    if frame not in FRAMES:
        raise ValueError(f"frame must be one of {FRAMES}, got {frame!r}")
    return frame


def _steps_within(duration: float, dt: float) -> int:
    """Number of whole control periods that fit in ``duration`` (at least one)."""
    return max(1, math.floor(duration / dt + 1e-9))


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


class CartesianController:
    """Moves an arm's end effector along commanded twists within its joint limits.

    One controller serves one control loop (it keeps the QP solver's warm start); it is
    not thread-safe. Kinematics are evaluated in a private ``MjData``, so ``step`` never
    touches the simulation; ``move`` and friends apply their commands through an
    executor callback ``apply(q, qd)`` (default: teleport with ``arm.set_joint_positions``).
    """

    def __init__(self, arm: Arm, config: CartesianControllerConfig | None = None) -> None:
        if config is None:
            config = CartesianControllerConfig()
        if not isinstance(config, CartesianControllerConfig):
            raise TypeError(
                f"config must be a CartesianControllerConfig, got {type(config).__name__}"
            )
        for attr in ("joint_qpos_indices", "joint_qvel_indices", "ee_site_id", "env"):
            if not hasattr(arm, attr):
                raise TypeError(f"arm must be an mj_manipulator Arm (missing {attr!r})")
        self.arm = arm
        self.config = config
        n = arm.dof
        self.dof = n
        limits = arm.config.kinematic_limits
        self._vmax = limits.velocity * config.velocity_scale
        self._amax = limits.acceleration * config.acceleration_scale
        lower, upper = arm.get_joint_limits()
        lo = lower + config.position_margin
        hi = upper - config.position_margin
        continuous = np.asarray(arm.is_continuous, dtype=bool)
        lo[continuous] = -_UNBOUNDED
        hi[continuous] = _UNBOUNDED
        if np.any(lo > hi):
            raise ValueError(
                f"position_margin {config.position_margin} leaves no range for joints "
                f"{np.flatnonzero(lo > hi).tolist()}"
            )
        # Bounds are handled as stacked rows [upper side; lower side negated] so both
        # sides take one numpy call each: row 0 bounds +qd, row 1 bounds -qd.
        self._limits = np.vstack((hi, -lo))
        self._sign = np.array([[1.0], [-1.0]])
        two_over_acc = 2.0 / self._amax
        self._two_over_acc = np.vstack((two_over_acc, two_over_acc))
        self._dt_cached = None
        self._vel2 = np.vstack((self._vmax, self._vmax))
        self._weights = np.array([1.0, 1.0, 1.0, *([config.length_scale] * 3)])
        self._weights_col = self._weights[:, None].copy()
        self._damping = config.damping * np.eye(n)
        self._solver = make_box_qp_solver(
            config.solver, n, osqp_settings=config.osqp, pgd_settings=config.pgd
        )
        model = arm.env.model
        self._model = model
        self._data = mujoco.MjData(model)
        self._qpos_idx = _as_index(arm.joint_qpos_indices)
        self._dof_idx = _as_index(arm.joint_qvel_indices)
        self._site = int(arm.ee_site_id)
        self._body = int(model.site_bodyid[self._site])
        tcp = arm.config.tcp_offset
        self._tcp = None if tcp is None else np.asarray(tcp, dtype=float)
        self._jacp = np.zeros((3, model.nv))
        self._jacr = np.zeros((3, model.nv))
        self._J = np.zeros((6, n))
        self._pos = np.zeros(3)
        self._rot = np.eye(3)
        self.last_result: CartesianStepResult | None = None

    @classmethod
    def from_arm(
        cls, arm: Arm, config: CartesianControllerConfig | None = None
    ) -> CartesianController:
        """Build a controller for ``arm`` (same as the constructor)."""
        return cls(arm, config)

    @property
    def solver_name(self) -> str:
        """Name of the QP solver in use."""
        return self._solver.name

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Re-sync to the measured state: drop the solver warm start and the last result."""
        self._solver.reset()
        self.last_result = None

    # ------------------------------------------------------------------ kinematics
    def _update_kinematics(self, q: np.ndarray) -> None:
        """EE position, rotation and 6 x dof world Jacobian at ``q`` into the caches."""
        model, data, live = self._model, self._data, self.arm.env.data
        data.qpos[:] = live.qpos
        data.qpos[self._qpos_idx] = q
        if model.nmocap:
            data.mocap_pos[:] = live.mocap_pos
            data.mocap_quat[:] = live.mocap_quat
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        rot = data.site_xmat[self._site].reshape(3, 3)
        pos = data.site_xpos[self._site]
        if self._tcp is None:
            self._rot[:] = rot
            self._pos[:] = pos
        else:
            self._rot[:] = rot @ self._tcp[:3, :3]
            self._pos[:] = pos + rot @ self._tcp[:3, 3]
        mujoco.mj_jac(model, data, self._jacp, self._jacr, self._pos, self._body)
        self._J[:3] = self._jacp[:, self._dof_idx]
        self._J[3:] = self._jacr[:, self._dof_idx]

    def jacobian(self, q=None) -> np.ndarray:
        """6 x dof EE Jacobian (rows [linear; angular], world frame) at ``q`` or the live state."""
        q = self._resolve_q(q)
        self._update_kinematics(q)
        return self._J.copy()

    def ee_pose(self, q=None) -> np.ndarray:
        """EE pose (4x4, world) at ``q`` or the live state, from the controller's kinematics."""
        q = self._resolve_q(q)
        self._update_kinematics(q)
        T = np.eye(4)
        T[:3, :3] = self._rot
        T[:3, 3] = self._pos
        return T

    def _resolve_q(self, q) -> np.ndarray:
        if q is None:
            return self.arm.env.data.qpos[self._qpos_idx].copy()
        if isinstance(q, (str, bytes)):
            raise TypeError(f"q must be an array of {self.dof} joint values")
        arr = np.array(q, dtype=float)
        if arr.shape != (self.dof,):
            raise ValueError(f"q must have shape ({self.dof},), got {arr.shape}")
        if not np.isfinite(arr).all():
            raise ValueError(f"q contains NaN or inf: {arr}")
        return arr

    # ------------------------------------------------------------------ bounds
    def _bounds(self, q: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Stacked box ``[ub; -lb]``, which entries come from position limits, and ``[q; -q]``."""
        if dt != self._dt_cached:
            vel = self._vmax
            if self.config.max_joint_step is not None:
                vel = np.minimum(vel, self.config.max_joint_step / dt)
            self._vel2 = np.vstack((vel, vel))
            self._dt_cached = dt
        q_signed = self._sign * q
        room = self._limits - q_signed  # [upper - q; q - lower], clamped at zero below
        np.maximum(room, 0.0, out=room)
        pos = room / dt
        if self.config.brake_at_limits:
            # Largest v with v*dt + v²/(2a) <= room, written without cancellation.
            brake = (2.0 * room) / (np.sqrt(dt * dt + room * self._two_over_acc) + dt)
            np.minimum(pos, brake, out=pos)
        pos *= _SHRINK
        box = np.minimum(self._vel2, pos)
        return box, pos < self._vel2, q_signed

    def velocity_bounds(self, dt: float, q=None) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) joint-velocity box the QP uses at ``q`` (default: live) for ``dt``."""
        dt = check.positive(dt, "dt")
        q = self._resolve_q(q)
        box, _, _ = self._bounds(q, dt)
        return -box[1], box[0].copy()

    # ------------------------------------------------------------------ one step
    def step(self, twist, dt: float, frame: str = "world", q=None) -> CartesianStepResult:
        """One control step toward ``twist`` [v; ω] over ``dt`` seconds, from ``q`` or live.

        ``frame="world"`` takes the twist in world axes, ``"hand"`` in the EE's own axes; the
        linear part is the velocity of the EE point either way. Nothing is applied to the
        robot; send ``result.q_next`` / ``result.qd`` to it yourself.
        """
        v = check.twist(twist)
        dt = check.positive(dt, "dt")
        frame = _validate_frame(frame)
        q = self._resolve_q(q)
        self._update_kinematics(q)
        return self._solve(v, dt, frame, q)

    def _solve(self, v: np.ndarray, dt: float, frame: str, q: np.ndarray) -> CartesianStepResult:
        J, rot, w = self._J, self._rot, self._weights
        hand = frame == "hand"
        v_world = np.concatenate((rot @ v[:3], rot @ v[3:])) if hand else v
        Jw = J * self._weights_col
        vw = v_world * w
        H = Jw.T @ Jw
        H += self._damping
        g = -(Jw.T @ vw)
        box, from_pos, q_signed = self._bounds(q, dt)
        upper = box[0]
        lower = -box[1]
        x, status = self._solver.solve(H, g, lower, upper)
        qd = np.minimum(np.maximum(x, lower), upper)
        q_next = q + qd * dt
        outside = self._sign * q_next > np.maximum(self._limits, q_signed)
        if outside.any():  # rounding beat the ulp margin: hold those joints (exactly safe)
            joints = outside.any(axis=0)
            logger.debug("holding joints %s to keep q_next inside limits", np.flatnonzero(joints))
            qd[joints] = 0.0
            q_next = q + qd * dt

        achieved_world = J @ qd
        denom = float(vw @ vw)
        fraction = float(vw @ (achieved_world * w)) / denom if denom > 0.0 else 1.0
        error_world = v_world - achieved_world
        if hand:
            achieved = np.concatenate((rot.T @ achieved_world[:3], rot.T @ achieved_world[3:]))
            error = np.concatenate((rot.T @ error_world[:3], rot.T @ error_world[3:]))
        else:
            achieved, error = achieved_world, error_world

        limiting = None
        hit_upper = qd == upper
        hit_lower = qd == lower
        if (hit_upper | hit_lower).any():
            # A bound binds when the objective's gradient pushes the joint through it.
            grad = H @ qd + g
            gtol = 1e-9 * float(np.abs(g).max())
            bind_upper = hit_upper & (grad < -gtol)
            bind_lower = hit_lower & (grad > gtol)
            if (bind_upper & from_pos[0]).any() or (bind_lower & from_pos[1]).any():
                limiting = LIMIT_JOINT
            elif bind_upper.any() or bind_lower.any():
                limiting = LIMIT_VELOCITY
        result = CartesianStepResult(qd, q_next, achieved, error, fraction, limiting, status)
        self.last_result = result
        return result

    # ------------------------------------------------------------------ multi-step motions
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
        """
        v = check.twist(twist)
        dt = check.positive(dt, "dt")
        frame = _validate_frame(frame)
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
        max_steps = _steps_within(max_duration, dt)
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
            last = self._solve(nominal * scale + correction, dt, "world", q)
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
    ) -> CartesianMoveResult:
        """Follow ``twist`` until ``contact_fn()`` is true; success only when contact happened."""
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
    ) -> CartesianMoveResult:
        """Servo the EE to ``target_pose`` (4x4, world) with a clipped proportional twist.

        The twist is ``gain * [p_err; rot_err]`` scaled down uniformly so that neither
        ``speed`` (m/s) nor ``angular_speed`` (rad/s) is exceeded, which moves on a straight
        line in position and a single axis in rotation. Converged when the commanded pose
        is within ``tolerance_pos`` metres and ``tolerance_rot`` radians of the target.
        """
        T_target = validate_pose(target_pose, "target_pose")
        dt = check.positive(dt, "dt")
        speed = check.positive(speed, "speed")
        angular_speed = check.positive(angular_speed, "angular_speed")
        tolerance_pos = check.positive(tolerance_pos, "tolerance_pos")
        tolerance_rot = check.positive(tolerance_rot, "tolerance_rot")
        timeout = check.positive(timeout, "timeout")
        gain = self.config.servo_gain if gain is None else check.positive(gain, "gain")
        gain = min(gain, 1.0 / dt)
        apply = self._resolve_executor(executor)
        max_steps = _steps_within(timeout, dt)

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
            last = self._solve(command, dt, "world", q)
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

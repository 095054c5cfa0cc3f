"""Teleoperation: pose and twist inputs from devices, safety modes, gripper toggle, recording.

Two input paths feed one controller:

* ``set_target_pose(T)`` (browser gizmo, VR controller): IK seeded from the commanded
  configuration picks the nearest solution (same branch), and every control step moves a
  limited joint step toward it;
* ``set_target_twist(v)`` (joystick, SpaceMouse): the Cartesian QP of
  :class:`~mj_manipulator.control.cartesian.CartesianController` turns the twist into joint
  velocities inside the joint limits. A twist not renewed within ``twist_timeout`` stops.

Both paths keep the clearance constraints of ``TeleopConfig.collision_avoidance`` (on by
default): pushed into the worktop or a tote wall, the hand stops short of it and slides
along it; ``limiting_factor`` then reads ``"collision"``.

``step()`` runs one control period through the execution context (``ctx.step_cartesian``)
and returns a :class:`TeleopState`. Input methods (:class:`TeleopInputs`) only store the
latest request under a lock, so device callbacks may call them from any thread while one
loop thread calls ``step()``. See ``docs/teleop.md`` for the threading model.
"""

from __future__ import annotations

import contextlib
import logging
import math
import threading
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from mj_manipulator.collision.checker import CollisionChecker
from mj_manipulator.control.cartesian import CartesianController, CartesianStepResult
from mj_manipulator.control.servo.loop import CollisionGate, arm_name_in
from mj_manipulator.control.servo.types import SpeedRamp
from mj_manipulator.control.teleop.config import SafetyMode, TeleopConfig, TeleopState
from mj_manipulator.control.teleop.inputs import TeleopInputs
from mj_manipulator.control.teleop.recording import TeleopFrame
from mj_manipulator.control.teleop.shaping import DriftReference, TwistShaper, cap_cartesian_speed
from mj_manipulator.core.protocols import ExecutionContext
from mj_manipulator.core.results import CommandRefusedError
from mj_manipulator.core.transforms import rotation_log
from mj_manipulator.execution.ownership import OwnerLevel
from mj_manipulator.planning.cartesian_path import local_ik

if TYPE_CHECKING:  # pragma: no cover
    from mj_manipulator.model.arm import Arm

logger = logging.getLogger(__name__)

#: One step's command: next joint positions, joint velocities and the resulting state.
_Command = tuple[np.ndarray, np.ndarray, TeleopState]


class TeleopController(TeleopInputs):
    """Teleoperates one arm through a SimContext (kinematic or physics) or HardwareContext.

    Call :meth:`activate` to take the arm (``OwnerLevel.TELEOP``: a running trajectory is
    preempted), feed inputs from any thread, and call :meth:`step` once per control period
    from one loop thread. ``checker`` (default: a grasp-aware ``CollisionChecker`` of the
    arm) flags collisions in ALLOW mode and blocks them in REJECT mode. ``clock`` returns
    the time used for the twist timeout (default: the context's simulated time).
    """

    def __init__(
        self,
        arm: Arm,
        ctx: ExecutionContext,
        *,
        checker: Any | None = None,
        config: TeleopConfig | None = None,
        clock: Callable[[], float] | None = None,
    ) -> None:
        config = TeleopConfig() if config is None else config
        if not isinstance(config, TeleopConfig):
            raise TypeError(f"config must be a TeleopConfig, got {type(config).__name__}")
        if clock is not None and not callable(clock):
            raise TypeError("clock must be a callable returning seconds")
        self.ctx = ctx
        self.config = config
        clock_fn = clock if clock is not None else (lambda: float(ctx.time))
        super().__init__(arm, arm_name_in(ctx, arm), clock_fn, config.safety_mode)
        gm = ctx.grasp_manager or arm.grasp_manager
        if checker is None:
            checker = CollisionChecker.for_arm(arm, gm)
        self.checker = checker
        self._gate = CollisionGate(checker)
        self._gate_ready = False
        # The clearance constraints need a real CollisionChecker; a duck-typed safety
        # checker only gates, and the constraints then use a grasp-aware default.
        if not isinstance(checker, CollisionChecker):
            checker = CollisionChecker.for_arm(arm, gm)
        self._controller = CartesianController(arm, config.cartesian, checker=checker)
        self._avoidance = config.collision_avoidance or False
        self._vmax = np.asarray(arm.config.kinematic_limits.velocity, dtype=float)
        self._step_lock = threading.Lock()  # one step at a time
        self._active = False
        self._suspended = False  # preempted by a higher owner (e.g. a gripper action)
        self._q_cmd = arm.get_joint_positions()
        self._q_goal: np.ndarray | None = None
        self._goal_version = -1
        self._lin_ramp = SpeedRamp(config.linear_accel, config.linear_jerk)
        self._ang_ramp = SpeedRamp(config.angular_accel, config.angular_jerk)
        self._shaper = TwistShaper(config)
        self._ref = DriftReference()  # integrated twist reference (drift correction)
        self._last_time: float | None = None
        self._last_qp: CartesianStepResult | None = None
        self._state = TeleopState.IDLE
        gripper = arm.gripper
        if gripper is not None:
            read = getattr(gripper, "commanded_fraction", None) or gripper.get_position
            self._gripper_closed = float(read()) > 0.5
        self.last_grasped: str | None = None

    # ------------------------------------------------------------------ properties
    @property
    def is_active(self) -> bool:
        """True between activate() and deactivate() (or an E-stop)."""
        return self._active

    @property
    def state(self) -> TeleopState:
        """State returned by the latest step()."""
        return self._state

    @property
    def limiting_factor(self) -> str | None:
        """What held the latest QP step back: "collision", "joint_limit", "velocity" or None."""
        last = self._last_qp
        return None if last is None else last.limiting_factor

    @property
    def q_command(self) -> np.ndarray:
        """The joint configuration teleop commanded last (a copy)."""
        return self._q_cmd.copy()

    # ------------------------------------------------------------------ activation
    def activate(self) -> None:
        """Take the arm at OwnerLevel.TELEOP (preempting a trajectory) and start from its pose.

        Inputs given before activation are dropped, so a stale target cannot move the arm.
        Raises RuntimeError when the E-stop is engaged or a higher owner holds the arm.
        """
        if self.ctx.is_estopped:
            raise RuntimeError("cannot activate teleop while the E-stop is engaged")
        with self._step_lock:
            if not self._acquire():
                owner = self.ctx.ownership.owner(self.name)
                level = owner.level.name if owner is not None else "?"
                raise RuntimeError(f"arm {self.name!r} is owned at level {level}; teleop refused")
            with self._lock:
                self._inputs.pose = None
                self._inputs.twist = None
            self._active = True
            self._suspended = False
            self._resync()
        logger.info("teleop active on %s", self.name)

    def deactivate(self) -> None:
        """Stop commanding: hold the last command at zero velocity and release the arm."""
        with self._step_lock:
            if self._active and not self._suspended and not self.ctx.is_estopped:
                with contextlib.suppress(CommandRefusedError):  # E-stopped meanwhile: held
                    self.ctx.step_cartesian(self.name, self._q_cmd, np.zeros_like(self._q_cmd))
            self._active = False
            self._release()
            self._state = TeleopState.IDLE
        logger.info("teleop released %s", self.name)

    def _acquire(self) -> bool:
        return self.ctx.ownership.acquire(self.name, OwnerLevel.TELEOP, self, self._on_preempted)

    def _release(self) -> None:
        self.ctx.ownership.release(self.name, self)

    def _owns_arm(self) -> bool:
        owner = self.ctx.ownership.owner(self.name)
        return owner is not None and owner.token is self

    def _on_preempted(self) -> None:
        self._suspended = True

    def _resync(self) -> None:
        """Restart from the measured arm: command, speeds, IK goal and collision gate."""
        self._q_cmd = self.arm.get_joint_positions()
        self._stop_ramps()
        self._goal_version = -1
        self._gate_ready = False
        self._last_time = None
        self._controller.reset()

    # ------------------------------------------------------------------ recording
    def recording_metadata(self) -> dict[str, Any]:
        """Metadata describing this controller, for :func:`save_recording`."""
        return {
            "arm": self.name,
            "joint_names": list(self.arm.config.joint_names),
            "control_dt": float(self.ctx.control_dt),
            "safety_mode": self._safety_mode.value,
            "physics": bool(self.ctx.physics),
            "context": type(self.ctx).__name__,
            "linear_speed": self.config.linear_speed,
            "angular_speed": self.config.angular_speed,
        }

    # ------------------------------------------------------------------ the loop
    def step(self) -> TeleopState:
        """One control period: apply gripper requests, move toward the input, report a state.

        An inactive or suspended controller commands nothing and does not advance the
        context. Gripper requests run ``ctx.arm(name).grasp()`` / ``.release()`` here and
        block until the gripper settles.
        """
        with self._step_lock:
            self._state = self._step()
            return self._state

    def _step(self) -> TeleopState:
        if not self._active:
            return TeleopState.IDLE
        if self.ctx.is_estopped:
            return self._stopped_by_estop()
        with self._lock:
            request = self._inputs.gripper_request
            self._inputs.gripper_request = None
        if request is not None:
            self._run_gripper(request)
        if not self._owns_arm():
            if not self._acquire():
                return TeleopState.IDLE  # a higher owner (gripper action) has the arm
            self._suspended = False
            self._resync()
        with self._lock:
            pose = self._inputs.pose
            pose_version = self._inputs.pose_version
            twist = self._inputs.twist
            frame = self._inputs.twist_frame
            twist_time = self._inputs.twist_time
            mode = self._safety_mode
        now = self._clock()
        if twist is not None and now - twist_time > self.config.twist_timeout:
            logger.info("teleop twist timed out on %s", self.name)
            with self._lock:
                if self._inputs.twist is twist:
                    self._inputs.twist = None
            twist = None
            self._stop_ramps()
        dt = self._period(now)
        q_meas = self.arm.get_joint_positions()
        self._limit_windup(q_meas)
        q_prev = self._q_cmd
        if twist is not None:
            q_next, qd, state = self._twist_step(twist, frame, dt)
        elif pose is not None:
            q_next, qd, state = self._pose_step(pose, pose_version, dt)
        else:
            q_next, qd, state = q_prev, np.zeros_like(q_prev), TeleopState.IDLE
            self._stop_ramps()
        if state is not TeleopState.IDLE:
            q_next, qd, state = self._apply_safety(q_prev, q_next, qd, state, mode)
        frame_record = None
        if self._recording is not None:
            frame_record = self._make_frame(q_meas, q_next, pose, twist, frame, state)
        try:
            self.ctx.step_cartesian(self.name, q_next, qd)
        except CommandRefusedError:  # the E-stop was engaged from another thread
            return self._stopped_by_estop()
        self._q_cmd = np.asarray(q_next, dtype=float).copy()
        self._last_time = now
        if frame_record is not None:
            with self._lock:
                if self._recording is not None:
                    self._recording.append(frame_record)
        return state

    def _stopped_by_estop(self) -> TeleopState:
        """Deactivate for an E-stop (the context already holds the arm)."""
        logger.warning("teleop on %s stopped by the E-stop", self.name)
        self._active = False
        self._release()
        return TeleopState.IDLE

    def _period(self, now: float) -> float:
        """Seconds this step integrates: one control period, or the elapsed time when a
        background loop ticks the context independently of step()."""
        dt = float(self.ctx.control_dt)
        if self.ctx.background_running and self._last_time is not None:
            dt = min(max(now - self._last_time, dt), self.config.max_step_dt)
        return dt

    def _limit_windup(self, q_meas: np.ndarray) -> None:
        """Keep the command within ``max_tracking_error`` of the measured arm."""
        gap = self._q_cmd - q_meas
        limit = self.config.max_tracking_error
        if np.max(np.abs(gap)) > limit:
            self._q_cmd = q_meas + np.clip(gap, -limit, limit)

    # ------------------------------------------------------------------ twist input
    def _caps(self, dt: float) -> tuple[float, float]:
        """Speed caps of this step: the configured caps, reached through the ramps."""
        lin = self._lin_ramp.limit(self._linear_cap, dt)
        ang = self._ang_ramp.limit(self._angular_cap, dt)
        return lin, ang

    @property
    def _linear_cap(self) -> float:
        return self.config.linear_speed * (1.0 - self.config.speed_margin)

    @property
    def _angular_cap(self) -> float:
        return self.config.angular_speed * (1.0 - self.config.speed_margin)

    def _stop_ramps(self) -> None:
        self._ref.clear()
        self._lin_ramp.reset()
        self._ang_ramp.reset()
        self._shaper.reset()

    def _twist_step(self, twist: np.ndarray, frame: str, dt: float) -> _Command:
        """Shape the input twist (caps, then a jerk-limited rate limit) and solve the QP."""
        T_cmd = self.arm.forward_kinematics(self._q_cmd)
        if frame == "hand":
            R = T_cmd[:3, :3]
            twist = np.concatenate((R @ twist[:3], R @ twist[3:]))
        lin, ang = float(np.linalg.norm(twist[:3])), float(np.linalg.norm(twist[3:]))
        k = 1.0
        if lin > self._linear_cap:
            k = self._linear_cap / lin
        if ang * k > self._angular_cap:
            k = self._angular_cap / ang
        command = self._shaper.advance(twist * k, dt)
        if not np.any(command):
            self._ref.clear()
            return self._q_cmd, np.zeros_like(self._q_cmd), TeleopState.TRACKING
        correction = self._ref.correction(T_cmd)
        result = self._controller.step(
            command + correction,
            dt,
            frame="world",
            q=self._q_cmd,
            collision_avoidance=self._avoidance,
        )
        self._last_qp = result
        qd, scale, _, _ = cap_cartesian_speed(
            self.arm, self._q_cmd, result.qd, dt, self._linear_cap, self._angular_cap
        )
        if scale < 1.0:
            self._shaper.command = command * scale
        self._ref.advance(command * scale, dt)
        # For a handover to pose input: the pose ramps continue from this speed.
        self._lin_ramp.update(float(np.linalg.norm(command[:3])) * scale, dt)
        self._ang_ramp.update(float(np.linalg.norm(command[3:])) * scale, dt)
        q_next = self._q_cmd + qd * dt
        stuck = result.achieved_fraction < self.config.unreachable_fraction and lin + ang > 0
        return q_next, qd, TeleopState.UNREACHABLE if stuck else TeleopState.TRACKING

    # ------------------------------------------------------------------ pose input
    def _solve_goal(self, pose: np.ndarray) -> np.ndarray | None:
        """IK for ``pose`` seeded from the command: local Newton first, then the nearest
        analytic solution inside the limits."""
        q = local_ik(self.arm, pose, self._q_cmd, iterations=30)
        if q is not None and self.arm.within_limits(q):
            return q
        solver = self.arm.ik_solver
        if solver is not None:
            solutions = solver.solve_valid(pose, self._q_cmd)
            if solutions:
                return np.asarray(solutions[0], dtype=float)
        return None

    def _pose_step(self, pose: np.ndarray, version: int, dt: float) -> _Command:
        """IK goal for a new target, then one speed-limited joint step toward it."""
        self._ref.clear()
        hold = (self._q_cmd, np.zeros_like(self._q_cmd))
        if version != self._goal_version:
            self._goal_version = version
            self._q_goal = self._solve_goal(pose)
            if self._q_goal is None:
                logger.info("teleop pose target on %s has no IK solution", self.name)
        if self._q_goal is None:
            self._stop_ramps()
            return *hold, TeleopState.UNREACHABLE
        delta = self._q_goal - self._q_cmd
        if np.max(np.abs(delta)) <= self.config.goal_tolerance:
            self._stop_ramps()
            return self._q_goal.copy(), np.zeros_like(delta), TeleopState.TRACKING
        s = min(1.0, float(np.min(self._vmax * dt / np.maximum(np.abs(delta), 1e-12))))
        T_cmd = self.arm.forward_kinematics(self._q_cmd)
        d_lin = float(np.linalg.norm(pose[:3, 3] - T_cmd[:3, 3]))
        d_ang = float(np.linalg.norm(rotation_log(pose[:3, :3] @ T_cmd[:3, :3].T)))
        cfg = self.config
        lin_cap, ang_cap = self._caps(dt)
        lin_cap = min(lin_cap, max(math.sqrt(2 * cfg.linear_accel * d_lin), 0.05 * lin_cap))
        ang_cap = min(ang_cap, max(math.sqrt(2 * cfg.angular_accel * d_ang), 0.05 * ang_cap))
        qd = delta * (s / dt)
        if self._avoidance:  # the nearest joint step that keeps the clearance
            self._last_qp = self._controller.step_joints(
                qd, dt, q=self._q_cmd, collision_avoidance=self._avoidance
            )
            qd = self._last_qp.qd
        qd, _, v, w = cap_cartesian_speed(self.arm, self._q_cmd, qd, dt, lin_cap, ang_cap)
        self._lin_ramp.update(v, dt)
        self._ang_ramp.update(w, dt)
        self._shaper.command = self.arm.get_jacobian(self._q_cmd) @ qd  # for a twist handover
        q_next = self._q_cmd + qd * dt
        return q_next, qd, TeleopState.TRACKING

    # ------------------------------------------------------------------ safety
    def _apply_safety(
        self,
        q_prev: np.ndarray,
        q_next: np.ndarray,
        qd: np.ndarray,
        state: TeleopState,
        mode: SafetyMode,
    ) -> _Command:
        """The command itself, or (REJECT) a hold before a step into a collision."""
        if mode is SafetyMode.REJECT:
            if not self._gate_ready:
                self._gate.reset(q_prev)
                self._gate_ready = True
            if not self._gate.admits(q_next):
                self._stop_ramps()
                return q_prev, np.zeros_like(qd), TeleopState.TRACKING_COLLISION
            return q_next, qd, state
        self._gate_ready = False
        if not self.checker.is_valid(q_next):
            return q_next, qd, TeleopState.TRACKING_COLLISION
        return q_next, qd, state

    # ------------------------------------------------------------------ gripper
    def _run_gripper(self, closed: bool) -> None:
        """Grasp or release through ``ctx.arm(name)``, holding the arm still meanwhile."""
        if self._owns_arm():
            with contextlib.suppress(CommandRefusedError):  # E-stopped: the context holds it
                self.ctx.step_cartesian(self.name, self._q_cmd, np.zeros_like(self._q_cmd))
        handle = self.ctx.arm(self.name)
        if closed:
            self.last_grasped = handle.grasp()
            logger.info("teleop grasp on %s: %s", self.name, self.last_grasped or "nothing")
        else:
            handle.release()
            self.last_grasped = None
        with self._lock:
            self._gripper_closed = closed
        self._gate_ready = False  # what the arm holds changed

    # ------------------------------------------------------------------ frames
    def _make_frame(
        self,
        q_meas: np.ndarray,
        q_next: np.ndarray,
        pose: np.ndarray | None,
        twist: np.ndarray | None,
        frame: str,
        state: TeleopState,
    ) -> TeleopFrame:
        """The recording frame of this step."""
        gripper = self.arm.gripper
        return TeleopFrame(
            time=float(self.ctx.time),
            q=np.asarray(q_meas, dtype=float).copy(),
            q_command=np.asarray(q_next, dtype=float).copy(),
            ee_pose=self.arm.get_ee_pose(),
            gripper=float(gripper.get_position()) if gripper is not None else math.nan,
            target_pose=None if pose is None else pose.copy(),
            target_twist=None if twist is None else twist.copy(),
            state=state,
            twist_frame=frame,
        )

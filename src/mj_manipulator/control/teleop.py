"""Teleoperation: pose and twist inputs from devices, safety modes, gripper toggle, recording.

Two input paths feed one controller:

* ``set_target_pose(T)`` (browser gizmo, VR controller): IK seeded from the commanded
  configuration picks the nearest solution (same branch), and every control step moves a
  limited joint step toward it;
* ``set_target_twist(v)`` (joystick, SpaceMouse): the Cartesian QP of
  :class:`~mj_manipulator.control.cartesian.CartesianController` turns the twist into joint
  velocities inside the joint limits. A twist not renewed within ``twist_timeout`` stops.

``step()`` runs one control period through the execution context (``ctx.step_cartesian``)
and returns a :class:`TeleopState`. Input methods only store the latest request under a
lock, so device callbacks may call them from any thread while one loop thread calls
``step()``. See ``docs/teleop.md`` for the threading model and the recording format.
"""

from __future__ import annotations

import enum
import json
import logging
import math
import threading
import time as _time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mj_manipulator.control.cartesian import CartesianController, CartesianControllerConfig
from mj_manipulator.control.servo import CollisionGate, SpeedRamp, arm_name_in
from mj_manipulator.core import validation as check
from mj_manipulator.core.transforms import rotation_from_vector, rotation_log, validate_pose
from mj_manipulator.execution.ownership import OwnerLevel
from mj_manipulator.planning.cartesian_path import local_ik

logger = logging.getLogger(__name__)

#: Identifies the ``.npz`` layout written by :func:`save_recording`.
RECORDING_FORMAT = "mj_manipulator.teleop_recording"
RECORDING_VERSION = 1
#: Gain (1/s) and re-anchoring bounds (m, rad) of the twist drift correction.
_REF_GAIN = 5.0
_REF_MAX_POS = 0.005
_REF_MAX_ROT = 0.05
_RECORDING_ARRAYS = (
    "t",
    "q",
    "q_command",
    "ee_pose",
    "gripper",
    "target_pose",
    "target_twist",
    "twist_in_hand",
    "state",
)


class SafetyMode(enum.Enum):
    """What teleop does with a command that leads into a collision."""

    ALLOW = "allow"  # move there and report TRACKING_COLLISION (simulation, debugging)
    REJECT = "reject"  # never enter a colliding configuration (real robots)


class TeleopState(enum.IntEnum):
    """Result of one teleop step; the integer values are the codes stored in recordings."""

    IDLE = 0  # inactive, or no live command
    TRACKING = 1  # following the command (or holding a reached pose target)
    TRACKING_COLLISION = 2  # ALLOW: moved into a collision; REJECT: held before one
    UNREACHABLE = 3  # no IK solution for the pose, or the twist cannot be followed


@dataclass
class TeleopConfig:
    """Limits and timing of :class:`TeleopController`."""

    #: Cartesian speed caps of the EE point (m/s) and of the hand's rotation (rad/s).
    linear_speed: float = 0.10
    angular_speed: float = 1.0
    #: Fraction of the caps kept in reserve for servo overshoot: a physics (or real) arm
    #: tracking a ramped twist briefly runs a few percent faster than commanded.
    speed_margin: float = 0.03
    #: Ramp-up and braking rates of the commanded Cartesian speed (m/s², rad/s²) and the
    #: jerk with which the ramp's acceleration fades in and out (m/s³, rad/s³).
    linear_accel: float = 0.5
    angular_accel: float = 5.0
    linear_jerk: float = 5.0
    angular_jerk: float = 50.0
    #: Seconds without a new twist after which twist control stops.
    twist_timeout: float = 0.2
    safety_mode: SafetyMode = SafetyMode.ALLOW
    #: Largest joint gap (rad) the command may run ahead of the measured arm (anti wind-up).
    max_tracking_error: float = 0.05
    #: Upper bound (s) on the period one step integrates when a background loop runs.
    max_step_dt: float = 0.1
    #: A twist whose achieved fraction falls below this reports UNREACHABLE.
    unreachable_fraction: float = 0.05
    #: A pose target counts as reached inside this joint distance (rad).
    goal_tolerance: float = 1e-6
    #: Tuning of the Cartesian QP used for twist input.
    cartesian: CartesianControllerConfig = field(default_factory=CartesianControllerConfig)

    def __post_init__(self) -> None:
        for name in (
            "linear_speed",
            "angular_speed",
            "linear_accel",
            "angular_accel",
            "linear_jerk",
            "angular_jerk",
            "twist_timeout",
            "max_tracking_error",
            "max_step_dt",
            "goal_tolerance",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not (math.isfinite(float(value)) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        if not 0.0 <= self.speed_margin < 0.5:
            raise ValueError(f"speed_margin must be in [0, 0.5), got {self.speed_margin!r}")
        if not 0.0 <= self.unreachable_fraction < 1.0:
            raise ValueError(
                f"unreachable_fraction must be in [0, 1), got {self.unreachable_fraction!r}"
            )
        if not isinstance(self.safety_mode, SafetyMode):
            raise TypeError(f"safety_mode must be a SafetyMode, got {self.safety_mode!r}")


@dataclass(frozen=True)
class TeleopFrame:
    """One recorded control step: what was measured, what was asked, what was commanded.

    ``q``, ``ee_pose`` and ``gripper`` are measured at ``time`` before the step's command;
    ``q_command`` is the joint target the step sent (the action). ``target_pose`` /
    ``target_twist`` are the operator's live input (None when there was none), the twist in
    the axes named by ``twist_frame`` ("world" or "hand").
    """

    time: float
    q: np.ndarray
    q_command: np.ndarray
    ee_pose: np.ndarray
    gripper: float
    target_pose: np.ndarray | None
    target_twist: np.ndarray | None
    state: TeleopState
    twist_frame: str = "world"


@dataclass
class TeleopRecording:
    """Frames loaded from a recording file, with its metadata; iterates like the frame list."""

    frames: list[TeleopFrame]
    metadata: dict[str, Any]

    def __len__(self) -> int:
        return len(self.frames)

    def __iter__(self) -> Iterator[TeleopFrame]:
        return iter(self.frames)

    def __getitem__(self, index: int) -> TeleopFrame:
        return self.frames[index]


@dataclass
class _Inputs:
    """The latest operator requests (guarded by the controller's input lock)."""

    pose: np.ndarray | None = None
    pose_version: int = 0
    twist: np.ndarray | None = None
    twist_frame: str = "world"
    twist_time: float = 0.0
    gripper_request: bool | None = None


class _TwistShaper:
    """Rate limiter of the commanded world twist: its linear and angular parts move toward
    the request with bounded acceleration whose magnitude fades in and out at the jerk
    limit, so starts, stops and direction changes are smooth for a servoed arm."""

    def __init__(self, config: TeleopConfig) -> None:
        self._accel = (config.linear_accel, config.angular_accel)
        self._jerk = (config.linear_jerk, config.angular_jerk)
        self.command = np.zeros(6)
        self._acc = [0.0, 0.0]

    def reset(self) -> None:
        """Standstill."""
        self.command = np.zeros(6)
        self._acc = [0.0, 0.0]

    def advance(self, target: np.ndarray, dt: float) -> np.ndarray:
        """The next commanded twist on the way to ``target``."""
        out = self.command.copy()
        for i, part in enumerate((slice(0, 3), slice(3, 6))):
            gap_vec = target[part] - out[part]
            gap = float(np.linalg.norm(gap_vec))
            if gap == 0.0:
                self._acc[i] = 0.0
                continue
            jerk = self._jerk[i]
            acc = min(self._acc[i] + jerk * dt, self._accel[i], math.sqrt(2.0 * jerk * gap))
            step = min(gap, acc * dt)
            out[part] += gap_vec * (step / gap)
            self._acc[i] = step / dt
        self.command = out
        return out.copy()


class TeleopController:
    """Teleoperates one arm through a SimContext (kinematic or physics) or HardwareContext.

    Call :meth:`activate` to take the arm (``OwnerLevel.TELEOP``: a running trajectory is
    preempted), feed inputs from any thread, and call :meth:`step` once per control period
    from one loop thread. ``checker`` (default: a grasp-aware ``CollisionChecker`` of the
    arm) flags collisions in ALLOW mode and blocks them in REJECT mode. ``clock`` returns
    the time used for the twist timeout (default: the context's simulated time).
    """

    def __init__(
        self,
        arm: Any,
        ctx: Any,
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
        self.arm = arm
        self.ctx = ctx
        self.config = config
        self.name = arm_name_in(ctx, arm)
        if checker is None:
            from mj_manipulator.collision.checker import CollisionChecker

            gm = getattr(ctx, "grasp_manager", None) or getattr(arm, "grasp_manager", None)
            checker = CollisionChecker.for_arm(arm, gm)
        self.checker = checker
        self._gate = CollisionGate(checker)
        self._gate_ready = False
        self._clock = clock if clock is not None else (lambda: float(ctx.time))
        self._controller = CartesianController(arm, config.cartesian)
        self._vmax = np.asarray(arm.config.kinematic_limits.velocity, dtype=float)
        self._lock = threading.Lock()  # guards _inputs, _safety_mode, recording
        self._step_lock = threading.Lock()  # one step at a time
        self._inputs = _Inputs()
        self._safety_mode = config.safety_mode
        self._active = False
        self._suspended = False  # preempted by a higher owner (e.g. a gripper action)
        self._q_cmd = arm.get_joint_positions()
        self._q_goal: np.ndarray | None = None
        self._goal_version = -1
        self._lin_ramp = SpeedRamp(config.linear_accel, config.linear_jerk)
        self._ang_ramp = SpeedRamp(config.angular_accel, config.angular_jerk)
        self._shaper = _TwistShaper(config)
        self._ref: np.ndarray | None = None  # integrated twist reference (drift correction)
        self._last_time: float | None = None
        self._state = TeleopState.IDLE
        self._recording: list[TeleopFrame] | None = None
        gripper = getattr(arm, "gripper", None)
        self._gripper_closed = False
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
    def safety_mode(self) -> SafetyMode:
        """ALLOW (move and flag collisions) or REJECT (never enter a colliding configuration)."""
        return self._safety_mode

    @safety_mode.setter
    def safety_mode(self, mode: SafetyMode) -> None:
        if not isinstance(mode, SafetyMode):
            raise TypeError(f"safety_mode must be a SafetyMode, got {mode!r}")
        with self._lock:
            self._safety_mode = mode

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
        if getattr(self.ctx, "is_estopped", False):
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
            if self._active and not self._suspended and not getattr(self.ctx, "is_estopped", 0):
                self.ctx.step_cartesian(self.name, self._q_cmd, np.zeros_like(self._q_cmd))
            self._active = False
            self._release()
            self._state = TeleopState.IDLE
        logger.info("teleop released %s", self.name)

    def _acquire(self) -> bool:
        ownership = getattr(self.ctx, "ownership", None)
        if ownership is None:
            return True
        return ownership.acquire(self.name, OwnerLevel.TELEOP, self, self._on_preempted)

    def _release(self) -> None:
        ownership = getattr(self.ctx, "ownership", None)
        if ownership is not None:
            ownership.release(self.name, self)

    def _owns_arm(self) -> bool:
        ownership = getattr(self.ctx, "ownership", None)
        if ownership is None:
            return True
        owner = ownership.owner(self.name)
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

    # ------------------------------------------------------------------ inputs (any thread)
    def set_target_pose(self, pose: Any) -> None:
        """Track an EE pose (4x4, world); replaces any twist input."""
        T = validate_pose(pose, "pose").copy()
        with self._lock:
            self._inputs.pose = T
            self._inputs.pose_version += 1
            self._inputs.twist = None

    def set_target_twist(self, twist: Any, frame: str = "world") -> None:
        """Follow a twist [vx, vy, vz, wx, wy, wz] (world or hand axes); replaces a pose target.

        The twist must be renewed within ``config.twist_timeout`` seconds or motion stops.
        """
        v = check.twist(twist).copy()
        if frame not in ("world", "hand"):
            raise ValueError(f"frame must be 'world' or 'hand', got {frame!r}")
        now = self._clock()
        with self._lock:
            self._inputs.twist = v
            self._inputs.twist_frame = frame
            self._inputs.twist_time = now
            self._inputs.pose = None

    def clear_target(self) -> None:
        """Forget every motion input: the arm holds where it is commanded."""
        with self._lock:
            self._inputs.pose = None
            self._inputs.twist = None

    def set_gripper(self, closed: bool) -> None:
        """Ask for the gripper closed (grasp) or open (release); done by the next step()."""
        if not isinstance(closed, (bool, np.bool_)):
            raise TypeError(f"closed must be a bool, got {type(closed).__name__}")
        if getattr(self.arm, "gripper", None) is None:
            raise RuntimeError(f"arm {self.name!r} has no gripper")
        with self._lock:
            self._inputs.gripper_request = bool(closed)

    def toggle_gripper(self) -> None:
        """Ask for the opposite of the last requested gripper state; done by the next step()."""
        if getattr(self.arm, "gripper", None) is None:
            raise RuntimeError(f"arm {self.name!r} has no gripper")
        with self._lock:
            pending = self._inputs.gripper_request
            current = self._gripper_closed if pending is None else pending
            self._inputs.gripper_request = not current

    # ------------------------------------------------------------------ recording
    def start_recording(self) -> None:
        """Start (or restart) collecting one TeleopFrame per step()."""
        with self._lock:
            self._recording = []

    def stop_recording(self) -> list[TeleopFrame]:
        """Stop collecting and return the frames recorded since start_recording()."""
        with self._lock:
            frames, self._recording = self._recording or [], None
        return frames

    @property
    def is_recording(self) -> bool:
        """True while frames are being collected."""
        return self._recording is not None

    def recording_metadata(self) -> dict[str, Any]:
        """Metadata describing this controller, for :func:`save_recording`."""
        return {
            "arm": self.name,
            "joint_names": list(getattr(self.arm.config, "joint_names", [])),
            "control_dt": float(self.ctx.control_dt),
            "safety_mode": self._safety_mode.value,
            "physics": bool(getattr(self.ctx, "physics", False)),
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
        if getattr(self.ctx, "is_estopped", False):
            logger.warning("teleop on %s stopped by the E-stop", self.name)
            self._active = False
            self._release()
            return TeleopState.IDLE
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
        self.ctx.step_cartesian(self.name, q_next, qd)
        self._q_cmd = np.asarray(q_next, dtype=float).copy()
        self._last_time = now
        if frame_record is not None:
            with self._lock:
                if self._recording is not None:
                    self._recording.append(frame_record)
        return state

    def _period(self, now: float) -> float:
        """Seconds this step integrates: one control period, or the elapsed time when a
        background loop ticks the context independently of step()."""
        dt = float(self.ctx.control_dt)
        if getattr(self.ctx, "background_running", False) and self._last_time is not None:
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
        self._ref = None
        self._lin_ramp.reset()
        self._ang_ramp.reset()
        self._shaper.reset()

    def _twist_step(self, twist: np.ndarray, frame: str, dt: float):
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
            self._ref = None
            return self._q_cmd, np.zeros_like(self._q_cmd), TeleopState.TRACKING
        correction = self._drift_correction(T_cmd)
        result = self._controller.step(command + correction, dt, frame="world", q=self._q_cmd)
        qd, scale, _, _ = self._cap_cartesian_speed(
            result.qd, dt, self._linear_cap, self._angular_cap
        )
        if scale < 1.0:
            self._shaper.command = command * scale
        self._advance_reference(command * scale, dt)
        # For a handover to pose input: the pose ramps continue from this speed.
        self._lin_ramp.update(float(np.linalg.norm(command[:3])) * scale, dt)
        self._ang_ramp.update(float(np.linalg.norm(command[3:])) * scale, dt)
        q_next = self._q_cmd + qd * dt
        stuck = result.achieved_fraction < self.config.unreachable_fraction and lin + ang > 0
        return q_next, qd, TeleopState.UNREACHABLE if stuck else TeleopState.TRACKING

    def _drift_correction(self, T_cmd: np.ndarray) -> np.ndarray:
        """Twist pulling the command back onto the integral of the commanded twists.

        The QP's damping and linearisation make a constant twist drift off its line by a
        few tenths of a percent; a small proportional pull toward the reference pose removes
        that. A reference the arm cannot follow (limits, collisions) is re-anchored.
        """
        if self._ref is None:
            self._ref = T_cmd.copy()
            return np.zeros(6)
        err_p = self._ref[:3, 3] - T_cmd[:3, 3]
        err_r = rotation_log(self._ref[:3, :3] @ T_cmd[:3, :3].T)
        if np.linalg.norm(err_p) > _REF_MAX_POS or np.linalg.norm(err_r) > _REF_MAX_ROT:
            self._ref = T_cmd.copy()
            return np.zeros(6)
        return _REF_GAIN * np.concatenate((err_p, err_r))

    def _advance_reference(self, twist: np.ndarray, dt: float) -> None:
        """Move the reference pose by the commanded world twist over ``dt``."""
        ref = self._ref
        ref[:3, 3] += twist[:3] * dt
        ref[:3, :3] = rotation_from_vector(twist[3:] * dt) @ ref[:3, :3]

    def _cap_cartesian_speed(
        self, qd: np.ndarray, dt: float, lin_cap: float, ang_cap: float
    ) -> tuple[np.ndarray, float, float, float]:
        """Scale ``qd`` so the EE's finite displacement over ``dt`` respects the caps.

        Returns the scaled ``qd``, the factor applied and the resulting linear and angular
        EE speeds.
        """
        T0 = self.arm.forward_kinematics(self._q_cmd)
        scale = 1.0
        for _ in range(3):
            T1 = self.arm.forward_kinematics(self._q_cmd + qd * (scale * dt))
            v = float(np.linalg.norm(T1[:3, 3] - T0[:3, 3])) / dt
            w = float(np.linalg.norm(rotation_log(T1[:3, :3] @ T0[:3, :3].T))) / dt
            ratio = 1.0
            if v > lin_cap:
                ratio = min(ratio, lin_cap / v)
            if w > ang_cap:
                ratio = min(ratio, ang_cap / w)
            if ratio >= 1.0:
                return qd * scale, scale, v, w
            scale *= ratio * (1.0 - 1e-6)
            v, w = v * ratio, w * ratio
        return qd * scale, scale, min(v, lin_cap), min(w, ang_cap)

    # ------------------------------------------------------------------ pose input
    def _solve_goal(self, pose: np.ndarray) -> np.ndarray | None:
        """IK for ``pose`` seeded from the command: local Newton first, then the nearest
        analytic solution inside the limits."""
        q = local_ik(self.arm, pose, self._q_cmd, iterations=30)
        if q is not None and self.arm.within_limits(q):
            return q
        solver = getattr(self.arm, "ik_solver", None)
        if solver is not None:
            solutions = solver.solve_valid(pose, self._q_cmd)
            if solutions:
                return np.asarray(solutions[0], dtype=float)
        return None

    def _pose_step(self, pose: np.ndarray, version: int, dt: float):
        """IK goal for a new target, then one speed-limited joint step toward it."""
        self._ref = None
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
        qd, _, v, w = self._cap_cartesian_speed(delta * (s / dt), dt, lin_cap, ang_cap)
        self._lin_ramp.update(v, dt)
        self._ang_ramp.update(w, dt)
        self._shaper.command = self.arm.get_jacobian(self._q_cmd) @ qd  # for a twist handover
        q_next = self._q_cmd + qd * dt
        return q_next, qd, TeleopState.TRACKING

    # ------------------------------------------------------------------ safety
    def _apply_safety(self, q_prev, q_next, qd, state: TeleopState, mode: SafetyMode):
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
    def _make_frame(self, q_meas, q_next, pose, twist, frame, state) -> TeleopFrame:
        gripper = getattr(self.arm, "gripper", None)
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


# ---------------------------------------------------------------------------- files
def frames_to_arrays(frames: Sequence[TeleopFrame], dof: int | None = None) -> dict[str, Any]:
    """The recording arrays (see :func:`save_recording`) of a list of frames."""
    n = len(frames)
    if dof is None:
        dof = len(frames[0].q) if n else 0
    out = {
        "t": np.array([f.time for f in frames], dtype=float).reshape(n),
        "q": np.array([f.q for f in frames], dtype=float).reshape(n, dof),
        "q_command": np.array([f.q_command for f in frames], dtype=float).reshape(n, dof),
        "ee_pose": np.array([f.ee_pose for f in frames], dtype=float).reshape(n, 4, 4),
        "gripper": np.array([f.gripper for f in frames], dtype=float).reshape(n),
        "target_pose": np.full((n, 4, 4), np.nan),
        "target_twist": np.full((n, 6), np.nan),
        "twist_in_hand": np.array([f.twist_frame == "hand" for f in frames], dtype=bool),
        "state": np.array([int(f.state) for f in frames], dtype=np.int8).reshape(n),
    }
    for i, f in enumerate(frames):
        if f.target_pose is not None:
            out["target_pose"][i] = f.target_pose
        if f.target_twist is not None:
            out["target_twist"][i] = f.target_twist
    return out


def save_recording(
    frames: Sequence[TeleopFrame], path: str | Path, *, metadata: dict[str, Any] | None = None
) -> Path:
    """Write frames to a compressed ``.npz`` that numpy alone can read; returns the path.

    Arrays: ``t`` (N,), ``q`` (N, dof), ``q_command`` (N, dof), ``ee_pose`` (N, 4, 4),
    ``gripper`` (N,), ``target_pose`` (N, 4, 4, NaN when none), ``target_twist`` (N, 6,
    NaN when none), ``twist_in_hand`` (N,) bool (the twist is in hand axes), ``state`` (N,)
    int8 codes of :class:`TeleopState`, and ``metadata``: a
    JSON string (``json.loads(str(npz["metadata"]))``) with the format name and version,
    the state code names and whatever ``metadata`` adds (e.g.
    :meth:`TeleopController.recording_metadata`).
    """
    frames = list(frames)
    for i, f in enumerate(frames):
        if not isinstance(f, TeleopFrame):
            raise TypeError(f"frames[{i}] must be a TeleopFrame, got {type(f).__name__}")
    user = dict(metadata or {})
    dof = len(frames[0].q) if frames else len(user.get("joint_names", []))
    arrays = frames_to_arrays(frames, dof)
    meta = {
        **user,
        "format": RECORDING_FORMAT,
        "version": RECORDING_VERSION,
        "frames": len(frames),
        "dof": dof,
        "state_codes": {str(int(s)): s.name for s in TeleopState},
        "saved_at": _time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    try:
        text = json.dumps(meta)
    except TypeError as exc:
        raise TypeError(f"metadata must be JSON-serialisable: {exc}") from exc
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, metadata=np.array(text), **arrays)
    logger.info("saved %d teleop frames to %s", len(frames), path)
    return path


def load_recording(path: str | Path) -> TeleopRecording:
    """Read a file written by :func:`save_recording` back into frames and metadata."""
    path = Path(path)
    with np.load(path, allow_pickle=False) as npz:
        missing = [k for k in (*_RECORDING_ARRAYS, "metadata") if k not in npz.files]
        if missing:
            raise ValueError(f"{path} is not a teleop recording (missing arrays {missing})")
        metadata = json.loads(str(npz["metadata"]))
        if metadata.get("format") != RECORDING_FORMAT:
            raise ValueError(f"{path} has format {metadata.get('format')!r}, not a recording")
        arrays = {k: npz[k] for k in _RECORDING_ARRAYS}
    frames = []
    for i in range(arrays["t"].shape[0]):
        pose = arrays["target_pose"][i]
        twist = arrays["target_twist"][i]
        frames.append(
            TeleopFrame(
                time=float(arrays["t"][i]),
                q=arrays["q"][i].copy(),
                q_command=arrays["q_command"][i].copy(),
                ee_pose=arrays["ee_pose"][i].copy(),
                gripper=float(arrays["gripper"][i]),
                target_pose=None if np.isnan(pose).any() else pose.copy(),
                target_twist=None if np.isnan(twist).any() else twist.copy(),
                state=TeleopState(int(arrays["state"][i])),
                twist_frame="hand" if arrays["twist_in_hand"][i] else "world",
            )
        )
    return TeleopRecording(frames, metadata)

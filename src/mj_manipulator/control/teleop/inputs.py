"""The thread-safe request side of teleop: operator inputs, gripper requests, recording."""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from mj_manipulator.control.cartesian import FRAMES
from mj_manipulator.control.teleop.config import SafetyMode
from mj_manipulator.control.teleop.recording import TeleopFrame
from mj_manipulator.core import validation as check
from mj_manipulator.core.transforms import validate_pose

if TYPE_CHECKING:  # pragma: no cover
    from mj_manipulator.model.arm import Arm


@dataclass
class _Inputs:
    """The latest operator requests (guarded by the controller's input lock)."""

    pose: np.ndarray | None = None
    pose_version: int = 0
    twist: np.ndarray | None = None
    twist_frame: str = "world"
    twist_time: float = 0.0
    gripper_request: bool | None = None


class TeleopInputs:
    """Requests any thread may make of a :class:`TeleopController`, stored under one lock.

    Device callbacks call these methods; the controller's loop thread reads the latest
    requests once per step. The same lock guards the safety mode and the recording.
    """

    def __init__(
        self, arm: Arm, name: str, clock: Callable[[], float], safety_mode: SafetyMode
    ) -> None:
        self.arm = arm
        self.name = name
        self._clock = clock
        self._lock = threading.Lock()  # guards _inputs, _safety_mode, recording
        self._inputs = _Inputs()
        self._safety_mode = safety_mode
        self._recording: list[TeleopFrame] | None = None
        self._gripper_closed = False

    # ------------------------------------------------------------------ safety mode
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

    # ------------------------------------------------------------------ motion inputs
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
        frame = check.choice(frame, "frame", FRAMES)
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

    # ------------------------------------------------------------------ gripper
    def set_gripper(self, closed: bool) -> None:
        """Ask for the gripper closed (grasp) or open (release); done by the next step()."""
        if not isinstance(closed, (bool, np.bool_)):
            raise TypeError(f"closed must be a bool, got {type(closed).__name__}")
        if self.arm.gripper is None:
            raise RuntimeError(f"arm {self.name!r} has no gripper")
        with self._lock:
            self._inputs.gripper_request = bool(closed)

    def toggle_gripper(self) -> None:
        """Ask for the opposite of the last requested gripper state; done by the next step()."""
        if self.arm.gripper is None:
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

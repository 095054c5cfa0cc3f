"""The driver interface a real robot implements for ``HardwareContext`` (``RobotDriver``).

Besides the six methods, a driver may offer ``read_object_poses()`` (perception: world
poses of known objects) and a ``connected`` flag or method (False makes the context fault).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np


@dataclass
class GripperReading:
    """What a gripper reports: closing fraction (0 open, 1 closed), motion and object detection."""

    position: float
    moving: bool
    object_detected: bool


@runtime_checkable
class RobotDriver(Protocol):
    """The minimum a robot needs to offer: joint commands and state, gripper, wrench."""

    def send_joint_command(self, name: str, q: np.ndarray, qd: np.ndarray) -> None:
        """Command joint positions and feed-forward velocities for one arm or entity."""
        ...

    def read_joint_state(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Measured (positions, velocities) of one arm or entity."""
        ...

    def command_gripper(self, name: str, fraction: float) -> None:
        """Command an arm's gripper to a closing fraction in [0, 1]."""
        ...

    def read_gripper(self, name: str) -> GripperReading:
        """The arm's gripper state."""
        ...

    def read_wrench(self, name: str) -> np.ndarray | None:
        """Wrist wrench [fx, fy, fz, tx, ty, tz], or None without a sensor."""
        ...

    def wait_for_cycle(self, dt: float) -> None:
        """Block until the next control cycle (a real driver paces to its controller)."""
        ...

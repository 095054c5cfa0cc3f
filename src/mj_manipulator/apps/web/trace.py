"""Kinematics on the viewer's own scratch data, and the end-effector trace of a trajectory.

The viewer thread must never touch the live ``MjData`` (the loop owns it) nor an arm's
own scratch data (its planner uses it), so :class:`ViewerKinematics` keeps a private
``MjData`` and computes end-effector poses from copied ``qpos``. :class:`TrajectoryPreview`
is a SimContext trajectory listener: it only stores the trajectory it is told about; the
viewer thread then draws the end effector's path through it as a polyline.
"""

from __future__ import annotations

import threading
from typing import Any

import mujoco
import numpy as np

TRACE_RGB = (255, 140, 0)
TRACE_NAME = "/trajectory_trace"
#: Samples of a trajectory turned into trace points (longer ones are subsampled).
MAX_TRACE_POINTS = 200


class ViewerKinematics:
    """Forward kinematics of arms on a private ``MjData`` (safe off the loop thread)."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        self._scratch = mujoco.MjData(model)

    def site_pose(
        self, qpos: np.ndarray, site: int, tcp_offset: np.ndarray | None = None
    ) -> np.ndarray:
        """World pose (4x4) of ``site`` (times ``tcp_offset``) at the configuration ``qpos``."""
        self._scratch.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, self._scratch)
        return self._read_site(site, tcp_offset)

    def _read_site(self, site: int, tcp_offset: np.ndarray | None) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self._scratch.site_xmat[site].reshape(3, 3)
        T[:3, 3] = self._scratch.site_xpos[site]
        return T if tcp_offset is None else T @ tcp_offset

    def ee_pose(self, arm: Any, qpos: np.ndarray) -> np.ndarray:
        """End-effector pose of ``arm`` (an Arm) at the full configuration ``qpos``."""
        return self.site_pose(qpos, int(arm.ee_site_id), _tcp(arm))

    def ee_path(self, arm: Any, qpos: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """(N, 3) end-effector positions along joint ``positions`` of ``arm`` (others: ``qpos``)."""
        positions = np.asarray(positions, dtype=float)
        if len(positions) > MAX_TRACE_POINTS:
            keep = np.linspace(0, len(positions) - 1, MAX_TRACE_POINTS).round().astype(int)
            positions = positions[keep]
        site, tcp = int(arm.ee_site_id), _tcp(arm)
        indices = np.asarray(arm.joint_qpos_indices, dtype=int)
        self._scratch.qpos[:] = qpos
        out = np.empty((len(positions), 3))
        for k, q in enumerate(positions):
            self._scratch.qpos[indices] = q
            mujoco.mj_kinematics(self.model, self._scratch)
            out[k] = self._read_site(site, tcp)[:3, 3]
        return out


def _tcp(arm: Any) -> np.ndarray | None:
    config = getattr(arm, "config", None)
    offset = getattr(config, "tcp_offset", None)
    return None if offset is None else np.asarray(offset, dtype=float)


def polyline_segments(points: np.ndarray) -> np.ndarray:
    """(N-1, 2, 3) line segments joining consecutive ``points``."""
    points = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    return np.stack([points[:-1], points[1:]], axis=1)


class TrajectoryPreview:
    """Remembers the latest trajectory a context is about to run and draws its EE path.

    Register :meth:`listener` with ``ctx.add_trajectory_listener``; call :meth:`draw` from
    the viewer thread. ``arms`` maps names to Arms (entities without an EE are ignored).
    """

    def __init__(self, scene: Any, arms: dict[str, Any], kinematics: ViewerKinematics) -> None:
        self.scene = scene
        self.arms = arms
        self.kinematics = kinematics
        self._lock = threading.Lock()
        self._pending: tuple[str, np.ndarray] | None = None
        self._handle: Any | None = None
        self.count = 0
        self.last_arm: str | None = None
        self.last_points: np.ndarray | None = None

    def listener(self, name: str, trajectory: Any) -> None:
        """Trajectory listener: keep a copy of the joint samples (cheap, any thread)."""
        if name not in self.arms or not hasattr(self.arms[name], "ee_site_id"):
            return
        positions = np.array(trajectory.positions, dtype=float)
        with self._lock:
            self._pending = (name, positions)
            self.count += 1

    def draw(self, qpos: np.ndarray) -> bool:
        """Draw the trace of a trajectory received since the last call; True if one was."""
        with self._lock:
            pending, self._pending = self._pending, None
        if pending is None:
            return False
        name, positions = pending
        points = self.kinematics.ee_path(self.arms[name], qpos, positions)
        self.last_arm, self.last_points = name, points
        if len(points) < 2:
            return False
        self._handle = self.scene.add_line_segments(
            TRACE_NAME,
            polyline_segments(points),
            TRACE_RGB,
            thickness=3.0,
            thickness_units="screen",
        )
        return True

    def clear(self) -> None:
        """Remove the drawn trace."""
        if self._handle is not None:
            self._handle.remove()
            self._handle = None

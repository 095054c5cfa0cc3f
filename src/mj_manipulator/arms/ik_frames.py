"""Frames for IK solvers: cheap pose validation and world -> arm-base target conversion.

IK solvers work in the arm's base-body frame on the pose of the EE *site*, while callers
give the EE pose in the world frame including the arm's ``tcp_offset`` (the
``Arm.get_ee_pose`` convention). :class:`BaseFrameTarget` does that conversion, reading
the base body's live world pose on every call so a moving base is handled.
"""

from __future__ import annotations

import mujoco
import numpy as np

from mj_manipulator.core.transforms import validate_pose

#: Fast pose validation used at IK entry points (the same function as validate_pose).
check_pose = validate_pose


def check_configuration(q, dof: int, name: str = "q_init") -> np.ndarray:
    """Return ``q`` as a finite float vector of length ``dof`` or raise naming ``name``."""
    if q is None or isinstance(q, (str, bytes)):
        raise TypeError(f"{name} must be an array of {dof} joint values")
    arr = np.asarray(q, dtype=float)
    if arr.shape != (dof,):
        raise ValueError(f"{name} must have shape ({dof},), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} contains NaN or inf: {arr}")
    return arr


def check_rigid_offset(offset, name: str = "tcp_offset") -> np.ndarray | None:
    """Validate an optional 4x4 rigid offset; returns it as a float array or None."""
    if offset is None:
        return None
    return check_pose(offset, name).copy()


class BaseFrameTarget:
    """Converts world-frame EE targets into site targets in an arm's base-body frame."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        base_body_id: int,
        tcp_offset: np.ndarray | None = None,
    ) -> None:
        if not 0 <= int(base_body_id) < model.nbody:
            raise ValueError(f"base_body_id must be in [0, {model.nbody}), got {base_body_id}")
        self.model = model
        self.data = data
        self.base_body_id = int(base_body_id)
        tcp = check_rigid_offset(tcp_offset)
        self.tcp_offset = tcp
        if tcp is None:
            self._tcp_inv = None
        else:
            inv = np.eye(4)
            inv[:3, :3] = tcp[:3, :3].T
            inv[:3, 3] = -tcp[:3, :3].T @ tcp[:3, 3]
            self._tcp_inv = inv
        # views into the live data (MjData arrays are never reallocated)
        self._base_xmat = data.xmat[self.base_body_id]
        self._base_xpos = data.xpos[self.base_body_id]
        self._cached_key = (b"", b"")
        self._cached_world_to_base = np.eye(4)

    def world_to_base(self) -> np.ndarray:
        """Inverse of the base body's live world pose (a new 4x4)."""
        R = self._base_xmat.reshape(3, 3)
        out = np.eye(4)
        out[:3, :3] = R.T
        out[:3, 3] = -(R.T @ self._base_xpos)
        return out

    def base_key(self) -> tuple[bytes, bytes]:
        """The base body's live world rotation and position as bytes: equal keys, same pose."""
        return self._base_xmat.tobytes(), self._base_xpos.tobytes()

    def site_in_base(self, pose_world: np.ndarray) -> np.ndarray:
        """EE site pose in the base frame for a world EE pose (``tcp_offset`` removed)."""
        key = self.base_key()
        if key != self._cached_key:  # the base moved, or first call
            self._cached_world_to_base = self.world_to_base()
            self._cached_key = key
        T = self._cached_world_to_base @ pose_world
        if self._tcp_inv is not None:
            T = T @ self._tcp_inv
        return T

"""Frames for IK solvers: cheap pose validation and world -> arm-base target conversion.

IK solvers work in the arm's base-body frame on the pose of the EE *site*, while callers
give the EE pose in the world frame including the arm's ``tcp_offset`` (the
``Arm.get_ee_pose`` convention). :class:`BaseFrameTarget` does that conversion, reading
the base body's live world pose on every call so a moving base is handled.
"""

from __future__ import annotations

import mujoco
import numpy as np

from mj_manipulator.core.transforms import make_pose, pose_inverse, validate_pose
from mj_manipulator.core.validation import vector

#: Fast pose validation used at IK entry points (the same function as validate_pose).
check_pose = validate_pose


def check_configuration(q, dof: int, name: str = "q_init") -> np.ndarray:
    """Return ``q`` as a finite float vector of length ``dof`` or raise naming ``name``."""
    return vector(q, name, dof)


def check_joint_limits(joint_limits, dof: int) -> tuple[np.ndarray, np.ndarray]:
    """``(lower, upper)`` as two float vectors of length ``dof``, or a ValueError."""
    lower, upper = (np.asarray(a, dtype=float).reshape(-1) for a in joint_limits)
    if lower.shape != (dof,) or upper.shape != (dof,):
        raise ValueError(
            f"joint_limits must be (lower, upper) arrays of length {dof}, got "
            f"{lower.shape} and {upper.shape}"
        )
    return lower, upper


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
        self._tcp_inv = None if tcp is None else pose_inverse(tcp)
        # views into the live data (MjData arrays are never reallocated)
        self._base_xmat = data.xmat[self.base_body_id]
        self._base_xpos = data.xpos[self.base_body_id]
        self._cached_key = (b"", b"")
        self._cached_world_to_base = np.eye(4)

    def world_to_base(self) -> np.ndarray:
        """Inverse of the base body's live world pose (a new 4x4)."""
        return pose_inverse(make_pose(self._base_xmat, self._base_xpos))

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

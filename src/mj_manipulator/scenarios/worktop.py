"""The worktop: the flat surface a robot offers for scattering objects.

The *worktop frame* has its origin at the centre of the surface, z along the surface
normal (up) and z = 0 on the surface itself. By convention x points away from the robot
and y to the robot's left, so a scenario written for one robot makes sense on another.
Scenario files give fixture positions in this frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from mj_manipulator.core.transforms import make_pose, pose_inverse, validate_pose


def _frozen(array: np.ndarray) -> np.ndarray:
    out = np.array(array, dtype=float, copy=True)
    out.flags.writeable = False
    return out


@dataclass(frozen=True, eq=False)
class WorktopPose:
    """World pose of the worktop surface centre plus its usable size and edge margin.

    ``pose`` is the 4x4 world pose of the worktop frame (origin at the surface centre,
    z up, z = 0 on the surface). ``size`` is the full (x, y) extent of the surface in
    metres. Objects are kept at least ``margin`` metres inside the edges.
    """

    pose: np.ndarray
    size: tuple[float, float]
    margin: float = 0.03

    def __post_init__(self) -> None:
        object.__setattr__(self, "pose", _frozen(validate_pose(self.pose, "pose")))
        size = tuple(float(s) for s in np.asarray(self.size, dtype=float).reshape(-1))
        if len(size) != 2 or not all(math.isfinite(s) and s > 0 for s in size):
            raise ValueError(f"size must be two positive extents (x, y) in metres, got {self.size}")
        object.__setattr__(self, "size", size)
        margin = float(self.margin)
        if not math.isfinite(margin) or margin < 0 or 2 * margin >= min(size):
            raise ValueError(
                f"margin must be >= 0 and less than half the smaller side {min(size) / 2:.3f} m, "
                f"got {self.margin}"
            )
        object.__setattr__(self, "margin", margin)

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_box_geom(
        cls, model: mujoco.MjModel, data: mujoco.MjData, geom: str | int, margin: float = 0.03
    ) -> WorktopPose:
        """Worktop on the top (+z) face of a box geom, using the geom's current world pose."""
        geom_id = model.geom(geom).id if isinstance(geom, str) else int(geom)
        if not 0 <= geom_id < model.ngeom:
            raise ValueError(f"geom id must be in [0, {model.ngeom}), got {geom}")
        if model.geom_type[geom_id] != mujoco.mjtGeom.mjGEOM_BOX:
            raise ValueError(f"geom {geom!r} is not a box; the worktop needs a flat box top")
        half = model.geom_size[geom_id]
        R = data.geom_xmat[geom_id].reshape(3, 3)
        top_centre = data.geom_xpos[geom_id] + R[:, 2] * half[2]
        return cls(make_pose(R, top_centre), (2 * half[0], 2 * half[1]), margin)

    @classmethod
    def from_object(cls, env, name: str, margin: float = 0.03) -> WorktopPose:
        """Worktop on the top face of a box-shaped catalog object in ``env`` (``worktop_0``)."""
        object_type = env.object_type(name)
        if object_type.shape != "box" or object_type.is_container:
            raise ValueError(f"name {name!r} is a {object_type.shape}; a worktop needs a solid box")
        T_world_object = env.get_object_pose(name)
        pose = T_world_object @ make_pose(translation=[0.0, 0.0, object_type.height])
        return cls(pose, object_type.size[:2], margin)

    # ------------------------------------------------------------------ geometry

    @property
    def height(self) -> float:
        """World z of the surface centre."""
        return float(self.pose[2, 3])

    @property
    def half_extents(self) -> tuple[float, float]:
        """Half sizes (x, y) of the surface."""
        return (self.size[0] / 2, self.size[1] / 2)

    @property
    def usable_half_extents(self) -> tuple[float, float]:
        """Half sizes (x, y) of the region left after the edge margin."""
        return (self.size[0] / 2 - self.margin, self.size[1] / 2 - self.margin)

    def to_world(self, pose_worktop) -> np.ndarray:
        """World pose (4x4) of a pose given in the worktop frame."""
        return self.pose @ validate_pose(pose_worktop, "pose_worktop")

    def to_worktop(self, pose_world) -> np.ndarray:
        """Worktop-frame pose (4x4) of a world pose."""
        return pose_inverse(self.pose) @ validate_pose(pose_world, "pose_world")

    def point_to_worktop(self, point_world) -> np.ndarray:
        """Worktop-frame coordinates of a world point (3,)."""
        p = np.asarray(point_world, dtype=float).reshape(3)
        return self.pose[:3, :3].T @ (p - self.pose[:3, 3])

    def point_to_world(self, point_worktop) -> np.ndarray:
        """World coordinates of a worktop-frame point (3,)."""
        p = np.asarray(point_worktop, dtype=float).reshape(3)
        return self.pose[:3, :3] @ p + self.pose[:3, 3]

    def __repr__(self) -> str:
        x, y, z = self.pose[:3, 3]
        return (
            f"WorktopPose(centre=({x:.3f}, {y:.3f}, {z:.3f}), "
            f"size=({self.size[0]:.3f}, {self.size[1]:.3f}), margin={self.margin:.3f})"
        )

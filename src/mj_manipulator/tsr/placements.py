"""Placement regions: TSRs on the OBJECT pose for resting it on a surface or dropping it into a
container, and the conversion to end-effector TSRs for a held object.

Conventions. ``surface_pose`` is a frame at the centre of a horizontal rectangular top face with
z pointing up (out of the surface); ``surface_half_extents`` are the face's half sizes along
that frame's x and y. ``container_pose`` is a container frame with z up; its opening is the
rectangle ±``inner_half_extents`` (inner walls) around the frame's z axis, ``rim_height``
above the frame's origin. Every region leaves the yaw about the vertical free, so footprints
are bounded by a circle (``radius``) around the object's origin.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mj_manipulator.core.transforms import make_pose, skew, validate_pose, validate_rotation
from mj_manipulator.core.validation import non_negative, number, positive, positive_vector
from mj_manipulator.tsr.core import TSR

__all__ = [
    "RestingPose",
    "box_resting_poses",
    "cylinder_resting_poses",
    "drop_zone",
    "object_tsr_to_ee_tsr",
    "sphere_resting_poses",
    "stable_placements",
]

logger = logging.getLogger(__name__)

_HORIZONTAL_TOL = 1e-3


@dataclass(frozen=True, eq=False)
class RestingPose:
    """One way an object can rest on a horizontal plane.

    ``rotation`` is the object's orientation in the surface frame at zero yaw, ``height`` the
    height of the object's origin above the plane, ``radius`` the horizontal radius (about the
    origin) of the object's footprint in that orientation.
    """

    rotation: np.ndarray
    height: float
    radius: float
    name: str = ""

    def __post_init__(self) -> None:
        R = validate_rotation(self.rotation, "rotation").copy()
        R.setflags(write=False)
        object.__setattr__(self, "rotation", R)
        for attr in ("height", "radius"):
            object.__setattr__(self, attr, non_negative(getattr(self, attr), attr))


def _range(value, name: str) -> tuple[float, float]:
    """A number (fixed) or an ordered (low, high) pair of non-negative numbers."""
    if np.ndim(value) == 0:
        v = non_negative(value, name)
        return v, v
    lo, hi = (non_negative(x, name) for x in value)
    if lo > hi:
        raise ValueError(f"{name} must be a number >= 0 or a (low, high) pair, got {value!r}")
    return lo, hi


def _warn_if_tilted(pose: np.ndarray, name: str) -> None:
    if pose[2, 2] < 1.0 - _HORIZONTAL_TOL:
        logger.warning("%s z axis is not vertical (z·up = %.4f)", name, pose[2, 2])


def _rotation_putting_down(axis: int, sign: float) -> np.ndarray:
    """Object rotation (in a z-up frame) that turns object axis ``sign·e_axis`` to point down."""
    down_local = np.zeros(3)
    down_local[axis] = sign
    target = np.array([0.0, 0.0, -1.0])
    v = np.cross(down_local, target)
    c = float(down_local @ target)
    if np.linalg.norm(v) < 1e-12:
        if c > 0:
            return np.eye(3)
        # Opposite: half turn about an axis perpendicular to the local axis.
        perp = np.eye(3)[(axis + 1) % 3]
        return 2.0 * np.outer(perp, perp) - np.eye(3)
    K = skew(v)
    return np.eye(3) + K + K @ K / (1.0 + c)


def box_resting_poses(half_extents) -> list[RestingPose]:
    """The six face-down resting poses of a box with ``half_extents`` (x, y, z)."""
    h = positive_vector(half_extents, "half_extents", 3)
    poses = []
    for axis in range(3):
        others = [k for k in range(3) if k != axis]
        radius = float(np.hypot(h[others[0]], h[others[1]]))
        for sign, tag in ((-1.0, "-"), (1.0, "+")):
            name = f"{tag}{'xyz'[axis]}_down"
            poses.append(RestingPose(_rotation_putting_down(axis, sign), h[axis], radius, name))
    return poses


def cylinder_resting_poses(radius: float, height: float) -> list[RestingPose]:
    """Upright and upside-down resting poses of a cylinder (axis along object z)."""
    r = positive(radius, "radius")
    h = positive(height, "height")
    return [
        RestingPose(np.eye(3), h / 2, r, "upright"),
        RestingPose(_rotation_putting_down(2, 1.0), h / 2, r, "upside_down"),
    ]


def sphere_resting_poses(radius: float) -> list[RestingPose]:
    """The resting pose of a sphere (orientation kept as given)."""
    r = positive(radius, "radius")
    return [RestingPose(np.eye(3), r, r, "sphere")]


def stable_placements(
    surface_pose,
    surface_half_extents,
    resting_poses: Sequence[RestingPose] | RestingPose,
    *,
    margin: float = 0.0,
    clearance: float | tuple[float, float] = 0.0,
) -> list[TSR]:
    """Object-pose TSRs for resting an object on a rectangular horizontal surface.

    One TSR per resting pose whose footprint fits: position anywhere that keeps the footprint
    circle ``margin`` inside the surface edge, free yaw, origin ``height + clearance`` above
    the surface (``clearance`` a number or a (low, high) range, e.g. to release just above it).
    Resting poses that do not fit are skipped (logged).
    """
    T_surface = validate_pose(surface_pose, "surface_pose")
    _warn_if_tilted(T_surface, "surface_pose")
    half = positive_vector(surface_half_extents, "surface_half_extents", 2)
    margin = non_negative(margin, "margin")
    c_lo, c_hi = _range(clearance, "clearance")
    if isinstance(resting_poses, RestingPose):
        resting_poses = [resting_poses]
    tsrs = []
    for rest in resting_poses:
        if not isinstance(rest, RestingPose):
            raise TypeError(f"resting_poses must hold RestingPose, got {type(rest).__name__}")
        room = half - margin - rest.radius
        if np.any(room < 0.0):
            logger.info("resting pose %r (radius %.4f) does not fit", rest.name, rest.radius)
            continue
        Tw_e = make_pose(rest.rotation)
        Bw = np.zeros((6, 2))
        Bw[0] = (-room[0], room[0])
        Bw[1] = (-room[1], room[1])
        Bw[2] = (rest.height + c_lo, rest.height + c_hi)
        Bw[5] = (-np.pi, np.pi)
        tsrs.append(TSR(T_surface, Tw_e, Bw))
    return tsrs


def drop_zone(
    container_pose,
    inner_half_extents,
    rim_height: float,
    *,
    object_radius: float,
    object_bottom: float = 0.0,
    clearance: float | tuple[float, float] = (0.02, 0.05),
    margin: float = 0.0,
    object_rotation=None,
) -> list[TSR]:
    """Object-pose TSRs for releasing an object above a container opening so it falls inside.

    The object's origin stays ``object_radius + margin`` inside the inner walls horizontally, and
    its lowest point (``object_bottom`` below its origin) between ``clearance`` low and high
    above the rim. Free yaw; ``object_rotation`` (default upright, identity) is the object's
    orientation in the container frame. Returns an empty list (logged) if the object cannot fit.
    """
    T_container = validate_pose(container_pose, "container_pose")
    _warn_if_tilted(T_container, "container_pose")
    half = positive_vector(inner_half_extents, "inner_half_extents", 2)
    rim = number(rim_height, "rim_height")
    radius = non_negative(object_radius, "object_radius")
    bottom = non_negative(object_bottom, "object_bottom")
    margin = non_negative(margin, "margin")
    c_lo, c_hi = _range(clearance, "clearance")
    room = half - radius - margin
    if np.any(room < 0.0):
        logger.info("object radius %.4f does not fit the opening %s", radius, half.tolist())
        return []
    Tw_e = np.eye(4)
    if object_rotation is not None:
        Tw_e[:3, :3] = validate_rotation(object_rotation, "object_rotation")
    Bw = np.zeros((6, 2))
    Bw[0] = (-room[0], room[0])
    Bw[1] = (-room[1], room[1])
    Bw[2] = (rim + c_lo + bottom, rim + c_hi + bottom)
    Bw[5] = (-np.pi, np.pi)
    return [TSR(T_container, Tw_e, Bw)]


def object_tsr_to_ee_tsr(object_tsr: TSR, T_object_ee) -> TSR:
    """End-effector TSR for a held object: ``T_world_ee = T_world_object @ T_object_ee``.

    The displacement bounds and the TSR frame are unchanged (``Tw_e ← Tw_e @ T_object_ee``), so
    an end-effector pose is in the result exactly when the object it carries is in
    ``object_tsr``, at the same distance.
    """
    if not isinstance(object_tsr, TSR):
        raise TypeError(f"object_tsr must be a TSR, got {type(object_tsr).__name__}")
    return object_tsr.with_end_effector_offset(validate_pose(T_object_ee, "T_object_ee"))

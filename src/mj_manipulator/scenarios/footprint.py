"""Footprints: the regions objects occupy on the worktop plane (worktop frame, metres).

A footprint is either a disc (cylinders, spheres) or a rectangle rotated by a yaw angle
(boxes). :meth:`Footprint.distance` is the exact gap between two footprints: positive when
they are apart, zero when touching, negative when they overlap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mj_manipulator.world.objects import ObjectType, get_object_type

_UPRIGHT_TOL = 1e-6


@dataclass(frozen=True)
class Footprint:
    """A disc (``radius``) or a yawed rectangle (``half_extents``) centred at ``center``.

    Coordinates are (x, y) in the worktop frame. Exactly one of ``radius`` and
    ``half_extents`` is set; build them with :meth:`disc` and :meth:`rectangle`.
    """

    center: tuple[float, float]
    radius: float | None = None
    half_extents: tuple[float, float] | None = None
    yaw: float = 0.0

    def __post_init__(self) -> None:
        center = tuple(float(c) for c in np.asarray(self.center, dtype=float).reshape(-1))
        if len(center) != 2 or not all(math.isfinite(c) for c in center):
            raise ValueError(f"center must be two finite numbers (x, y), got {self.center}")
        object.__setattr__(self, "center", center)
        if (self.radius is None) == (self.half_extents is None):
            raise ValueError("give exactly one of radius (disc) or half_extents (rectangle)")
        if self.radius is not None:
            if not (math.isfinite(self.radius) and self.radius > 0):
                raise ValueError(f"radius must be positive, got {self.radius}")
            object.__setattr__(self, "radius", float(self.radius))
        else:
            half = tuple(float(h) for h in np.asarray(self.half_extents, dtype=float).reshape(-1))
            if len(half) != 2 or not all(math.isfinite(h) and h > 0 for h in half):
                raise ValueError(f"half_extents must be two positive numbers, got {half}")
            object.__setattr__(self, "half_extents", half)
        object.__setattr__(self, "yaw", float(self.yaw))

    @classmethod
    def disc(cls, center, radius: float) -> Footprint:
        """A disc of ``radius`` around ``center``."""
        return cls(center=center, radius=radius)

    @classmethod
    def rectangle(cls, center, half_extents, yaw: float = 0.0) -> Footprint:
        """A rectangle with ``half_extents`` (x, y) turned by ``yaw`` about its centre."""
        return cls(center=center, half_extents=half_extents, yaw=yaw)

    @property
    def is_disc(self) -> bool:
        """True for discs, False for rectangles."""
        return self.radius is not None

    def _rectangle_half_extents(self) -> tuple[float, float]:
        """(hx, hy) of a rectangle; ValueError for a disc."""
        if self.half_extents is None:
            raise ValueError("a disc has no half extents")
        return self.half_extents

    @property
    def area(self) -> float:
        """Area in square metres."""
        if self.radius is not None:
            return math.pi * self.radius**2
        hx, hy = self._rectangle_half_extents()
        return 4.0 * hx * hy

    @property
    def bounding_radius(self) -> float:
        """Radius of the smallest disc around ``center`` that covers the footprint."""
        if self.radius is not None:
            return self.radius
        return math.hypot(*self._rectangle_half_extents())

    def corners(self) -> np.ndarray:
        """The four corners (4, 2) of a rectangle, counter-clockwise."""
        if self.is_disc:
            raise ValueError("a disc has no corners")
        hx, hy = self._rectangle_half_extents()
        local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
        return local @ _rotation_2d(self.yaw).T + np.asarray(self.center)

    def distance(self, other: Footprint) -> float:
        """Gap to ``other``: > 0 apart, 0 touching, < 0 overlapping (exact for both shapes)."""
        if self.radius is not None and other.radius is not None:
            gap = math.dist(self.center, other.center)
            return gap - self.radius - other.radius
        if self.radius is not None:
            return other._signed_distance_to_point(self.center) - self.radius
        if other.radius is not None:
            return self._signed_distance_to_point(other.center) - other.radius
        return _rectangle_gap(self, other)

    def fits_inside(self, half_x: float, half_y: float) -> bool:
        """True when the footprint lies inside the axis-aligned box |x| <= half_x, |y| <= half_y."""
        if self.radius is not None:
            cx, cy = self.center
            return abs(cx) + self.radius <= half_x and abs(cy) + self.radius <= half_y
        corners = self.corners()
        return bool(
            np.all(np.abs(corners[:, 0]) <= half_x) and np.all(np.abs(corners[:, 1]) <= half_y)
        )

    def _signed_distance_to_point(self, point) -> float:
        """Signed distance from a point to this rectangle (negative inside)."""
        local = _rotation_2d(self.yaw).T @ (np.asarray(point, dtype=float) - self.center)
        q = np.abs(local) - np.asarray(self._rectangle_half_extents())
        outside = float(np.linalg.norm(np.maximum(q, 0.0)))
        inside = float(min(max(q[0], q[1]), 0.0))
        return outside + inside


def _rotation_2d(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def _rectangle_gap(a: Footprint, b: Footprint) -> float:
    """Exact distance between two rectangles, or minus the smallest overlap depth."""
    ca, cb = a.corners(), b.corners()
    depth = _overlap_depth(ca, cb, [*_rotation_2d(a.yaw).T, *_rotation_2d(b.yaw).T])
    if depth is not None:
        return -depth
    return min(_points_to_polygon(ca, cb), _points_to_polygon(cb, ca))


def _overlap_depth(ca: np.ndarray, cb: np.ndarray, axes) -> float | None:
    """Smallest projected overlap of two convex polygons over ``axes``; None if separated."""
    depth = math.inf
    for axis in axes:
        pa, pb = ca @ axis, cb @ axis
        overlap = min(pa.max(), pb.max()) - max(pa.min(), pb.min())
        if overlap < 0:
            return None
        depth = min(depth, overlap)
    return float(depth)


def _points_to_polygon(points: np.ndarray, polygon: np.ndarray) -> float:
    """Smallest distance from any of ``points`` to the edges of a closed ``polygon``."""
    start = polygon
    edge = np.roll(polygon, -1, axis=0) - polygon
    rel = points[:, None, :] - start[None, :, :]
    t = np.clip(np.sum(rel * edge, axis=2) / np.sum(edge * edge, axis=1), 0.0, 1.0)
    nearest = start[None, :, :] + t[..., None] * edge[None, :, :]
    return float(np.min(np.linalg.norm(points[:, None, :] - nearest, axis=2)))


def footprint_of_type(object_type: str | ObjectType, x: float, y: float, yaw: float) -> Footprint:
    """Footprint of an upright object of ``object_type`` standing at (x, y) with ``yaw``."""
    object_type = get_object_type(object_type)
    if object_type.shape == "box":
        hx, hy, _ = object_type.half_extents
        return Footprint.rectangle((x, y), (hx, hy), yaw)
    return Footprint.disc((x, y), object_type.half_extents[0])  # a cylinder's or sphere's radius


def footprint_of_pose(object_type: str | ObjectType, pose_worktop: np.ndarray) -> Footprint:
    """Footprint of an object at a worktop-frame pose; tilted objects get a covering disc."""
    object_type = get_object_type(object_type)
    T = np.asarray(pose_worktop, dtype=float)
    R = T[:3, :3]
    if R[2, 2] >= 1.0 - _UPRIGHT_TOL:
        return footprint_of_type(object_type, T[0, 3], T[1, 3], math.atan2(R[1, 0], R[0, 0]))
    centre = R @ np.asarray(object_type.center) + T[:3, 3]
    return Footprint.disc(centre[:2], float(np.linalg.norm(object_type.half_extents)))

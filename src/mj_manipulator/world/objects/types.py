"""Metadata records for catalog objects: shape, size, mass, surface and container opening.

Every object has its own frame at the centre of its bottom face, z up. An object whose
pose is the identity therefore stands on the world's z = 0 plane.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from mj_manipulator.core.validation import positive

Category = Literal["graspable", "fixture", "container"]
Shape = Literal["cylinder", "box", "sphere"]

CATEGORIES: tuple[str, ...] = ("graspable", "fixture", "container")
SHAPES: tuple[str, ...] = ("cylinder", "box", "sphere")

# Number of size values each shape takes, and what they mean.
_SIZE_LAYOUT: dict[str, tuple[int, str]] = {
    "cylinder": (2, "(radius, height)"),
    "box": (3, "(length_x, width_y, height_z)"),
    "sphere": (1, "(radius,)"),
}


@dataclass(frozen=True)
class GraspGeometry:
    """Shape summary other layers use to build grasps: sizes in metres, object frame."""

    shape: str
    height: float
    half_extents: tuple[float, float, float]
    center: tuple[float, float, float]
    radius: float | None = None


@dataclass(frozen=True)
class ContainerOpening:
    """The inner cavity of an open-top container, in the container's own frame."""

    center: tuple[float, float, float]
    inner_half_extents: tuple[float, float, float]
    rim_height: float
    wall_thickness: float
    floor_thickness: float

    @property
    def inner_size(self) -> tuple[float, float, float]:
        """Full inner dimensions (x, y, z) of the cavity."""
        hx, hy, hz = self.inner_half_extents
        return (2.0 * hx, 2.0 * hy, 2.0 * hz)

    @property
    def floor_height(self) -> float:
        """Height of the inner floor surface above the container's bottom face."""
        return self.floor_thickness

    def contains(self, point_in_container, margin: float = 0.0) -> bool:
        """True when a point (container frame) lies inside the cavity shrunk by ``margin``."""
        p = np.asarray(point_in_container, dtype=float).reshape(3)
        offset = np.abs(p - np.asarray(self.center))
        limit = np.asarray(self.inner_half_extents) - float(margin)
        return bool(np.all(offset <= limit))


@dataclass(frozen=True)
class ObjectType:
    """Everything known about one kind of object; built from primitive geoms, no meshes.

    ``size`` holds full outer dimensions in metres: cylinder ``(radius, height)``, box
    ``(length_x, width_y, height_z)``, sphere ``(radius,)``. ``friction`` is MuJoCo's
    ``(sliding, torsional, rolling)`` triple. Containers are open-top boxes whose walls
    and floor have the given thicknesses; their mass is spread uniformly over the walls
    and floor.
    """

    name: str
    category: Category
    shape: Shape
    size: tuple[float, ...]
    mass: float
    friction: tuple[float, float, float] = (1.0, 0.005, 0.0001)
    rgba: tuple[float, float, float, float] = (0.7, 0.7, 0.7, 1.0)
    condim: int = 3
    wall_thickness: float | None = None
    floor_thickness: float | None = None
    description: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.isidentifier():
            raise ValueError(f"name must be an identifier-like string, got {self.name!r}")
        if self.category not in CATEGORIES:
            raise ValueError(f"category must be one of {CATEGORIES}, got {self.category!r}")
        if self.shape not in SHAPES:
            raise ValueError(f"shape must be one of {SHAPES}, got {self.shape!r}")
        count, meaning = _SIZE_LAYOUT[self.shape]
        size = tuple(float(s) for s in self.size)
        if len(size) != count or not all(math.isfinite(s) and s > 0 for s in size):
            raise ValueError(f"size of a {self.shape} must be {count} positive values {meaning}")
        object.__setattr__(self, "size", size)
        object.__setattr__(self, "mass", positive(self.mass, "mass"))
        if len(self.friction) != 3 or min(self.friction) < 0:
            raise ValueError(f"friction must be 3 non-negative values, got {self.friction}")
        if len(self.rgba) != 4:
            raise ValueError(f"rgba must have 4 values, got {self.rgba}")
        object.__setattr__(self, "friction", tuple(float(f) for f in self.friction))
        object.__setattr__(self, "rgba", tuple(float(c) for c in self.rgba))
        if self.condim not in (1, 3, 4, 6):
            raise ValueError(f"condim must be 1, 3, 4 or 6, got {self.condim}")
        self._check_container_walls()

    def _check_container_walls(self) -> None:
        walls = (self.wall_thickness, self.floor_thickness)
        if self.category != "container":
            if any(w is not None for w in walls):
                raise ValueError("wall_thickness/floor_thickness are only for containers")
            return
        if self.shape != "box":
            raise ValueError(f"a container must have shape 'box', got {self.shape!r}")
        wall, floor = walls
        if wall is None or floor is None or wall <= 0 or floor <= 0:
            raise ValueError("a container needs positive wall_thickness and floor_thickness")
        length, width, height = self.size
        if 2 * wall >= min(length, width) or floor >= height:
            raise ValueError("container walls/floor leave no inner cavity")

    @property
    def is_graspable(self) -> bool:
        """True for objects a gripper may pick up (these get a free joint)."""
        return self.category == "graspable"

    @property
    def is_container(self) -> bool:
        """True for open-top containers such as totes and bins."""
        return self.category == "container"

    @property
    def is_stationary(self) -> bool:
        """True for fixtures and containers (these are mocap bodies in an Environment)."""
        return self.category != "graspable"

    @property
    def height(self) -> float:
        """Outer height along the object's z axis."""
        if self.shape == "cylinder":
            return self.size[1]
        if self.shape == "box":
            return self.size[2]
        return 2.0 * self.size[0]

    @property
    def half_extents(self) -> tuple[float, float, float]:
        """Half sizes of the object's axis-aligned bounding box in its own frame."""
        if self.shape == "box":
            return (self.size[0] / 2, self.size[1] / 2, self.size[2] / 2)
        radius = self.size[0]
        return (radius, radius, self.height / 2)

    @property
    def radius(self) -> float | None:
        """Radius of a cylinder or sphere; None for boxes."""
        return None if self.shape == "box" else self.size[0]

    @property
    def center(self) -> tuple[float, float, float]:
        """Geometric centre of the outer shape in the object frame (bottom-centre origin)."""
        return (0.0, 0.0, self.height / 2)

    @property
    def opening(self) -> ContainerOpening | None:
        """The container's inner cavity in its own frame, or None for non-containers."""
        wall, floor = self.wall_thickness, self.floor_thickness
        if not self.is_container or wall is None or floor is None:
            return None  # containers always have both (checked at construction)
        length, width, height = self.size
        inner_half = ((length - 2 * wall) / 2, (width - 2 * wall) / 2, (height - floor) / 2)
        return ContainerOpening(
            center=(0.0, 0.0, floor + inner_half[2]),
            inner_half_extents=inner_half,
            rim_height=height,
            wall_thickness=wall,
            floor_thickness=floor,
        )

    def grasp_geometry(self) -> GraspGeometry:
        """Shape, radius, height, half extents and centre for grasp generation."""
        return GraspGeometry(
            shape=self.shape,
            height=self.height,
            half_extents=self.half_extents,
            center=self.center,
            radius=self.radius,
        )

"""Object catalog: cans, boxes, totes and bins built from primitive geoms with MjSpec."""

from mj_manipulator.world.objects.builder import (
    MOUNTS,
    add_object_to_spec,
    container_parts,
    default_mount,
)
from mj_manipulator.world.objects.catalog import get_object_type, object_types, register_object_type
from mj_manipulator.world.objects.types import (
    CATEGORIES,
    SHAPES,
    ContainerOpening,
    GraspGeometry,
    ObjectType,
)

__all__ = [
    "CATEGORIES",
    "MOUNTS",
    "SHAPES",
    "ContainerOpening",
    "GraspGeometry",
    "ObjectType",
    "add_object_to_spec",
    "container_parts",
    "default_mount",
    "get_object_type",
    "object_types",
    "register_object_type",
]

"""Add catalog objects to a ``mujoco.MjSpec`` as bodies made of primitive geoms.

Naming: the body is called ``instance_name``; its geoms are ``<instance>/<part>`` (``body``
for single-geom objects; ``floor``, ``wall_px``, ``wall_nx``, ``wall_py``, ``wall_ny`` for
containers); a free joint is ``<instance>/free``; a container gets a site
``<instance>/opening`` at the centre of its cavity.
"""

from __future__ import annotations

from typing import Literal

import mujoco
import numpy as np

from mj_manipulator.core.transforms import pose_to_pos_quat, validate_pose
from mj_manipulator.world.objects.catalog import get_object_type
from mj_manipulator.world.objects.types import ObjectType

Mount = Literal["free", "mocap"]
MOUNTS: tuple[str, ...] = ("free", "mocap")

_GEOM_TYPES = {
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
}


def default_mount(object_type: ObjectType) -> Mount:
    """Graspable objects get a free joint; fixtures and containers are mocap bodies."""
    return "free" if object_type.is_graspable else "mocap"


def container_parts(object_type: ObjectType) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """Floor and wall boxes of a container as ``(part, half_extents, centre_in_object)``."""
    opening = object_type.opening
    if opening is None:
        raise ValueError(f"object_type {object_type.name!r} is not a container")
    length, width, height = object_type.size
    wall, floor = opening.wall_thickness, opening.floor_thickness
    half_z = (height - floor) / 2
    z = floor + half_z
    side_y = width / 2 - wall / 2
    side_x = length / 2 - wall / 2
    long_half = np.array([length / 2, wall / 2, half_z])
    short_half = np.array([wall / 2, width / 2 - wall, half_z])
    return [
        ("floor", np.array([length / 2, width / 2, floor / 2]), np.array([0.0, 0.0, floor / 2])),
        ("wall_py", long_half, np.array([0.0, side_y, z])),
        ("wall_ny", long_half.copy(), np.array([0.0, -side_y, z])),
        ("wall_px", short_half, np.array([side_x, 0.0, z])),
        ("wall_nx", short_half.copy(), np.array([-side_x, 0.0, z])),
    ]


def _mujoco_size(object_type: ObjectType) -> list[float]:
    """MuJoCo geom ``size`` (half sizes) of a single-geom object."""
    if object_type.shape == "cylinder":
        return [object_type.size[0], object_type.size[1] / 2, 0.0]
    if object_type.shape == "sphere":
        return [object_type.size[0], 0.0, 0.0]
    return list(object_type.half_extents)


def _style_geom(geom, object_type: ObjectType, mass: float) -> None:
    geom.mass = float(mass)
    geom.friction = list(object_type.friction)
    geom.rgba = list(object_type.rgba)
    geom.condim = int(object_type.condim)


def add_object_to_spec(
    spec: mujoco.MjSpec,
    type_name: str | ObjectType,
    instance_name: str,
    pose=None,
    *,
    mount: Mount | None = None,
):
    """Add one object to ``spec``'s worldbody at a world ``pose`` (4x4); return its body.

    ``mount`` is ``"free"`` (a free joint; default for graspable objects) or ``"mocap"``
    (moved only by setting its pose; default for fixtures and containers).
    """
    if not isinstance(spec, mujoco.MjSpec):
        raise TypeError(f"spec must be a mujoco.MjSpec, got {type(spec).__name__}")
    object_type = get_object_type(type_name)
    if not isinstance(instance_name, str) or not instance_name:
        raise ValueError(f"instance_name must be a non-empty string, got {instance_name!r}")
    if spec.body(instance_name) is not None:
        raise ValueError(f"instance_name {instance_name!r} is already a body in this spec")
    mount = default_mount(object_type) if mount is None else mount
    if mount not in MOUNTS:
        raise ValueError(f"mount must be one of {MOUNTS} or None, got {mount!r}")
    T = np.eye(4) if pose is None else validate_pose(pose, "pose")
    pos, quat = pose_to_pos_quat(T)

    body = spec.worldbody.add_body(name=instance_name, pos=pos.tolist(), quat=quat.tolist())
    body.mocap = mount == "mocap"
    if mount == "free":
        body.add_freejoint(name=f"{instance_name}/free")

    if object_type.is_container:
        _add_container_geoms(body, object_type, instance_name)
    else:
        geom = body.add_geom(
            name=f"{instance_name}/body",
            type=_GEOM_TYPES[object_type.shape],
            size=_mujoco_size(object_type),
            pos=list(object_type.center),
        )
        _style_geom(geom, object_type, object_type.mass)
    return body


def _add_container_geoms(body, object_type: ObjectType, instance_name: str) -> None:
    parts = container_parts(object_type)
    volumes = [float(np.prod(2 * half)) for _, half, _ in parts]
    total_volume = sum(volumes)
    for (part, half, centre), volume in zip(parts, volumes, strict=True):
        geom = body.add_geom(
            name=f"{instance_name}/{part}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=half.tolist(),
            pos=centre.tolist(),
        )
        _style_geom(geom, object_type, object_type.mass * volume / total_volume)
    opening = object_type.opening
    if opening is None:  # pragma: no cover - container_parts refused non-containers
        raise ValueError(f"object_type {object_type.name!r} is not a container")
    body.add_site(
        name=f"{instance_name}/opening",
        pos=list(opening.center),
        size=[0.01, 0.0, 0.0],
        group=5,
        rgba=[0.0, 1.0, 0.0, 0.3],
    )

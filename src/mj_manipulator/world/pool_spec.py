"""Spec building for an Environment: instance names, park spots, pools and fixtures.

Catalog instances are top-level bodies named ``<type>_<index>`` (``can_0``). Hidden
objects wait at their own park spot, a grid 5 m below the world origin; spots follow the
sorted ``(type, index)`` order of the instances in the model. :func:`add_object_pools`
adds pre-allocated hidden instances (built at their park spots, so ``qpos0`` and keyframe
defaults keep them parked) and placed fixtures to a copy of a spec;
:func:`compile_with_gravcomp_room` compiles so hidden free objects can later be floated.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence

import mujoco
import numpy as np

from mj_manipulator.core.model_cache import compile_spec
from mj_manipulator.core.transforms import make_pose, pose_from_pos_quat, validate_pose
from mj_manipulator.core.validation import integer, vector
from mj_manipulator.world.objects import add_object_to_spec, get_object_type, object_types

PARK_DEPTH = -5.0
"""World z (m) of the spots where hidden objects wait."""
PARK_SPACING = 1.0
"""Distance (m) between neighbouring park spots; larger than any catalog object."""
_PARK_ROW_LENGTH = 10

INSTANCE_NAME = re.compile(r"^(?P<type>[A-Za-z_][A-Za-z0-9_]*?)_(?P<index>\d+)$")
"""``<type>_<index>``: the name of a catalog instance."""


def park_position(slot: int) -> np.ndarray:
    """World position of hidden-object park spot number ``slot`` (a grid below the floor)."""
    row, col = divmod(int(slot), _PARK_ROW_LENGTH)
    return np.array([col * PARK_SPACING, (row + 1) * PARK_SPACING, PARK_DEPTH])


def instance_type(name: str) -> str:
    """Catalog type name of an instance name (``"can"`` for ``"can_3"``)."""
    match = INSTANCE_NAME.match(name)
    if match is None:
        raise ValueError(f"{name!r} is not a catalog instance name (<type>_<index>)")
    return match["type"]


def instance_keys(names: Iterable[str]) -> list[tuple[str, int, str]]:
    """``(type, index, name)`` of the names that look like catalog instances, sorted."""
    known = set(object_types())
    keys = []
    for name in names:
        match = INSTANCE_NAME.match(name or "")
        if match is not None and match["type"] in known:
            keys.append((match["type"], int(match["index"]), name))
    return sorted(keys)


def _free_catalog_bodies(spec: mujoco.MjSpec) -> list[mujoco.MjsBody]:
    """Top-level spec bodies that look like catalog instances and have one free joint."""
    by_name = {body.name: body for body in spec.worldbody.bodies}
    found = []
    for _, _, name in instance_keys(by_name):
        joints = by_name[name].joints
        if len(joints) == 1 and joints[0].type == mujoco.mjtJoint.mjJNT_FREE:
            found.append(by_name[name])
    return found


def compile_with_gravcomp_room(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """Compile ``spec`` so free catalog bodies can later be floated via ``body_gravcomp``.

    MuJoCo only evaluates gravity compensation when some body had a non-zero ``gravcomp``
    at compile time, so such bodies are compiled with gravcomp 1 and reset afterwards (in
    both the spec and the model) to their own values. Inside ``core.model_cache.enabled()``
    the compiled model may come from the disk cache.
    """
    bodies = _free_catalog_bodies(spec)
    saved = [b.gravcomp for b in bodies]
    for body in bodies:
        body.gravcomp = 1.0
    try:
        model = compile_spec(spec)
    finally:
        for body, value in zip(bodies, saved, strict=True):
            body.gravcomp = value
    for body, value in zip(bodies, saved, strict=True):
        model.body_gravcomp[model.body(body.name).id] = value
    return model


def add_object_pools(
    spec: mujoco.MjSpec,
    objects: Mapping[str, int] | None = None,
    fixtures: Mapping[str, Sequence] | None = None,
) -> tuple[mujoco.MjSpec, list[str], list[tuple[str, np.ndarray]]]:
    """A copy of ``spec`` with pooled hidden instances and placed fixtures added.

    Returns ``(spec_copy, hidden_names, [(fixture_name, pose), ...])``; see
    :meth:`Environment.from_spec` for the meaning of ``objects`` and ``fixtures``. Instance
    numbers continue after any same-type objects already in ``spec``.
    """
    pool = _validate_counts(objects)
    placements = _validate_fixture_poses(fixtures)
    work = spec.copy()
    taken = {b.name for b in work.worldbody.bodies}

    def next_name(type_name: str) -> str:
        index = 0
        while f"{type_name}_{index}" in taken:
            index += 1
        name = f"{type_name}_{index}"
        taken.add(name)
        return name

    hidden = [next_name(t) for t, count in pool.items() for _ in range(count)]
    placed = [(next_name(t), pose) for t, poses in placements.items() for pose in poses]
    slots = {name: slot for slot, (_, _, name) in enumerate(instance_keys(taken))}
    for name in hidden:
        type_name = instance_type(name)
        park = pose_from_pos_quat(park_position(slots[name]), (1.0, 0.0, 0.0, 0.0))
        body = add_object_to_spec(work, type_name, name, park)
        if get_object_type(type_name).is_graspable:
            body.gravcomp = 1.0
    for name, pose in placed:
        add_object_to_spec(work, instance_type(name), name, pose)
    return work, hidden, placed


def _validate_counts(objects: Mapping[str, int] | None) -> dict[str, int]:
    if objects is None:
        return {}
    if not isinstance(objects, Mapping):
        raise TypeError(f"objects must map type names to counts, got {type(objects).__name__}")
    counts: dict[str, int] = {}
    for type_name, count in objects.items():
        get_object_type(type_name)
        counts[type_name] = integer(count, f"objects[{type_name!r}]", minimum=0)
    return counts


def _validate_fixture_poses(fixtures: Mapping[str, Sequence] | None) -> dict[str, list]:
    if fixtures is None:
        return {}
    if not isinstance(fixtures, Mapping):
        raise TypeError(
            f"fixtures must map type names to pose lists, got {type(fixtures).__name__}"
        )
    placements: dict[str, list[np.ndarray]] = {}
    for type_name, poses in fixtures.items():
        get_object_type(type_name)
        if not isinstance(poses, Iterable) or isinstance(poses, (str, bytes)):
            raise TypeError(f"fixtures[{type_name!r}] must be a list of poses or positions")
        placements[type_name] = [_as_pose(p, f"fixtures[{type_name!r}]") for p in poses]
    return placements


def _as_pose(value, name: str) -> np.ndarray:
    """A 4x4 pose from a 4x4 array or an (x, y, z) position."""
    if np.shape(value) == (3,):
        return make_pose(translation=vector(value, name, 3))
    return validate_pose(value, name)

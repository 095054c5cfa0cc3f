"""The catalog objects of a compiled model: where each one's body, geoms and state live.

An object is registered when a top-level body is named like a catalog instance
(``<type>_<index>``) and is either a mocap body or has exactly one free joint. Its
:class:`ObjectRecord` holds the fixed facts an Environment needs to hide, show and place
it, shared between an Environment and its forks.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import mujoco
import numpy as np

from mj_manipulator.world.objects import ObjectType, get_object_type
from mj_manipulator.world.pool_spec import instance_keys, park_position

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class ObjectRecord:
    """Fixed facts about one registered object (shared between an Environment and its forks)."""

    name: str
    object_type: ObjectType
    index: int
    body_id: int
    geom_ids: tuple[int, ...]
    mount: str
    qpos_adr: int
    qvel_adr: int
    mocap_id: int
    park_position: tuple[float, float, float]
    contype: tuple[int, ...]
    conaffinity: tuple[int, ...]
    alpha: tuple[float, ...]


def discover_objects(model: mujoco.MjModel) -> dict[str, ObjectRecord]:
    """Records of the catalog objects (``<type>_<index>`` bodies under the world) in ``model``.

    Park spots are numbered in the sorted ``(type, index)`` order of every instance-named
    body, registered or not, as :func:`~mj_manipulator.world.pool_spec.add_object_pools`
    numbers them.
    """
    names = {
        mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body_id) or "": body_id
        for body_id in range(1, model.nbody)
        if model.body_parentid[body_id] == 0
    }
    records: dict[str, ObjectRecord] = {}
    for slot, (type_name, index, name) in enumerate(instance_keys(names)):
        record = _make_record(model, get_object_type(type_name), index, name, names[name], slot)
        if record is not None:
            records[name] = record
    return records


def _make_record(
    model: mujoco.MjModel, object_type: ObjectType, index: int, name: str, body_id: int, slot: int
) -> ObjectRecord | None:
    mocap_id = int(model.body_mocapid[body_id])
    qpos_adr = qvel_adr = -1
    if mocap_id >= 0:
        mount = "mocap"
    elif (
        model.body_jntnum[body_id] == 1
        and model.jnt_type[model.body_jntadr[body_id]] == mujoco.mjtJoint.mjJNT_FREE
    ):
        mount = "free"
        joint = model.body_jntadr[body_id]
        qpos_adr, qvel_adr = int(model.jnt_qposadr[joint]), int(model.jnt_dofadr[joint])
    else:
        logger.debug("body %s is neither free nor mocap; not registered", name)
        return None
    start, count = int(model.body_geomadr[body_id]), int(model.body_geomnum[body_id])
    geom_ids = tuple(range(start, start + count)) if start >= 0 else ()
    contype = tuple(int(model.geom_contype[g]) for g in geom_ids)
    conaffinity = tuple(int(model.geom_conaffinity[g]) for g in geom_ids)
    if not any(contype) and not any(conaffinity):
        contype = conaffinity = (1,) * len(geom_ids)
    alpha = tuple(float(model.geom_rgba[g, 3]) or object_type.rgba[3] for g in geom_ids)
    x, y, z = (float(v) for v in park_position(slot))
    return ObjectRecord(
        name=name,
        object_type=object_type,
        index=index,
        body_id=body_id,
        geom_ids=geom_ids,
        mount=mount,
        qpos_adr=qpos_adr,
        qvel_adr=qvel_adr,
        mocap_id=mocap_id,
        park_position=(x, y, z),
        contype=contype,
        conaffinity=conaffinity,
        alpha=alpha,
    )


def geoms_collide(model: mujoco.MjModel, record: ObjectRecord) -> bool:
    """True when any of the object's geoms currently collides (non-zero contype/conaffinity)."""
    geoms = list(record.geom_ids)
    return bool(np.any(model.geom_contype[geoms]) or np.any(model.geom_conaffinity[geoms]))

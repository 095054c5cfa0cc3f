"""The simulated world: a MuJoCo model and data plus a registry of catalog objects.

Catalog objects (see :mod:`mj_manipulator.world.objects`) are bodies named ``<type>_<index>``
(``can_0``, ``yellow_tote_1``) that are direct children of the world. Graspable objects
have a free joint; fixtures and containers are mocap bodies, so physics never moves them
and their pose is set through ``data.mocap_pos`` / ``data.mocap_quat``.

An object is either *active* (collides, visible, free objects feel gravity) or *hidden*:
its geoms get ``contype = conaffinity = 0`` and alpha 0 in the model, it is parked at its
own spot 5 m below the world origin with zero velocity, and a free object's
``body_gravcomp`` is set to 1 so gravity is cancelled exactly and it stays put under
``mj_step``. :meth:`Environment.from_spec` pre-allocates pools of hidden objects that
:meth:`Environment.activate` hands out. Poses are 4x4 world-frame transforms of the
object frame (centre of the object's bottom face, z up).
"""

from __future__ import annotations

import copy
import logging
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from mj_manipulator.core.transforms import (
    pose_from_pos_quat,
    pose_inverse,
    pose_to_pos_quat,
    validate_pose,
)
from mj_manipulator.world.objects import (
    ObjectType,
    add_object_to_spec,
    get_object_type,
    object_types,
)

logger = logging.getLogger(__name__)

PARK_DEPTH = -5.0
"""World z (m) of the spots where hidden objects wait."""
PARK_SPACING = 1.0
"""Distance (m) between neighbouring park spots; larger than any catalog object."""
_PARK_ROW_LENGTH = 10

_INSTANCE_NAME = re.compile(r"^(?P<type>[A-Za-z_][A-Za-z0-9_]*?)_(?P<index>\d+)$")


def park_position(slot: int) -> np.ndarray:
    """World position of hidden-object park spot number ``slot`` (a grid below the floor)."""
    row, col = divmod(int(slot), _PARK_ROW_LENGTH)
    return np.array([col * PARK_SPACING, (row + 1) * PARK_SPACING, PARK_DEPTH])


@dataclass(frozen=True)
class _ObjectRecord:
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


@dataclass(frozen=True, eq=False)
class EnvironmentState:
    """Everything :meth:`Environment.restore` needs to bring an Environment back exactly.

    Holds the integration state of ``MjData`` and, for registered objects, which are active
    and the model fields that hiding changes (geom contype/conaffinity/rgba, body gravcomp).
    Arrays are read-only copies.
    """

    time: float
    qpos: np.ndarray
    qvel: np.ndarray
    act: np.ndarray
    ctrl: np.ndarray
    mocap_pos: np.ndarray
    mocap_quat: np.ndarray
    qacc_warmstart: np.ndarray
    qfrc_applied: np.ndarray
    xfrc_applied: np.ndarray
    eq_active: np.ndarray
    object_names: tuple[str, ...]
    active_objects: tuple[str, ...]
    geom_contype: np.ndarray
    geom_conaffinity: np.ndarray
    geom_rgba: np.ndarray
    body_gravcomp: np.ndarray


_DATA_FIELDS = (
    "qpos",
    "qvel",
    "act",
    "ctrl",
    "mocap_pos",
    "mocap_quat",
    "qacc_warmstart",
    "qfrc_applied",
    "xfrc_applied",
    "eq_active",
)


def _frozen(array: np.ndarray) -> np.ndarray:
    out = np.array(array, copy=True)
    out.flags.writeable = False
    return out


def _instance_keys(names: Iterable[str]) -> list[tuple[str, int, str]]:
    """``(type, index, name)`` of the names that look like catalog instances, sorted."""
    known = set(object_types())
    keys = []
    for name in names:
        match = _INSTANCE_NAME.match(name or "")
        if match is not None and match["type"] in known:
            keys.append((match["type"], int(match["index"]), name))
    return sorted(keys)


def _free_catalog_bodies(spec: mujoco.MjSpec) -> list:
    """Top-level spec bodies that look like catalog instances and have one free joint."""
    by_name = {body.name: body for body in spec.worldbody.bodies}
    found = []
    for _, _, name in _instance_keys(by_name):
        joints = by_name[name].joints
        if len(joints) == 1 and joints[0].type == mujoco.mjtJoint.mjJNT_FREE:
            found.append(by_name[name])
    return found


def _compile_with_gravcomp_room(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """Compile ``spec`` so free catalog bodies can later be floated via ``body_gravcomp``.

    MuJoCo only evaluates gravity compensation when some body had a non-zero ``gravcomp``
    at compile time, so such bodies are compiled with gravcomp 1 and reset afterwards (in
    both the spec and the model) to their own values.
    """
    bodies = _free_catalog_bodies(spec)
    saved = [b.gravcomp for b in bodies]
    for body in bodies:
        body.gravcomp = 1.0
    try:
        model = spec.compile()
    finally:
        for body, value in zip(bodies, saved, strict=True):
            body.gravcomp = value
    for body, value in zip(bodies, saved, strict=True):
        model.body_gravcomp[model.body(body.name).id] = value
    return model


class Environment:
    """A compiled MuJoCo model, its live data, and a registry of catalog objects.

    ``Environment(source)`` takes an MJCF path, an ``MjSpec`` (compiled in place) or an
    ``MjModel`` (wrapped, not copied) and registers the catalog objects it finds. Hidden
    objects are only parked correctly by this class: after activating objects, go back
    with :meth:`reset` or :meth:`restore` rather than ``mj_resetData``.
    """

    def __init__(self, source: str | Path | mujoco.MjModel | mujoco.MjSpec) -> None:
        #: The MjSpec the model was compiled from (None when wrapping an MjModel or a path).
        self.spec: mujoco.MjSpec | None = None
        if isinstance(source, mujoco.MjModel):
            model = source
        elif isinstance(source, mujoco.MjSpec):
            model = _compile_with_gravcomp_room(source)
            self.spec = source
        elif isinstance(source, (str, Path)):
            path = Path(source)
            if not path.is_file():
                raise FileNotFoundError(f"source: no MJCF file at {path}")
            model = _compile_with_gravcomp_room(mujoco.MjSpec.from_file(str(path)))
        else:
            raise TypeError(
                f"source must be an MJCF path, MjSpec or MjModel, got {type(source).__name__}"
            )
        self.model: mujoco.MjModel = model
        self.data: mujoco.MjData = mujoco.MjData(model)
        self._records: dict[str, _ObjectRecord] = self._discover_objects()
        self._active: dict[str, bool] = {
            name: self._geoms_collide(record) for name, record in self._records.items()
        }
        self._index_registry_fields()
        self._warned_no_gravcomp = False
        mujoco.mj_forward(self.model, self.data)
        self._initial_state = self.snapshot()

    # ------------------------------------------------------------------ construction

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> Environment:
        """Wrap an already compiled model."""
        return cls(model)

    @classmethod
    def from_spec(
        cls,
        spec: mujoco.MjSpec,
        objects: Mapping[str, int] | None = None,
        fixtures: Mapping[str, Sequence] | None = None,
    ) -> Environment:
        """Compile a copy of ``spec`` with pools of hidden objects and placed fixtures.

        ``objects`` maps a type name to how many hidden instances to pre-allocate
        (``{"can": 5}`` gives ``can_0`` .. ``can_4``). ``fixtures`` maps a type name to a
        list of world poses (4x4) or positions (x, y, z); one active instance is placed at
        each. Instance numbers continue after any same-type objects already in ``spec``.
        The caller's ``spec`` is not modified.
        """
        if not isinstance(spec, mujoco.MjSpec):
            raise TypeError(f"spec must be a mujoco.MjSpec, got {type(spec).__name__}")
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

        hidden_names = [next_name(t) for t, count in pool.items() for _ in range(count)]
        fixture_names = [(next_name(t), pose) for t, poses in placements.items() for pose in poses]
        # Build pooled bodies at their park spots so qpos0 and keyframe defaults keep them
        # parked; spots follow the same (type, index) order as _discover_objects.
        slots = {name: slot for slot, (_, _, name) in enumerate(_instance_keys(taken))}
        for name in hidden_names:
            type_name = _INSTANCE_NAME.match(name)["type"]
            park = pose_from_pos_quat(park_position(slots[name]), (1.0, 0.0, 0.0, 0.0))
            body = add_object_to_spec(work, type_name, name, park)
            if get_object_type(type_name).is_graspable:
                body.gravcomp = 1.0
        for name, pose in fixture_names:
            add_object_to_spec(work, _INSTANCE_NAME.match(name)["type"], name, pose)

        env = cls(work)
        for name in hidden_names:
            env.hide(name)
        for name, pose in fixture_names:
            env.set_object_pose(name, pose)
        mujoco.mj_forward(env.model, env.data)
        env._initial_state = env.snapshot()
        logger.debug(
            "Environment.from_spec: %d pooled, %d fixtures", len(hidden_names), len(fixture_names)
        )
        return env

    def _discover_objects(self) -> dict[str, _ObjectRecord]:
        """Find catalog objects (``<type>_<index>`` bodies under the world) in the model."""
        model = self.model
        names = {
            mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body_id) or "": body_id
            for body_id in range(1, model.nbody)
            if model.body_parentid[body_id] == 0
        }
        found = [(t, i, n, names[n]) for t, i, n in _instance_keys(names)]
        records: dict[str, _ObjectRecord] = {}
        for slot, (type_name, index, name, body_id) in enumerate(found):
            record = self._make_record(get_object_type(type_name), index, name, body_id, slot)
            if record is not None:
                records[name] = record
        return records

    def _make_record(
        self, object_type: ObjectType, index: int, name: str, body_id: int, slot: int
    ) -> _ObjectRecord | None:
        model = self.model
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
        return _ObjectRecord(
            name=name,
            object_type=object_type,
            index=index,
            body_id=body_id,
            geom_ids=geom_ids,
            mount=mount,
            qpos_adr=qpos_adr,
            qvel_adr=qvel_adr,
            mocap_id=mocap_id,
            park_position=tuple(park_position(slot)),
            contype=contype,
            conaffinity=conaffinity,
            alpha=alpha,
        )

    def _geoms_collide(self, record: _ObjectRecord) -> bool:
        geoms = list(record.geom_ids)
        model = self.model
        return bool(np.any(model.geom_contype[geoms]) or np.any(model.geom_conaffinity[geoms]))

    def _index_registry_fields(self) -> None:
        geoms = [g for r in self._records.values() for g in r.geom_ids]
        self._registry_geoms = np.array(geoms, dtype=int)
        self._registry_bodies = np.array([r.body_id for r in self._records.values()], dtype=int)

    # ------------------------------------------------------------------ lookups

    def _record(self, name: str) -> _ObjectRecord:
        try:
            return self._records[name]
        except (KeyError, TypeError):
            known = ", ".join(self._records) or "(none)"
            raise ValueError(f"unknown object {name!r}; known objects: {known}") from None

    def object_names(self, type_name: str | None = None) -> list[str]:
        """Registered object names (active and hidden), optionally of one type."""
        if type_name is not None:
            get_object_type(type_name)
        return [
            name
            for name, record in self._records.items()
            if type_name is None or record.object_type.name == type_name
        ]

    def active_objects(self, type_name: str | None = None) -> list[str]:
        """Names of the active objects, optionally of one type."""
        return [n for n in self.object_names(type_name) if self._active[n]]

    def hidden_objects(self, type_name: str | None = None) -> list[str]:
        """Names of the hidden objects, optionally of one type."""
        return [n for n in self.object_names(type_name) if not self._active[n]]

    def is_active(self, name: str) -> bool:
        """True when object ``name`` is active (collides and is visible)."""
        return self._active[self._record(name).name]

    def object_type(self, name: str) -> ObjectType:
        """Catalog record of object ``name``."""
        return self._record(name).object_type

    def object_type_name(self, name: str) -> str:
        """Catalog type name of object ``name`` (``"can"`` for ``"can_3"``)."""
        return self._record(name).object_type.name

    def object_body_id(self, name: str) -> int:
        """MuJoCo body id of object ``name``."""
        return self._record(name).body_id

    def object_geom_ids(self, name: str) -> list[int]:
        """MuJoCo geom ids of object ``name``."""
        return list(self._record(name).geom_ids)

    # ------------------------------------------------------------------ registry

    def activate(self, type_name: str, pose) -> str:
        """Place the first hidden instance of ``type_name`` at world ``pose``; return its name."""
        object_type = get_object_type(type_name)
        T = validate_pose(pose, "pose")
        names = self.object_names(object_type.name)
        if not names:
            pooled = sorted({r.object_type.name for r in self._records.values()})
            raise ValueError(
                f"type_name {object_type.name!r} has no instances in this environment "
                f"(types present: {', '.join(pooled) or 'none'}); allocate them with "
                "Environment.from_spec(spec, objects={...})"
            )
        for name in names:
            if not self._active[name]:
                self._set_active(self._records[name], True, T)
                mujoco.mj_forward(self.model, self.data)
                logger.debug("activated %s", name)
                return name
        raise ValueError(
            f"all {len(names)} instances of {object_type.name!r} are already active; "
            "hide one or allocate more with Environment.from_spec(spec, objects={...})"
        )

    def hide(self, name: str) -> None:
        """Hide object ``name``: no collisions, invisible, parked at rest below the floor."""
        record = self._record(name)
        if record.mount == "free" and self.model.ngravcomp == 0 and not self._warned_no_gravcomp:
            logger.warning(
                "model was compiled without gravity compensation; hidden free objects will "
                "fall under mj_step (build the Environment from a path or MjSpec instead)"
            )
            self._warned_no_gravcomp = True
        self._set_active(record, False, None)
        mujoco.mj_forward(self.model, self.data)
        logger.debug("hid %s", name)

    def hide_all(self, type_name: str | None = None) -> None:
        """Hide every active object, optionally only those of one type."""
        names = self.active_objects(type_name)
        for name in names:
            self._set_active(self._records[name], False, None)
        if names:
            mujoco.mj_forward(self.model, self.data)

    def _check_model_writable(self, what: str) -> None:
        if getattr(self, "_shares_model", False):
            raise RuntimeError(
                f"{what} changes the model, and this fork shares its parent's model; "
                "use env.fork() (share_model=False) for a fully independent copy"
            )

    def _set_active(self, record: _ObjectRecord, active: bool, T: np.ndarray | None) -> None:
        """Switch collision, visibility and gravity of one object and place it (no forward)."""
        self._check_model_writable("activate/hide")
        model, geoms = self.model, list(record.geom_ids)
        if active:
            model.geom_contype[geoms] = record.contype
            model.geom_conaffinity[geoms] = record.conaffinity
            model.geom_rgba[geoms, 3] = record.alpha
        else:
            model.geom_contype[geoms] = 0
            model.geom_conaffinity[geoms] = 0
            model.geom_rgba[geoms, 3] = 0.0
            T = pose_from_pos_quat(record.park_position, (1.0, 0.0, 0.0, 0.0))
        if record.mount == "free":
            model.body_gravcomp[record.body_id] = 0.0 if active else 1.0
        self.data.xfrc_applied[record.body_id] = 0.0
        self._write_pose(record, T)
        self._active[record.name] = active

    # ------------------------------------------------------------------ poses

    def _write_pose(self, record: _ObjectRecord, T: np.ndarray) -> None:
        pos, quat = pose_to_pos_quat(T)
        if record.mount == "free":
            self.data.qpos[record.qpos_adr : record.qpos_adr + 3] = pos
            self.data.qpos[record.qpos_adr + 3 : record.qpos_adr + 7] = quat
            self.data.qvel[record.qvel_adr : record.qvel_adr + 6] = 0.0
        else:
            self.data.mocap_pos[record.mocap_id] = pos
            self.data.mocap_quat[record.mocap_id] = quat

    def get_object_pose(self, name: str) -> np.ndarray:
        """World pose (4x4) of object ``name``'s frame, read from qpos or mocap state."""
        record = self._record(name)
        if record.mount == "free":
            q = self.data.qpos[record.qpos_adr : record.qpos_adr + 7]
            return pose_from_pos_quat(q[:3], q[3:])
        return pose_from_pos_quat(
            self.data.mocap_pos[record.mocap_id], self.data.mocap_quat[record.mocap_id]
        )

    def set_object_pose(self, name: str, pose) -> None:
        """Teleport active object ``name`` to world ``pose`` (4x4) at rest, then mj_forward.

        Free objects get their free-joint qpos written and their velocity zeroed; fixtures
        and containers (mocap bodies) get ``mocap_pos`` / ``mocap_quat``.
        """
        record = self._record(name)
        T = validate_pose(pose, "pose")
        if not self._active[name]:
            raise ValueError(f"object {name!r} is hidden; use activate() to place it")
        self._write_pose(record, T)
        mujoco.mj_forward(self.model, self.data)

    def object_in_container(self, name: str, container_name: str, margin: float = 0.0) -> bool:
        """True when the centre of object ``name`` lies inside container's cavity."""
        container = self._record(container_name)
        opening = container.object_type.opening
        if opening is None:
            raise ValueError(f"container_name {container_name!r} is not a container")
        T_world_object = self.get_object_pose(name)
        center_world = T_world_object[:3, :3] @ np.asarray(self.object_type(name).center)
        center_world = center_world + T_world_object[:3, 3]
        T_container_world = pose_inverse(self.get_object_pose(container_name))
        center_in_container = T_container_world[:3, :3] @ center_world + T_container_world[:3, 3]
        return opening.contains(center_in_container, margin)

    # ------------------------------------------------------------------ state

    def snapshot(self) -> EnvironmentState:
        """Copy of the full simulation state and the registry state."""
        data, model, geoms = self.data, self.model, self._registry_geoms
        fields = {f: _frozen(getattr(data, f)) for f in _DATA_FIELDS}
        return EnvironmentState(
            time=float(data.time),
            **fields,
            object_names=tuple(self._records),
            active_objects=tuple(n for n in self._records if self._active[n]),
            geom_contype=_frozen(model.geom_contype[geoms]),
            geom_conaffinity=_frozen(model.geom_conaffinity[geoms]),
            geom_rgba=_frozen(model.geom_rgba[geoms]),
            body_gravcomp=_frozen(model.body_gravcomp[self._registry_bodies]),
        )

    def restore(self, state: EnvironmentState) -> None:
        """Bring data, registry and hidden-object model fields back to ``state``; mj_forward."""
        if not isinstance(state, EnvironmentState):
            raise TypeError(f"state must be an EnvironmentState, got {type(state).__name__}")
        if state.object_names != tuple(self._records) or state.qpos.shape != self.data.qpos.shape:
            raise ValueError("state was taken from an environment with a different model")
        if getattr(self, "_shares_model", False):
            model = self.model
            geoms = self._registry_geoms
            same = (
                np.array_equal(model.geom_contype[geoms], state.geom_contype)
                and np.array_equal(model.geom_conaffinity[geoms], state.geom_conaffinity)
                and np.array_equal(model.body_gravcomp[self._registry_bodies], state.body_gravcomp)
            )
            if not same:
                self._check_model_writable("restore() of a different registry state")
        data, model, geoms = self.data, self.model, self._registry_geoms
        for f in _DATA_FIELDS:
            getattr(data, f)[...] = getattr(state, f)
        data.time = state.time
        model.geom_contype[geoms] = state.geom_contype
        model.geom_conaffinity[geoms] = state.geom_conaffinity
        model.geom_rgba[geoms] = state.geom_rgba
        model.body_gravcomp[self._registry_bodies] = state.body_gravcomp
        active = set(state.active_objects)
        self._active = {n: n in active for n in self._records}
        mujoco.mj_forward(model, data)

    def reset(self) -> None:
        """Return to the state right after construction (pooled objects hidden again)."""
        self.restore(self._initial_state)

    def fork(self, *, share_model: bool = False) -> Environment:
        """Independent copy (own MjModel, MjData and registry state) for parallel planning.

        With ``share_model=True`` the fork gets its own MjData and registry but reads the
        parent's MjModel: about 30x cheaper on mesh-heavy scenes, which is what planners use.
        Such a fork refuses operations that would change the model (activate, hide,
        restore), so nothing it does can leak into the parent.
        """
        clone = object.__new__(type(self))
        clone.model = self.model if share_model else copy.copy(self.model)
        clone._shares_model = bool(share_model)
        clone.data = mujoco.MjData(clone.model)
        mujoco.mj_copyData(clone.data, clone.model, self.data)
        clone._records = self._records
        clone._active = dict(self._active)
        clone._registry_geoms = self._registry_geoms
        clone._registry_bodies = self._registry_bodies
        clone._warned_no_gravcomp = self._warned_no_gravcomp
        clone._initial_state = self._initial_state
        return clone

    # ------------------------------------------------------------------ stepping

    def step(self, n: int = 1) -> None:
        """Advance physics by ``n`` calls of mj_step."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ValueError(f"n must be a non-negative integer, got {n!r}")
        for _ in range(int(n)):
            mujoco.mj_step(self.model, self.data)

    def forward(self) -> None:
        """Recompute derived quantities (kinematics, contacts, sensors) with mj_forward."""
        mujoco.mj_forward(self.model, self.data)

    def __repr__(self) -> str:
        active = len(self.active_objects())
        return (
            f"Environment(nbody={self.model.nbody}, objects={len(self._records)}, active={active})"
        )


def _validate_counts(objects: Mapping[str, int] | None) -> dict[str, int]:
    if objects is None:
        return {}
    if not isinstance(objects, Mapping):
        raise TypeError(f"objects must map type names to counts, got {type(objects).__name__}")
    counts: dict[str, int] = {}
    for type_name, count in objects.items():
        get_object_type(type_name)
        if isinstance(count, bool) or not isinstance(count, (int, np.integer)):
            raise TypeError(f"objects[{type_name!r}] must be an int count, got {count!r}")
        if count < 0:
            raise ValueError(f"objects[{type_name!r}] must be >= 0, got {count}")
        counts[type_name] = int(count)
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
    array = np.asarray(value, dtype=float)
    if array.shape == (3,):
        T = np.eye(4)
        T[:3, 3] = array
        return T
    return validate_pose(array, name)

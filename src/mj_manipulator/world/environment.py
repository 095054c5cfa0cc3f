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

Spec building (instance names, park spots, pools) lives in :mod:`.pool_spec`, object
discovery in :mod:`.registry` and snapshots in :mod:`.state`.
"""

from __future__ import annotations

import copy
import logging
from collections.abc import Mapping, Sequence
from pathlib import Path

import mujoco
import numpy as np

from mj_manipulator.core.transforms import (
    pose_from_pos_quat,
    pose_inverse,
    pose_to_pos_quat,
    validate_pose,
)
from mj_manipulator.core.validation import integer
from mj_manipulator.world.objects import ObjectType, get_object_type
from mj_manipulator.world.pool_spec import (
    PARK_DEPTH,
    PARK_SPACING,
    add_object_pools,
    compile_with_gravcomp_room,
    park_position,
)
from mj_manipulator.world.registry import ObjectRecord, discover_objects, geoms_collide
from mj_manipulator.world.state import (
    EnvironmentState,
    capture_state,
    registry_fields_match,
    write_state,
)

__all__ = [
    "HOME_KEYFRAME",
    "PARK_DEPTH",
    "PARK_SPACING",
    "Environment",
    "EnvironmentState",
    "park_position",
]

logger = logging.getLogger(__name__)

HOME_KEYFRAME = "home"
"""Name of the keyframe an Environment starts at (and resets to) when the model has one."""

_IDENTITY_QUAT = (1.0, 0.0, 0.0, 0.0)


class Environment:
    """A compiled MuJoCo model, its live data, and a registry of catalog objects.

    ``Environment(source)`` takes an MJCF path, an ``MjSpec`` (compiled in place) or an
    ``MjModel`` (wrapped, not copied) and registers the catalog objects it finds. Hidden
    objects are only parked correctly by this class: after activating objects, go back
    with :meth:`reset` or :meth:`restore` rather than ``mj_resetData``.

    Initial state: when the model has a keyframe named ``"home"`` (:data:`HOME_KEYFRAME`)
    the data starts at it (``mj_resetDataKeyframe``: qpos, qvel, act, ctrl, mocap poses,
    time), otherwise at ``qpos0``; then ``mj_forward``. This holds for every constructor
    (``Environment(...)``, :meth:`from_model`, :meth:`from_spec`; the latter then hides its
    pools and places its fixtures). That state is what :meth:`reset` returns to.
    :meth:`snapshot` / :meth:`restore` bring back whatever state was captured, and a
    :meth:`fork` starts as a copy of its parent's current state and resets to the same
    initial state.
    """

    def __init__(self, source: str | Path | mujoco.MjModel | mujoco.MjSpec) -> None:
        #: The MjSpec the model was compiled from (None when wrapping an MjModel or a path).
        self.spec: mujoco.MjSpec | None = None
        if isinstance(source, mujoco.MjModel):
            model = source
        elif isinstance(source, mujoco.MjSpec):
            model = compile_with_gravcomp_room(source)
            self.spec = source
        elif isinstance(source, (str, Path)):
            path = Path(source)
            if not path.is_file():
                raise FileNotFoundError(f"source: no MJCF file at {path}")
            model = compile_with_gravcomp_room(mujoco.MjSpec.from_file(str(path)))
        else:
            raise TypeError(
                f"source must be an MJCF path, MjSpec or MjModel, got {type(source).__name__}"
            )
        self.model: mujoco.MjModel = model
        self.data: mujoco.MjData = mujoco.MjData(model)
        self._shares_model = False
        self._records: dict[str, ObjectRecord] = discover_objects(model)
        self._active: dict[str, bool] = {
            name: geoms_collide(model, record) for name, record in self._records.items()
        }
        geoms = [g for r in self._records.values() for g in r.geom_ids]
        self._registry_geoms = np.array(geoms, dtype=int)
        self._registry_bodies = np.array([r.body_id for r in self._records.values()], dtype=int)
        self._warned_no_gravcomp = False
        home = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, HOME_KEYFRAME)
        if home >= 0:
            mujoco.mj_resetDataKeyframe(model, self.data, home)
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
        The caller's ``spec`` is not modified. The environment starts at the ``home``
        keyframe when there is one, with the pools hidden and the fixtures placed.
        """
        if not isinstance(spec, mujoco.MjSpec):
            raise TypeError(f"spec must be a mujoco.MjSpec, got {type(spec).__name__}")
        work, hidden_names, fixture_names = add_object_pools(spec, objects, fixtures)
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

    # ------------------------------------------------------------------ lookups

    def _record(self, name: str) -> ObjectRecord:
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
                self._set_active(self._records[name], T)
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
        self._set_active(record, None)
        mujoco.mj_forward(self.model, self.data)
        logger.debug("hid %s", name)

    def hide_all(self, type_name: str | None = None) -> None:
        """Hide every active object, optionally only those of one type."""
        names = self.active_objects(type_name)
        for name in names:
            self._set_active(self._records[name], None)
        if names:
            mujoco.mj_forward(self.model, self.data)

    def _check_model_writable(self, what: str) -> None:
        if self._shares_model:
            raise RuntimeError(
                f"{what} changes the model, and this fork shares its parent's model; "
                "use env.fork() (share_model=False) for a fully independent copy"
            )

    def _set_active(self, record: ObjectRecord, T: np.ndarray | None) -> None:
        """Activate one object at pose ``T``, or hide it at its park spot when ``T`` is None.

        Switches its collision, visibility and gravity; no ``mj_forward``.
        """
        self._check_model_writable("activate/hide")
        model, geoms = self.model, list(record.geom_ids)
        active = T is not None
        if T is not None:
            model.geom_contype[geoms] = record.contype
            model.geom_conaffinity[geoms] = record.conaffinity
            model.geom_rgba[geoms, 3] = record.alpha
        else:
            model.geom_contype[geoms] = 0
            model.geom_conaffinity[geoms] = 0
            model.geom_rgba[geoms, 3] = 0.0
            T = pose_from_pos_quat(record.park_position, _IDENTITY_QUAT)
        if record.mount == "free":
            model.body_gravcomp[record.body_id] = 0.0 if active else 1.0
        self.data.xfrc_applied[record.body_id] = 0.0
        self._write_pose(record, T)
        self._active[record.name] = active

    # ------------------------------------------------------------------ poses

    def _write_pose(self, record: ObjectRecord, T: np.ndarray) -> None:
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
        return capture_state(
            self.model,
            self.data,
            self._records,
            (n for n in self._records if self._active[n]),
            self._registry_geoms,
            self._registry_bodies,
        )

    def restore(self, state: EnvironmentState) -> None:
        """Bring data, registry and hidden-object model fields back to ``state``; mj_forward."""
        if not isinstance(state, EnvironmentState):
            raise TypeError(f"state must be an EnvironmentState, got {type(state).__name__}")
        if state.object_names != tuple(self._records) or state.qpos.shape != self.data.qpos.shape:
            raise ValueError("state was taken from an environment with a different model")
        geoms, bodies = self._registry_geoms, self._registry_bodies
        if self._shares_model and not registry_fields_match(self.model, state, geoms, bodies):
            self._check_model_writable("restore() of a different registry state")
        write_state(self.model, self.data, state, geoms, bodies)
        active = set(state.active_objects)
        self._active = {n: n in active for n in self._records}
        mujoco.mj_forward(self.model, self.data)

    def reset(self) -> None:
        """Return to the state right after construction: the ``home`` keyframe when the
        model has one, else ``qpos0``, with pooled objects hidden again."""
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
        for _ in range(integer(n, "n", minimum=0)):
            mujoco.mj_step(self.model, self.data)

    def forward(self) -> None:
        """Recompute derived quantities (kinematics, contacts, sensors) with mj_forward."""
        mujoco.mj_forward(self.model, self.data)

    def __repr__(self) -> str:
        active = len(self.active_objects())
        return (
            f"Environment(nbody={self.model.nbody}, objects={len(self._records)}, active={active})"
        )

"""Grasp-aware collision checking for one arm, on a private MjData, at near raw-MuJoCo cost.

Every geom is put in one of four groups:

* ``ARM`` – robot geoms that are not gripper geoms;
* ``GRIPPER`` – by default geoms on bodies strictly below the last arm joint's body
  (the Franka hand and fingers, a Robotiq attached to the iiwa flange, a UR5e tool);
* ``HELD`` – geoms of objects this arm holds according to the GraspManager; they move
  rigidly with the gripper;
* ``ENVIRONMENT`` – everything else, including the robot's fixed base (it is above the
  first arm joint, so it never moves relative to the world), other arms and objects held
  by other arms.

"Robot" means the kinematic subtree rooted at the first arm joint's body. A MuJoCo
contact with signed distance ``dist`` is a collision when ``dist < threshold(group1,
group2)``:

==================== ====================== =====================================
pair                 threshold              meaning
==================== ====================== =====================================
ENV – ENV            -inf (ignored)         cans resting on the table
GRIPPER – HELD       -inf (allowed)         the fingers squeezing the object
HELD – HELD          -inf (allowed)         two objects held together
HELD – ENV           -penetration_tolerance resting contact while being lifted
any other            0                      robot–environment, self, held–arm
==================== ====================== =====================================

MuJoCo's own filters (contype/conaffinity, same or parent body, ``<exclude>``) run first,
so hidden geoms (contype = conaffinity = 0) never produce contacts.
"""

from __future__ import annotations

import logging
import math
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from mj_manipulator.collision.contact_buffer import ContactBuffer
from mj_manipulator.collision.contact_kinds import (
    ARM,
    DEFAULT_PENETRATION_TOLERANCE,
    ENVIRONMENT,
    GRIPPER,
    GROUP_NAMES,
    HELD,
    ContactInfo,
    ContactKind,
    classify_contacts,
    threshold_table,
)
from mj_manipulator.collision.distance_pairs import collidable_moving_pairs
from mj_manipulator.collision.geom_groups import (
    geom_carriers,
    geom_segments,
    robot_groups,
    with_held,
)
from mj_manipulator.collision.grasp_manager import GraspManager
from mj_manipulator.collision.held_objects import (
    HeldObject,
    held_object_names,
    held_objects,
    move_with_carriers,
)
from mj_manipulator.collision.pair_bounds import BoundRows, PairBounds
from mj_manipulator.core.validation import positive, real_array

if TYPE_CHECKING:  # pragma: no cover
    from mj_manipulator.core.protocols import ArmLike

logger = logging.getLogger(__name__)

__all__ = [
    "ARM",
    "DEFAULT_PENETRATION_TOLERANCE",
    "ENVIRONMENT",
    "GRIPPER",
    "HELD",
    "BoundRows",
    "CollisionChecker",
    "ContactInfo",
    "ContactKind",
    "PairBounds",
]

#: Above this many geoms the per-geom-pair threshold table (ngeom² floats) is not built.
_MAX_TABLE_GEOMS = 1024
#: (active-geom key, distance pairs (geom1, geom2, allowance), their bounds).
_PairsCache = tuple[bytes, tuple[np.ndarray, np.ndarray, np.ndarray], PairBounds]


class CollisionChecker:
    """Grasp-aware validity, contacts and clearance for one arm, on a private MjData.

    ``mode="live"`` reads the live ``data`` (other joints, objects, mocap) and the shared
    GraspManager at every query; ``mode="snapshot"`` freezes both at construction.
    Queries never write to the live data. One checker is not thread-safe: give each
    thread or process its own :meth:`snapshot`.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        joint_names: list[str],
        *,
        grasp_manager: GraspManager | None = None,
        gripper_bodies: list[str] | None = None,
        arm_name: str | None = None,
        mode: str = "live",
        penetration_tolerance: float = DEFAULT_PENETRATION_TOLERANCE,
    ) -> None:
        if not isinstance(model, mujoco.MjModel):
            raise TypeError(f"model must be a mujoco.MjModel, got {type(model).__name__}")
        if not isinstance(data, mujoco.MjData):
            raise TypeError(f"data must be a mujoco.MjData, got {type(data).__name__}")
        if isinstance(joint_names, str) or not joint_names:
            raise ValueError("joint_names must be a non-empty list of joint names")
        if mode not in ("live", "snapshot"):
            raise ValueError(f"mode must be 'live' or 'snapshot', got {mode!r}")
        if not np.isfinite(penetration_tolerance) or penetration_tolerance < 0:
            raise ValueError(f"penetration_tolerance must be >= 0 (m), got {penetration_tolerance}")
        if grasp_manager is not None and not isinstance(grasp_manager, GraspManager):
            raise TypeError(
                f"grasp_manager must be a GraspManager, got {type(grasp_manager).__name__}"
            )
        self.model = model
        self.live_data = data
        self.joint_names = list(joint_names)
        self.arm_name = arm_name
        self.penetration_tolerance = float(penetration_tolerance)
        self._joint_ids = self._resolve_joints(joint_names)
        self._arm_qpos = model.jnt_qposadr[self._joint_ids].astype(np.intp)
        first = int(self._arm_qpos[0])
        contiguous = np.array_equal(self._arm_qpos, np.arange(first, first + len(self._arm_qpos)))
        self._arm_index = (
            slice(first, first + len(self._arm_qpos)) if contiguous else self._arm_qpos
        )
        groups = robot_groups(model, self._joint_ids, gripper_bodies)
        self._robot_bodies = groups.robot_bodies
        self._gripper_bodies = groups.gripper_bodies
        self._tip_body = groups.tip_body
        self._body_segment = groups.body_segment
        self._static_group = groups.static_group
        self._threshold = threshold_table(self.penetration_tolerance)
        self._has_pairs = model.npair > 0
        self._data = mujoco.MjData(model)
        self._contacts = self._contact_buffer()
        self._zeros_q = np.zeros(len(self._arm_qpos))
        self._mode = mode
        self._grasp_manager = grasp_manager
        self._frozen_qpos: np.ndarray | None = None
        self._frozen_mocap: tuple[np.ndarray, np.ndarray] | None = None
        self._grasp_version: int | None = None
        self._held: list[HeldObject] = []
        self._geom_group = self._static_group.copy()
        self._pairs_cache: _PairsCache | None = None
        self._tmp3 = np.zeros(3)
        self._tmp4 = np.zeros(4)
        if mode == "snapshot":
            self._freeze(data.qpos, data.mocap_pos, data.mocap_quat)
        self._bind_views()
        self._refresh_grasp_state()

    # ------------------------------------------------------------------ construction
    @classmethod
    def for_arm(
        cls, arm: ArmLike, grasp_manager: GraspManager | None = None, **kwargs
    ) -> CollisionChecker:
        """Checker for an :class:`Arm` (its joints, name, grasp manager)."""
        gm = grasp_manager if grasp_manager is not None else getattr(arm, "grasp_manager", None)
        kwargs.setdefault("arm_name", arm.name)
        return cls(arm.env.model, arm.env.data, arm.config.joint_names, grasp_manager=gm, **kwargs)

    def _resolve_joints(self, joint_names: list[str]) -> np.ndarray:
        ids = []
        for name in joint_names:
            jid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if jid < 0:
                names = [self.model.joint(i).name for i in range(self.model.njnt)]
                raise ValueError(f"joint_names: no joint {name!r}; joints: {names[:40]}")
            ids.append(jid)
        return np.array(ids, dtype=int)

    # ------------------------------------------------------------------ state
    @property
    def mode(self) -> str:
        """``"live"`` or ``"snapshot"``."""
        return self._mode

    @property
    def grasp_manager(self) -> GraspManager | None:
        """The grasp manager consulted (a frozen copy in snapshot mode)."""
        return self._grasp_manager

    @property
    def joint_ids(self) -> np.ndarray:
        """MuJoCo ids of the arm joints, in ``joint_names`` order."""
        return self._joint_ids.copy()

    @property
    def dof(self) -> int:
        """Number of arm joints in a configuration."""
        return len(self._joint_ids)

    @property
    def held_objects(self) -> list[str]:
        """Objects currently treated as part of this robot."""
        self._refresh_grasp_state()
        return [h.name for h in self._held]

    @property
    def robot_body_ids(self) -> np.ndarray:
        """Ids of the robot's bodies (subtree of the first arm joint's body)."""
        return np.flatnonzero(self._robot_bodies)

    @property
    def gripper_body_ids(self) -> np.ndarray:
        """Ids of the bodies treated as gripper."""
        return np.flatnonzero(self._gripper_bodies)

    def geom_group(self, geom_id: int) -> str:
        """Group of a geom under the current grasp state: environment, arm, gripper or held."""
        self._refresh_grasp_state()
        return GROUP_NAMES[int(self._geom_group[geom_id])]

    def _freeze(self, qpos: np.ndarray, mocap_pos: np.ndarray, mocap_quat: np.ndarray) -> None:
        self._frozen_qpos = np.array(qpos, dtype=float)
        self._frozen_mocap = (np.array(mocap_pos, dtype=float), np.array(mocap_quat, dtype=float))
        if self._grasp_manager is not None and not self._grasp_manager.frozen:
            self._grasp_manager = self._grasp_manager.snapshot()

    def _bind_views(self) -> None:
        """Cache the numpy views of the private (and live) data used on every check."""
        d = self._data
        self._qpos = d.qpos
        if self._frozen_qpos is None or self._frozen_mocap is None:
            live = self.live_data
            self._source_qpos: np.ndarray = live.qpos
            src = (live.mocap_pos, live.mocap_quat)
        else:
            self._source_qpos = self._frozen_qpos
            src = self._frozen_mocap
        if self.model.nmocap:
            self._mocap = ((d.mocap_pos, src[0]), (d.mocap_quat, src[1]))
        else:
            self._mocap = ()

    def _load_state(self) -> None:
        """Copy the world state (live or frozen) into the private data."""
        np.copyto(self._qpos, self._source_qpos)
        for dst, src in self._mocap:
            np.copyto(dst, src)

    def _refresh_grasp_state(self) -> None:
        gm = self._grasp_manager
        version = -1 if gm is None else gm.version
        if version == self._grasp_version:
            return
        self._grasp_version = version
        self._held = [] if gm is None else self._collect_held(gm)
        group = with_held(self.model, self._static_group, [h.body_id for h in self._held])
        self._geom_group = group
        self._pair_threshold = self._flat_pair_table(group)
        self._pairs_cache = None
        logger.debug("checker %r holds %s", self.arm_name, [h.name for h in self._held])

    def _flat_pair_table(self, group: np.ndarray) -> np.ndarray | None:
        """Threshold per (geom1 + geom2 * ngeom), or None for models too large for a table."""
        if self.model.ngeom > _MAX_TABLE_GEOMS:
            return None
        return np.ascontiguousarray(self._threshold[group[None, :], group[:, None]].ravel())

    def _contact_buffer(self) -> ContactBuffer | None:
        """Fast contact view of the private data (not for flex models or without a table)."""
        m = self.model
        if m.nflex or m.ngeom > _MAX_TABLE_GEOMS:
            return None
        return ContactBuffer(m, self._data)

    def _collect_held(self, gm: GraspManager) -> list[HeldObject]:
        names = held_object_names(gm, self._robot_bodies, self.arm_name)
        if not names:
            return []
        # Unattached held objects ride on the tip body with their pose in the source state.
        self._load_state()
        mujoco.mj_kinematics(self.model, self._data)
        return held_objects(self.model, self._data, gm, names, self._tip_body)

    # ------------------------------------------------------------------ core
    def _place(self, q: np.ndarray | None) -> mujoco.MjData:
        """Load the world state, set the arm to ``q`` (None keeps it) and move held objects."""
        self._refresh_grasp_state()
        self._load_state()
        d, m = self._data, self.model
        if q is not None:
            self._qpos[self._arm_index] = q
        mujoco.mj_kinematics(m, d)
        if self._held:
            move_with_carriers(d, self._held, self._tmp3, self._tmp4)
            mujoco.mj_kinematics(m, d)
        return d

    def _collides_now(self) -> bool:
        """True when the contacts in the private data contain a collision."""
        table = self._pair_threshold
        buffer = self._contacts
        if buffer is not None and table is not None:
            hit = buffer.any_below(table)
            if hit is not None and not (hit and self._has_pairs):
                return hit  # with explicit pairs a hit is re-checked below (hidden geoms)
        d = self._data
        if d.ncon == 0:
            return False
        con = d.contact
        g1, g2 = con.geom1, con.geom2
        if table is not None:
            bad = con.dist < table.take(g1 + g2 * self.model.ngeom)
        else:
            group = self._geom_group
            bad = con.dist < self._threshold[group[g1], group[g2]]
        if self._has_pairs and bad.any():
            m = self.model
            visible = (m.geom_contype | m.geom_conaffinity) != 0
            bad &= visible[g1] & visible[g2]
        return bool(bad.any())

    def is_valid_unchecked(self, q: np.ndarray) -> bool:
        """:meth:`is_valid` for a ``q`` the caller has checked (a float array of shape (dof,)).

        The planners' inner loops call this; :meth:`_place`, :meth:`_collides_now` and the
        grasp-state refresh are inlined (each call layer costs about 0.1 µs here).
        """
        gm = self._grasp_manager
        if (-1 if gm is None else gm.version) != self._grasp_version:
            self._refresh_grasp_state()
        qpos = self._qpos
        np.copyto(qpos, self._source_qpos)
        if self._mocap:
            for dst, src in self._mocap:
                np.copyto(dst, src)
        qpos[self._arm_index] = q
        m, d = self.model, self._data
        mujoco.mj_kinematics(m, d)
        if self._held:
            move_with_carriers(d, self._held, self._tmp3, self._tmp4)
            mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        buffer, table = self._contacts, self._pair_threshold
        if buffer is not None and table is not None:
            hit = buffer.any_below(table)
            if hit is not None and not (hit and self._has_pairs):
                return not hit
        return not self._collides_now()

    def _as_q(self, q, name: str = "q") -> np.ndarray:
        """``q`` as a finite real vector of the arm's dof (one check at each public entry).

        A float64 array of the right shape passes on a scalar finiteness test of its values
        (cheaper than numpy's on a few floats); anything else goes to ``real_array``.
        """
        zeros = self._zeros_q
        if (
            type(q) is np.ndarray
            and q.dtype == zeros.dtype
            and q.shape == zeros.shape
            and all(map(math.isfinite, q.tolist()))
        ):
            return q
        return real_array(q, name, shape=zeros.shape)

    # ------------------------------------------------------------------ public queries
    def is_valid(self, q) -> bool:
        """True when the arm at ``q`` (with held objects) is free of disallowed contacts.

        ``q`` must be a finite vector of the arm's dof (TypeError/ValueError otherwise).
        """
        return self.is_valid_unchecked(self._as_q(q))

    def is_valid_batch(self, qs) -> np.ndarray:
        """``is_valid`` for every row of an (N, dof) array; returns a bool array of length N."""
        qs = real_array(qs, "qs", shape=(-1, len(self._arm_qpos)))
        out = np.empty(qs.shape[0], dtype=bool)
        for i in range(qs.shape[0]):
            out[i] = self.is_valid_unchecked(qs[i])
        return out

    def is_arm_in_collision(self) -> bool:
        """True when the current state (live data, or the frozen snapshot) has a collision."""
        mujoco.mj_collision(self.model, self._place(None))
        return self._collides_now()

    def get_contacts(self, q=None, *, include_allowed: bool = True) -> list[ContactInfo]:
        """Contacts at ``q`` (default: current arm state), named and classified.

        With ``include_allowed=False`` only the contacts that make ``q`` invalid are listed.
        """
        d = self._place(None if q is None else self._as_q(q))
        mujoco.mj_collision(self.model, d)
        return classify_contacts(
            self.model, d, self._geom_group, self._threshold, include_allowed=include_allowed
        )

    # ------------------------------------------------------------------ clearance
    def distance_pairs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Geom pairs (g1, g2, allowance) whose distance bounds the clearance.

        A pair is listed when MuJoCo would collide it (contype/conaffinity, body and parent
        filters, excludes, or an explicit ``<pair>``), its contact would count as a
        collision, and the arm joints can change its relative pose. ``allowance`` is the
        penetration that pair may have (the tolerance for held ↔ environment, else 0).
        Pairs that stay rigid relative to each other (e.g. two gripper bodies) are left out:
        their distance is constant along any arm motion, and ``is_valid`` still checks them;
        so are a body and its direct parent (:mod:`~mj_manipulator.collision.distance_pairs`).
        """
        return self._pairs()[1]

    def _pairs(self) -> _PairsCache:
        """(active-geom key, distance pairs, their bounds), rebuilt when either changed."""
        self._refresh_grasp_state()
        m = self.model
        active = (m.geom_contype | m.geom_conaffinity) != 0
        key = active.tobytes()
        cache = self._pairs_cache
        if cache is None or cache[0] != key:
            pairs = collidable_moving_pairs(
                m, active, self._geom_group, self._segment_of_geoms(), self._threshold
            )
            cache = (key, pairs, PairBounds(m, *pairs))
            self._pairs_cache = cache
        return cache

    def _segment_of_geoms(self) -> np.ndarray:
        held = [(h.body_id, h.carrier_body_id) for h in self._held]
        return geom_segments(self.model, self._body_segment, held)

    def geom_carrier_bodies(self) -> np.ndarray:
        """Per geom, the body whose motion moves it: its own, or a held object's carrier."""
        self._refresh_grasp_state()
        return geom_carriers(self.model, [(h.body_id, h.carrier_body_id) for h in self._held])

    def geom_driving_joints(self) -> np.ndarray:
        """Per geom, the index into ``joint_names`` of the last arm joint moving it (-1: none)."""
        self._refresh_grasp_state()
        return self._segment_of_geoms() - 1

    def clearance(self, q, max_distance: float = 0.1) -> float:
        """Lower bound on the distance from the robot (and held objects) to what it may not touch.

        Returns the smallest ``signed distance + allowance`` over :meth:`distance_pairs`,
        capped at ``max_distance``; negative means a disallowed penetration. The planner
        can certify a segment when every sample has clearance >= d/2 and no robot point
        moves more than d between adjacent samples.
        """
        max_distance = positive(max_distance, "max_distance")
        bounds = self._pairs()[2]
        return bounds.smallest_distance(self.model, self._place(self._as_q(q)), max_distance)

    # ------------------------------------------------------------------ kinematics access
    def forward(self, q=None) -> mujoco.MjData:
        """Private data posed at ``q`` with held objects moved (read it, do not keep it)."""
        return self._place(None if q is None else self._as_q(q))

    def forward_unchecked(self, q: np.ndarray | None) -> mujoco.MjData:
        """``forward`` without the argument check (the planner's and certifiers' inner loops)."""
        return self._place(q)

    # ------------------------------------------------------------------ snapshots
    def snapshot(self) -> CollisionChecker:
        """A snapshot-mode copy: frozen world state and grasp state, and its own MjData."""
        other = CollisionChecker.__new__(CollisionChecker)
        other.__dict__.update(self.__dict__)
        other._data = mujoco.MjData(self.model)
        other._contacts = other._contact_buffer()
        other._mode = "snapshot"
        other._tmp3 = np.zeros(3)
        other._tmp4 = np.zeros(4)
        other._grasp_version = None
        other._pairs_cache = None
        other._geom_group = self._static_group.copy()
        other._held = []
        if self._frozen_qpos is None or self._frozen_mocap is None:
            live = self.live_data
            other._freeze(live.qpos, live.mocap_pos, live.mocap_quat)
        else:
            mocap_pos, mocap_quat = self._frozen_mocap
            other._frozen_qpos = self._frozen_qpos.copy()
            other._frozen_mocap = (mocap_pos.copy(), mocap_quat.copy())
        other._bind_views()
        other._refresh_grasp_state()
        return other

    def __getstate__(self) -> dict:
        if self._mode != "snapshot":
            raise TypeError("only snapshot-mode checkers can be pickled; call snapshot() first")
        state = self.__dict__.copy()
        for key in ("_data", "live_data", "_qpos", "_source_qpos", "_mocap", "_contacts"):
            state[key] = None
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._data = mujoco.MjData(self.model)
        self._contacts = self._contact_buffer()
        self._bind_views()

    def __repr__(self) -> str:
        return (
            f"CollisionChecker(arm={self.arm_name!r}, dof={self.dof}, mode={self._mode!r}, "
            f"held={[h.name for h in self._held]})"
        )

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
from dataclasses import dataclass
from enum import StrEnum
from typing import TYPE_CHECKING, NamedTuple

import mujoco
import numpy as np

from mj_manipulator.collision.grasp_manager import GraspManager
from mj_manipulator.core.free_joints import free_joint_of
from mj_manipulator.core.mujoco_model import display_name, subtree_mask

if TYPE_CHECKING:  # pragma: no cover
    from mj_manipulator.core.protocols import ArmLike

logger = logging.getLogger(__name__)

#: Default allowance (m) for a held object pressing into a surface it rests on.
#: MuJoCo's default soft contacts let a resting 0.3 kg can sink 0.12 mm and a 2 kg box
#: 1.3 mm into a table (measured, timestep 2 ms); 2 mm covers objects up to the Franka's
#: payload while staying far below any real interpenetration of cm-sized objects.
DEFAULT_PENETRATION_TOLERANCE = 0.002

ENVIRONMENT, ARM, GRIPPER, HELD = 0, 1, 2, 3
#: Above this many geoms the per-geom-pair threshold table (ngeom² floats) is not built.
_MAX_TABLE_GEOMS = 1024
#: Slack (m) subtracted from bounding-volume distance bounds to absorb rounding.
_BOUND_SLACK = 1e-6
_GROUP_NAMES = ("environment", "arm", "gripper", "held")
_PLANE = int(mujoco.mjtGeom.mjGEOM_PLANE)
_BOUNDED_TYPES = {
    int(mujoco.mjtGeom.mjGEOM_SPHERE),
    int(mujoco.mjtGeom.mjGEOM_CAPSULE),
    int(mujoco.mjtGeom.mjGEOM_ELLIPSOID),
    int(mujoco.mjtGeom.mjGEOM_CYLINDER),
    int(mujoco.mjtGeom.mjGEOM_BOX),
    int(mujoco.mjtGeom.mjGEOM_MESH),
}


class ContactKind(StrEnum):
    """How a contact between two geom groups is treated."""

    ENVIRONMENT = "environment"  # environment ↔ environment: ignored
    ROBOT_ENVIRONMENT = "robot_environment"  # arm or gripper ↔ environment: collision
    SELF = "self"  # robot ↔ robot: collision
    HELD_ARM = "held_arm"  # held object ↔ arm link: collision
    HELD_ENVIRONMENT = "held_environment"  # collision beyond the penetration tolerance
    GRIPPER_HELD = "gripper_held"  # allowed
    HELD_HELD = "held_held"  # allowed
    HIDDEN = "hidden"  # a geom with contype = conaffinity = 0 (explicit pair): ignored


@dataclass(frozen=True)
class ContactInfo:
    """One MuJoCo contact, by names, with its penetration depth and classification."""

    geom1: str
    geom2: str
    body1: str
    body2: str
    geom1_id: int
    geom2_id: int
    penetration: float
    kind: ContactKind
    in_collision: bool


def _kind_table() -> list[list[ContactKind]]:
    E, R, S = ContactKind.ENVIRONMENT, ContactKind.ROBOT_ENVIRONMENT, ContactKind.SELF
    HA, HE = ContactKind.HELD_ARM, ContactKind.HELD_ENVIRONMENT
    GH, HH = ContactKind.GRIPPER_HELD, ContactKind.HELD_HELD
    #        ENV  ARM  GRIP HELD
    return [
        [E, R, R, HE],  # ENV
        [R, S, S, HA],  # ARM
        [R, S, S, GH],  # GRIPPER
        [HE, HA, GH, HH],  # HELD
    ]


def _threshold_table(tolerance: float) -> np.ndarray:
    kinds = _kind_table()
    table = np.zeros((4, 4))
    for i in range(4):
        for j in range(4):
            k = kinds[i][j]
            if k in (ContactKind.ENVIRONMENT, ContactKind.GRIPPER_HELD, ContactKind.HELD_HELD):
                table[i, j] = -np.inf
            elif k is ContactKind.HELD_ENVIRONMENT:
                table[i, j] = -tolerance
    return table


@dataclass(frozen=True)
class _Held:
    """A held object as the checker moves it: carrier body and the fixed relative pose."""

    name: str
    body_id: int
    qpos_adr: int
    carrier_body_id: int
    pos_carrier: np.ndarray  # object origin in the carrier frame
    quat_carrier: np.ndarray  # object orientation in the carrier frame (w, x, y, z)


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
        self._build_static_groups(gripper_bodies)
        self._threshold = _threshold_table(self.penetration_tolerance)
        self._has_pairs = model.npair > 0
        self._data = mujoco.MjData(model)
        self._mode = mode
        self._grasp_manager = grasp_manager
        self._frozen_qpos: np.ndarray | None = None
        self._frozen_mocap: tuple[np.ndarray, np.ndarray] | None = None
        self._grasp_version: int | None = None
        self._held: list[_Held] = []
        self._geom_group = self._static_group.copy()
        self._pairs_cache: tuple[bytes, tuple[np.ndarray, ...], PairBounds] | None = None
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

    def _build_static_groups(self, gripper_bodies: list[str] | None) -> None:
        model = self.model
        first_body = int(model.jnt_bodyid[self._joint_ids[0]])
        last_body = int(model.jnt_bodyid[self._joint_ids[-1]])
        robot = subtree_mask(model, first_body)
        if gripper_bodies is None:
            gripper = subtree_mask(model, last_body, include_roots=False)
        else:
            gripper = np.zeros(model.nbody, dtype=bool)
            for name in gripper_bodies:
                bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
                if bid < 0:
                    raise ValueError(f"gripper_bodies: no body named {name!r}")
                if not robot[bid]:
                    raise ValueError(f"gripper_bodies: body {name!r} is not part of the robot")
                gripper[bid] = True
        body_group = np.full(model.nbody, ENVIRONMENT, dtype=np.intp)
        body_group[robot] = ARM
        body_group[gripper] = GRIPPER
        self._robot_bodies = robot
        self._gripper_bodies = gripper
        self._tip_body = last_body
        self._body_segment = self._segments(robot)
        self._static_group = body_group[model.geom_bodyid]

    def _segments(self, robot: np.ndarray) -> np.ndarray:
        """Per body: 1 + index of the deepest arm joint above it (0 outside the robot)."""
        model = self.model
        joint_of_body = {int(model.jnt_bodyid[j]): k for k, j in enumerate(self._joint_ids)}
        seg = np.zeros(model.nbody, dtype=int)
        for b in range(1, model.nbody):
            if not robot[b]:
                continue
            k = joint_of_body.get(b)
            seg[b] = k + 1 if k is not None else seg[model.body_parentid[b]]
        return seg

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
        return _GROUP_NAMES[int(self._geom_group[geom_id])]

    def _freeze(self, qpos: np.ndarray, mocap_pos: np.ndarray, mocap_quat: np.ndarray) -> None:
        self._frozen_qpos = np.array(qpos, dtype=float)
        self._frozen_mocap = (np.array(mocap_pos, dtype=float), np.array(mocap_quat, dtype=float))
        if self._grasp_manager is not None and not self._grasp_manager.frozen:
            self._grasp_manager = self._grasp_manager.snapshot()

    def _bind_views(self) -> None:
        """Cache the numpy views of the private (and live) data used on every check."""
        d = self._data
        self._qpos = d.qpos
        live = self.live_data if self._frozen_qpos is None else None
        self._source_qpos = live.qpos if live is not None else self._frozen_qpos
        if self.model.nmocap:
            src = (live.mocap_pos, live.mocap_quat) if live is not None else self._frozen_mocap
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
        group = self._static_group.copy()
        for h in self._held:
            group[subtree_mask(self.model, h.body_id)[self.model.geom_bodyid]] = HELD
        self._geom_group = group
        self._pair_threshold = self._flat_pair_table(group)
        self._pairs_cache = None
        logger.debug("checker %r holds %s", self.arm_name, [h.name for h in self._held])

    def _flat_pair_table(self, group: np.ndarray) -> np.ndarray | None:
        """Threshold per (geom1 * ngeom + geom2), or None for models too large for a table."""
        if self.model.ngeom > _MAX_TABLE_GEOMS:
            return None
        return np.ascontiguousarray(self._threshold[group[:, None], group[None, :]].ravel())

    def _collect_held(self, gm: GraspManager) -> list[_Held]:
        model = self.model
        attachments = gm.attachments
        grasped = gm.grasped_objects
        names = []
        for obj in dict.fromkeys([*attachments, *grasped]):
            att = attachments.get(obj)
            if att is not None and self._robot_bodies[att.body_id]:
                names.append(obj)
            elif obj in grasped and att is None:
                if self.arm_name is None or grasped[obj] == self.arm_name:
                    names.append(obj)
            elif obj in grasped and self.arm_name is not None and grasped[obj] == self.arm_name:
                logger.warning(
                    "object %r held by %r is attached to a body outside that arm; treating it "
                    "as environment",
                    obj,
                    grasped[obj],
                )
        if not names:
            return []
        # Unattached held objects ride on the tip body with their pose in the source state.
        self._load_state()
        mujoco.mj_kinematics(model, self._data)
        held = []
        for obj in names:
            att = attachments.get(obj)
            body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, obj)
            jid = free_joint_of(model, body_id)
            if jid is None:
                raise ValueError(f"held object {obj!r} has no free joint")
            if att is not None:
                carrier, T = att.body_id, att.T_body_object
            else:
                carrier = self._tip_body
                T = _relative_pose(self._data, carrier, body_id)
            quat = np.zeros(4)
            mujoco.mju_mat2Quat(quat, np.ascontiguousarray(T[:3, :3]).reshape(9))
            held.append(
                _Held(
                    name=obj,
                    body_id=body_id,
                    qpos_adr=int(model.jnt_qposadr[jid]),
                    carrier_body_id=int(carrier),
                    pos_carrier=np.array(T[:3, 3]),
                    quat_carrier=quat,
                )
            )
        return held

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
            tmp3, tmp4 = self._tmp3, self._tmp4
            for h in self._held:
                c = h.carrier_body_id
                mujoco.mju_rotVecQuat(tmp3, h.pos_carrier, d.xquat[c])
                a = h.qpos_adr
                d.qpos[a : a + 3] = d.xpos[c] + tmp3
                mujoco.mju_mulQuat(tmp4, d.xquat[c], h.quat_carrier)
                d.qpos[a + 3 : a + 7] = tmp4
            mujoco.mj_kinematics(m, d)
        return d

    def _collides_now(self) -> bool:
        """True when the contacts in the private data contain a collision."""
        d = self._data
        if d.ncon == 0:
            return False
        con = d.contact
        g1, g2 = con.geom1, con.geom2
        table = self._pair_threshold
        if table is not None:
            bad = con.dist < table.take(g1 * self.model.ngeom + g2)
        else:
            group = self._geom_group
            bad = con.dist < self._threshold[group[g1], group[g2]]
        if self._has_pairs and bad.any():
            m = self.model
            visible = (m.geom_contype | m.geom_conaffinity) != 0
            bad &= visible[g1] & visible[g2]
        return bool(bad.any())

    def _check(self, q: np.ndarray | None) -> bool:
        d = self._place(q)
        mujoco.mj_collision(self.model, d)
        return not self._collides_now()

    def _as_q(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (len(self._arm_qpos),):
            raise ValueError(f"q must have shape ({len(self._arm_qpos)},), got {q.shape}")
        return q

    # ------------------------------------------------------------------ public queries
    def is_valid(self, q) -> bool:
        """True when the arm at ``q`` (with held objects) is free of disallowed contacts."""
        return self._check(self._as_q(q))

    def is_valid_batch(self, qs) -> np.ndarray:
        """``is_valid`` for every row of an (N, dof) array; returns a bool array of length N."""
        qs = np.asarray(qs, dtype=float)
        if qs.ndim != 2 or qs.shape[1] != len(self._arm_qpos):
            raise ValueError(f"qs must have shape (N, {len(self._arm_qpos)}), got {qs.shape}")
        out = np.empty(qs.shape[0], dtype=bool)
        for i in range(qs.shape[0]):
            out[i] = self._check(qs[i])
        return out

    def is_arm_in_collision(self) -> bool:
        """True when the current state (live data, or the frozen snapshot) has a collision."""
        return not self._check(None)

    def get_contacts(self, q=None, *, include_allowed: bool = True) -> list[ContactInfo]:
        """Contacts at ``q`` (default: current arm state), named and classified.

        With ``include_allowed=False`` only the contacts that make ``q`` invalid are listed.
        """
        d = self._place(None if q is None else self._as_q(q))
        m = self.model
        mujoco.mj_collision(m, d)
        kinds = _kind_table()
        out = []
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            a, b = int(self._geom_group[g1]), int(self._geom_group[g2])
            hidden = not (m.geom_contype[g1] or m.geom_conaffinity[g1]) or not (
                m.geom_contype[g2] or m.geom_conaffinity[g2]
            )
            kind = ContactKind.HIDDEN if hidden else kinds[a][b]
            bad = (not hidden) and bool(c.dist < self._threshold[a, b])
            if not bad and not include_allowed:
                continue
            out.append(
                ContactInfo(
                    geom1=display_name(m, mujoco.mjtObj.mjOBJ_GEOM, g1, "geom"),
                    geom2=display_name(m, mujoco.mjtObj.mjOBJ_GEOM, g2, "geom"),
                    body1=display_name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.geom_bodyid[g1]), "body"),
                    body2=display_name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.geom_bodyid[g2]), "body"),
                    geom1_id=g1,
                    geom2_id=g2,
                    penetration=float(-c.dist),
                    kind=kind,
                    in_collision=bad,
                )
            )
        return out

    # ------------------------------------------------------------------ clearance
    def distance_pairs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Geom pairs (g1, g2, allowance) whose distance bounds the clearance.

        A pair is listed when MuJoCo would collide it (contype/conaffinity, body and parent
        filters, excludes, or an explicit ``<pair>``), its contact would count as a
        collision, and the arm joints can change its relative pose. ``allowance`` is the
        penetration that pair may have (the tolerance for held ↔ environment, else 0).
        Pairs that stay rigid relative to each other (e.g. two gripper bodies) are left out:
        their distance is constant along any arm motion, and ``is_valid`` still checks them.
        A body and its direct parent are left out too, even when the parent is welded to
        the world (MuJoCo's parent filter keeps that pair, e.g. Panda ``link1`` ↔ ``link0``,
        1 mm apart at every ``joint1`` angle).
        """
        self._refresh_grasp_state()
        m = self.model
        active = (m.geom_contype | m.geom_conaffinity) != 0
        key = active.tobytes()
        if self._pairs_cache is None or self._pairs_cache[0] != key:
            g1, g2, allowance = self._build_pairs(active)
            self._pairs_cache = (
                key,
                (g1, g2, allowance),
                PairBounds(self.model, g1, g2, allowance),
            )
        return self._pairs_cache[1]

    def _segment_of_geoms(self) -> np.ndarray:
        m = self.model
        seg = self._body_segment[m.geom_bodyid].copy()
        for h in self._held:
            geoms = subtree_mask(m, h.body_id)[m.geom_bodyid]
            seg[geoms] = self._body_segment[h.carrier_body_id]
        return seg

    def geom_driving_joints(self) -> np.ndarray:
        """Per geom, the index into ``joint_names`` of the last arm joint moving it (-1: none)."""
        self._refresh_grasp_state()
        return self._segment_of_geoms() - 1

    def _build_pairs(self, active: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        m = self.model
        group = self._geom_group
        seg = self._segment_of_geoms()
        body = m.geom_bodyid
        weld = m.body_weldid
        parent = m.body_parentid
        weld_parent = weld[m.body_parentid[weld]]
        filter_parent = not (m.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_FILTERPARENT))
        excluded = {int(s) for s in m.exclude_signature}
        moving = np.flatnonzero(active & (group != ENVIRONMENT))
        others = np.flatnonzero(active)
        g1s, g2s, tols = [], [], []
        seen = set()
        for g1 in moving:
            for g2 in others:
                if g1 == g2 or (min(g1, g2), max(g1, g2)) in seen:
                    continue
                a, b = group[g1], group[g2]
                thr = self._threshold[a, b]
                if thr == -np.inf or seg[g1] == seg[g2]:
                    continue
                if not (
                    (m.geom_contype[g1] & m.geom_conaffinity[g2])
                    or (m.geom_contype[g2] & m.geom_conaffinity[g1])
                ):
                    continue
                b1, b2 = int(body[g1]), int(body[g2])
                w1, w2 = int(weld[b1]), int(weld[b2])
                if w1 == w2:
                    continue
                if filter_parent and (
                    (w1 != 0 and w2 != 0 and (w1 == weld_parent[b2] or w2 == weld_parent[b1]))
                    or (b1 != 0 and parent[b2] == b1)
                    or (b2 != 0 and parent[b1] == b2)
                ):
                    continue
                lo, hi = min(b1, b2), max(b1, b2)
                if ((lo << 16) + hi) in excluded:
                    continue
                seen.add((min(g1, g2), max(g1, g2)))
                g1s.append(g1)
                g2s.append(g2)
                tols.append(-thr)
        for p in range(m.npair):  # explicit pairs bypass the filters above
            g1, g2 = int(m.pair_geom1[p]), int(m.pair_geom2[p])
            key = (min(g1, g2), max(g1, g2))
            thr = self._threshold[group[g1], group[g2]]
            if key in seen or thr == -np.inf or seg[g1] == seg[g2]:
                continue
            seen.add(key)
            g1s.append(g1)
            g2s.append(g2)
            tols.append(-thr)
        out = (
            np.array(g1s, dtype=np.intp),
            np.array(g2s, dtype=np.intp),
            np.array(tols, dtype=float),
        )
        for arr in out:
            arr.setflags(write=False)
        return out

    def clearance(self, q, max_distance: float = 0.1) -> float:
        """Lower bound on the distance from the robot (and held objects) to what it may not touch.

        Returns the smallest ``signed distance + allowance`` over :meth:`distance_pairs`,
        capped at ``max_distance``; negative means a disallowed penetration. The planner
        can certify a segment when every sample has clearance >= d/2 and no robot point
        moves more than d between adjacent samples.
        """
        if not np.isfinite(max_distance) or max_distance <= 0:
            raise ValueError(f"max_distance must be > 0 (m), got {max_distance}")
        self.distance_pairs()
        pairs = self._pairs_cache[2]
        g1, g2, allowance = pairs.geom1, pairs.geom2, pairs.allowance
        d = self._place(self._as_q(q))
        if g1.size == 0:
            return float(max_distance)
        lower = pairs.lower_bounds(self.model, d) + allowance
        order = np.argsort(lower)
        best = float(max_distance)
        m = self.model
        for k in order:
            if lower[k] >= best:
                break
            tol = allowance[k]
            dist = mujoco.mj_geomDistance(m, d, int(g1[k]), int(g2[k]), best - tol, None) + tol
            if dist < best:
                best = dist
        return float(best)

    # ------------------------------------------------------------------ kinematics access
    def forward(self, q=None) -> mujoco.MjData:
        """Private data posed at ``q`` with held objects moved (read it, do not keep it)."""
        return self._place(None if q is None else self._as_q(q))

    # ------------------------------------------------------------------ snapshots
    def snapshot(self) -> CollisionChecker:
        """A snapshot-mode copy: frozen world state and grasp state, and its own MjData."""
        other = CollisionChecker.__new__(CollisionChecker)
        other.__dict__.update(self.__dict__)
        other._data = mujoco.MjData(self.model)
        other._mode = "snapshot"
        other._tmp3 = np.zeros(3)
        other._tmp4 = np.zeros(4)
        other._grasp_version = None
        other._pairs_cache = None
        other._geom_group = self._static_group.copy()
        other._held = []
        if self._frozen_qpos is None:
            live = self.live_data
            other._freeze(live.qpos, live.mocap_pos, live.mocap_quat)
        else:
            other._frozen_qpos = self._frozen_qpos.copy()
            other._frozen_mocap = (self._frozen_mocap[0].copy(), self._frozen_mocap[1].copy())
        other._bind_views()
        other._refresh_grasp_state()
        return other

    def __getstate__(self) -> dict:
        if self._mode != "snapshot":
            raise TypeError("only snapshot-mode checkers can be pickled; call snapshot() first")
        state = self.__dict__.copy()
        for key in ("_data", "live_data", "_qpos", "_source_qpos", "_mocap"):
            state[key] = None
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._data = mujoco.MjData(self.model)
        self._bind_views()

    def __repr__(self) -> str:
        return (
            f"CollisionChecker(arm={self.arm_name!r}, dof={self.dof}, mode={self._mode!r}, "
            f"held={[h.name for h in self._held]})"
        )


class BoundRows(NamedTuple):
    """Which pairs :meth:`PairBounds.bounds` fills, as index arrays (from ``select``)."""

    box_rows: np.ndarray  # pairs of bounded geoms: bounding spheres and world boxes
    box_a: np.ndarray  # their geoms, as indices into PairBounds.geoms
    box_b: np.ndarray
    box_rsum: np.ndarray  # sums of their bounding-sphere radii
    planes: list  # (rows, plane geom, other geom, other's radius) per plane side


class PairBounds:
    """Vectorised bounds on geom-pair signed distances: bounding spheres, world AABBs, planes.

    Lower bounds never exceed what ``mj_geomDistance`` reports; upper bounds come from the
    geoms' centres lying inside them (primitives; mesh geoms are centred on their convex
    hull's centre of mass), so the signed distance is at most the centre distance (for a
    plane, the centre's height above it). Pairs of other types get (-inf, +inf).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        g1: np.ndarray,
        g2: np.ndarray,
        allowance: np.ndarray | None = None,
    ) -> None:
        self.geom1, self.geom2, self.allowance = g1, g2, allowance
        self.geoms, inverse = np.unique(np.concatenate([g1, g2]), return_inverse=True)
        self.i1, self.i2 = inverse[: g1.size], inverse[g1.size :]
        types = model.geom_type[self.geoms]
        self.rbound = model.geom_rbound[self.geoms].astype(float)
        self.aabb_center = np.ascontiguousarray(model.geom_aabb[self.geoms, :3])
        self.aabb_half = np.ascontiguousarray(model.geom_aabb[self.geoms, 3:])
        self._plane = types == _PLANE
        self._bounded = np.isin(types, list(_BOUNDED_TYPES))
        self.every_pair = self.select(np.arange(g1.size))

    def select(self, rows: np.ndarray) -> BoundRows:
        """Index arrays for bounding only the pairs ``rows``."""
        i1, i2 = self.i1[rows], self.i2[rows]
        bounded1, bounded2 = self._bounded[i1], self._bounded[i2]
        box = bounded1 & bounded2
        a, b = i1[box], i2[box]
        planes = []
        for sel, plane, other in (
            (self._plane[i1] & bounded2, i1, i2),
            (self._plane[i2] & bounded1, i2, i1),
        ):
            if sel.any():
                planes.append((rows[sel], plane[sel], other[sel], self.rbound[other[sel]]))
        return BoundRows(rows[box], a, b, self.rbound[a] + self.rbound[b], planes)

    def bounds(
        self, pos: np.ndarray, rot: np.ndarray, rows: BoundRows | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper), each (K, pairs), for K poses of :attr:`geoms`.

        ``pos`` (K, G, 3) and ``rot`` (K, G, 3, 3) are the geoms' world positions and
        rotations in the order of :attr:`geoms`; pairs outside ``rows`` (default: all) get
        (-inf, +inf).
        """
        sel = self.every_pair if rows is None else rows
        K = pos.shape[0]
        lower = np.full((K, self.i1.size), -np.inf)
        upper = np.full((K, self.i1.size), np.inf)
        if sel.box_rows.size:
            # world-aligned boxes once per geom (far fewer geoms than pairs), then per pair
            C = pos + (rot @ self.aabb_center[:, :, None])[..., 0]
            H = (np.abs(rot) @ self.aabb_half[:, :, None])[..., 0]
            a, b = sel.box_a, sel.box_b
            gap = np.abs(C[:, a] - C[:, b]) - H[:, a] - H[:, b]
            # Separated boxes: Euclidean gap. Overlapping boxes: the contents can be pulled
            # apart along the axis of least overlap, so depth <= that overlap.
            worst = gap.max(axis=2)
            np.maximum(gap, 0.0, out=gap)
            boxed = np.where(worst > 0, np.sqrt((gap * gap).sum(axis=2)), worst)
            diff = pos[:, a] - pos[:, b]
            centre = np.sqrt((diff * diff).sum(axis=2))
            lower[:, sel.box_rows] = np.maximum(boxed, centre - sel.box_rsum)
            upper[:, sel.box_rows] = centre
        for rows_, plane, other, r_other in sel.planes:
            normal = rot[:, plane][..., 2]  # the planes' z axes (K, rows, 3)
            height = ((pos[:, other] - pos[:, plane]) * normal).sum(axis=2)
            lower[:, rows_] = height - r_other
            upper[:, rows_] = height
        return lower, upper

    def lower_bounds(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        """Per pair, a value <= the signed distance MuJoCo's mj_geomDistance reports."""
        pos = data.geom_xpos[self.geoms][None]
        rot = data.geom_xmat[self.geoms].reshape(1, -1, 3, 3)
        return self.bounds(pos, rot)[0][0] - _BOUND_SLACK


def _relative_pose(data: mujoco.MjData, body_a: int, body_b: int) -> np.ndarray:
    """Pose of body b in the frame of body a (4x4), from current kinematics."""
    Ta = np.eye(4)
    Ta[:3, :3] = data.xmat[body_a].reshape(3, 3)
    Ta[:3, 3] = data.xpos[body_a]
    Tb = np.eye(4)
    Tb[:3, :3] = data.xmat[body_b].reshape(3, 3)
    Tb[:3, 3] = data.xpos[body_b]
    return np.linalg.inv(Ta) @ Tb

"""Grasp bookkeeping: which arm holds which object, and kinematic attachments to bodies.

Objects are MuJoCo bodies that own a free joint, named by body name. Two independent
records are kept:

* *grasped* – ``object -> arm name``: the object is held by that arm. Collision checking
  treats it as part of that arm's robot.
* *attached* – ``object -> (body, T_body_object)``: the object follows ``body`` rigidly.
  :meth:`GraspManager.update_attached_poses` writes the object's free-joint ``qpos`` from
  the body's current pose (kinematic execution, planning forks, collision checking).

The normal lifecycle is grasp -> ``mark_grasped`` -> ``attach_object`` -> plan/move ->
release -> ``mark_released`` -> ``detach_object``.

Arms register their names (an ``Arm`` built with a grasp manager does it itself; so do the
``arms`` given to the constructor); once any is registered, ``mark_grasped`` refuses other
names. Objects attach only to robot bodies: bodies moved by a joint (or mocap) that are not
themselves part of a free object; a table, the world or another object is refused.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable
from dataclasses import dataclass

import mujoco
import numpy as np

from mj_manipulator.core.free_joints import free_joint_bodies, write_free_joint_pose

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Attachment:
    """A rigid attachment of an object body to a carrier body, fixed at attach time."""

    object_name: str
    body_name: str
    object_body_id: int
    body_id: int
    qpos_adr: int
    dof_adr: int
    T_body_object: np.ndarray

    def object_pose(self, body_xpos: np.ndarray, body_xmat: np.ndarray) -> np.ndarray:
        """World pose (4x4) of the object from the carrier body's world position and rotation."""
        T = np.eye(4)
        T[:3, :3] = body_xmat.reshape(3, 3)
        T[:3, 3] = body_xpos
        return T @ self.T_body_object


def _robot_bodies(model: mujoco.MjModel, objects: dict[str, int]) -> frozenset[int]:
    """Bodies moved by a hinge/slide joint or mocap, outside every free object's subtree."""
    object_roots = {int(model.jnt_bodyid[j]) for j in objects.values()}
    out = set()
    for body in range(1, model.nbody):
        moved, inside_object = False, False
        b = body
        while b > 0:
            if b in object_roots:
                inside_object = True
                break
            moved = moved or model.body_jntnum[b] > 0 or model.body_mocapid[b] >= 0
            b = int(model.body_parentid[b])
        if moved and not inside_object:
            out.add(body)
    return frozenset(out)


def body_pose(data: mujoco.MjData, body_id: int) -> np.ndarray:
    """World pose (4x4) of a body from ``data.xpos`` / ``data.xmat`` (needs current kinematics)."""
    T = np.eye(4)
    T[:3, :3] = data.xmat[body_id].reshape(3, 3)
    T[:3, 3] = data.xpos[body_id]
    return T


class GraspManager:
    """Tracks which arm holds which object and which objects follow which body.

    ``model`` and ``data`` are the live simulation; ``data`` is read (never stepped) when an
    attachment is recorded and is the default target of :meth:`update_attached_poses`.
    """

    def __init__(
        self, model: mujoco.MjModel, data: mujoco.MjData, *, arms: Iterable[str] = ()
    ) -> None:
        if not isinstance(model, mujoco.MjModel):
            raise TypeError(f"model must be a mujoco.MjModel, got {type(model).__name__}")
        if not isinstance(data, mujoco.MjData):
            raise TypeError(f"data must be a mujoco.MjData, got {type(data).__name__}")
        self.model = model
        self.data = data
        self._objects = free_joint_bodies(model)
        self._grasped: dict[str, str] = {}
        self._attachments: dict[str, Attachment] = {}
        self._frozen = False
        self._version = 0
        self._scratch: mujoco.MjData | None = None
        self._arms: set[str] = set()
        self._robot_bodies = _robot_bodies(model, self._objects)
        for arm in arms:
            self.register_arm(arm)

    # ------------------------------------------------------------------ resolution
    def register_arm(self, name: str) -> None:
        """Accept ``name`` as an arm that can hold objects (registering again is harmless)."""
        if not isinstance(name, str) or not name:
            raise TypeError(f"arm must be a non-empty arm name (str), got {name!r}")
        self._arms.add(name)

    @property
    def arm_names(self) -> list[str]:
        """The registered arm names (empty: any name is accepted)."""
        return sorted(self._arms)

    def _object(self, obj: str) -> str:
        if not isinstance(obj, str):
            raise TypeError(f"obj must be an object body name (str), got {type(obj).__name__}")
        if obj not in self._objects:
            raise ValueError(
                f"obj {obj!r} is not a body with a free joint; candidates: "
                f"{sorted(self._objects)[:40]}"
            )
        return obj

    def _body_id(self, body: str) -> int:
        if not isinstance(body, str):
            raise TypeError(f"body must be a body name (str), got {type(body).__name__}")
        bid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, body)
        if bid < 0:
            names = [self.model.body(i).name for i in range(self.model.nbody)]
            raise ValueError(f"body {body!r} not found; bodies: {[n for n in names if n][:40]}")
        return bid

    def _check_mutable(self) -> None:
        if self._frozen:
            raise RuntimeError("this GraspManager is a frozen snapshot; use copy() to modify")

    def _changed(self) -> None:
        self._version += 1

    # ------------------------------------------------------------------ grasp state
    def mark_grasped(self, obj: str, arm: str) -> None:
        """Record that ``arm`` holds ``obj`` (a later call by another arm transfers it)."""
        self._check_mutable()
        obj = self._object(obj)
        if not isinstance(arm, str) or not arm:
            raise TypeError(f"arm must be a non-empty arm name (str), got {arm!r}")
        if self._arms and arm not in self._arms:
            raise ValueError(f"arm: unknown arm {arm!r}; arms: {sorted(self._arms)}")
        previous = self._grasped.get(obj)
        if previous is not None and previous != arm:
            logger.info("object %r handed from arm %r to arm %r", obj, previous, arm)
        self._grasped[obj] = arm
        self._changed()

    def mark_released(self, obj: str) -> None:
        """Forget that ``obj`` is held (no-op when it is not); its attachment is kept."""
        self._check_mutable()
        obj = self._object(obj)
        if self._grasped.pop(obj, None) is None:
            logger.debug("mark_released(%r): object was not grasped", obj)
        self._changed()

    def is_grasped(self, obj: str) -> bool:
        """True when some arm holds ``obj``."""
        return self._object(obj) in self._grasped

    def get_holder(self, obj: str) -> str | None:
        """Name of the arm holding ``obj``, or None."""
        return self._grasped.get(self._object(obj))

    def get_grasped_by(self, arm: str) -> list[str]:
        """Objects held by ``arm``, in the order they were grasped."""
        return [o for o, a in self._grasped.items() if a == arm]

    @property
    def grasped_objects(self) -> dict[str, str]:
        """Copy of the ``object -> arm`` map of held objects."""
        return dict(self._grasped)

    @property
    def object_names(self) -> list[str]:
        """Every body with a free joint that this manager can track."""
        return list(self._objects)

    # ------------------------------------------------------------------ attachments
    def _ensure_kinematics(self, data: mujoco.MjData) -> mujoco.MjData:
        """A data whose body poses match ``data.qpos`` (a scratch copy, ``data`` untouched)."""
        if self._scratch is None:
            self._scratch = mujoco.MjData(self.model)
        scratch = self._scratch
        scratch.qpos[:] = data.qpos
        scratch.mocap_pos[:] = data.mocap_pos
        scratch.mocap_quat[:] = data.mocap_quat
        mujoco.mj_kinematics(self.model, scratch)
        return scratch

    def attach_object(self, obj: str, body: str, data: mujoco.MjData | None = None) -> Attachment:
        """Make ``obj`` follow ``body`` with their relative pose in ``data`` (default: live)."""
        self._check_mutable()
        obj = self._object(obj)
        body_id = self._body_id(body)
        object_body_id = int(self.model.jnt_bodyid[self._objects[obj]])
        if body_id == object_body_id:
            raise ValueError(f"body {body!r} is the object itself; attach to a robot body")
        if body_id not in self._robot_bodies:
            raise ValueError(
                f"body {body!r} is not a robot body (the world, a fixed body or another "
                "object); attach to a gripper or arm body"
            )
        state = self._ensure_kinematics(self.data if data is None else data)
        T_body_object = np.linalg.inv(body_pose(state, body_id)) @ body_pose(state, object_body_id)
        T_body_object.setflags(write=False)
        jid = self._objects[obj]
        attachment = Attachment(
            object_name=obj,
            body_name=body,
            object_body_id=object_body_id,
            body_id=body_id,
            qpos_adr=int(self.model.jnt_qposadr[jid]),
            dof_adr=int(self.model.jnt_dofadr[jid]),
            T_body_object=T_body_object,
        )
        self._attachments[obj] = attachment
        self._changed()
        return attachment

    def detach_object(self, obj: str) -> None:
        """Stop ``obj`` following its body (no-op when it is not attached)."""
        self._check_mutable()
        obj = self._object(obj)
        if self._attachments.pop(obj, None) is None:
            logger.debug("detach_object(%r): object was not attached", obj)
        self._changed()

    def is_attached(self, obj: str) -> bool:
        """True when ``obj`` follows a body."""
        return self._object(obj) in self._attachments

    def get_attachment(self, obj: str) -> Attachment | None:
        """The attachment of ``obj``, or None."""
        return self._attachments.get(self._object(obj))

    @property
    def attachments(self) -> dict[str, Attachment]:
        """Copy of the ``object -> Attachment`` map."""
        return dict(self._attachments)

    def update_attached_poses(self, data: mujoco.MjData | None = None) -> None:
        """Move every attached object to its carrier body's pose in ``data`` (default: live).

        Body poses are recomputed from ``data.qpos`` first, and ``mj_kinematics`` is run on
        ``data`` afterwards, so ``data.xpos`` of the objects is current on return.
        """
        if not self._attachments:
            return
        target = self.data if data is None else data
        if target is None:
            raise ValueError("data must be given: this unpickled snapshot has no live data")
        if not isinstance(target, mujoco.MjData):
            raise TypeError(f"data must be a mujoco.MjData, got {type(target).__name__}")
        mujoco.mj_kinematics(self.model, target)
        for att in self._attachments.values():
            pose_world = body_pose(target, att.body_id) @ att.T_body_object
            write_free_joint_pose(target, att.qpos_adr, pose_world, att.dof_adr)
        mujoco.mj_kinematics(self.model, target)

    # ------------------------------------------------------------------ copies
    @property
    def version(self) -> int:
        """Counter bumped by every change; lets caches notice grasp-state changes cheaply."""
        return self._version

    @property
    def frozen(self) -> bool:
        """True for snapshots, which refuse changes."""
        return self._frozen

    def copy(self) -> GraspManager:
        """An independent, modifiable copy sharing the same model and live data."""
        other = GraspManager.__new__(GraspManager)
        other.model = self.model
        other.data = self.data
        other._objects = self._objects
        other._grasped = dict(self._grasped)
        other._attachments = dict(self._attachments)
        other._frozen = False
        other._version = self._version
        other._scratch = None
        other._arms = set(self._arms)
        other._robot_bodies = self._robot_bodies
        return other

    def snapshot(self) -> GraspManager:
        """A frozen, independent copy: later changes to either side do not reach the other."""
        other = self.copy()
        other._frozen = True
        return other

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_scratch"] = None
        if self._frozen:  # snapshots travel to other processes without the live data
            state["data"] = None
        return state

    def __repr__(self) -> str:
        return (
            f"GraspManager(grasped={self._grasped}, "
            f"attached={ {o: a.body_name for o, a in self._attachments.items()} }, "
            f"frozen={self._frozen})"
        )

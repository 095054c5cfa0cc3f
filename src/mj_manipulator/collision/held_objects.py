"""Objects an arm holds, as the collision checker moves them: carrier body and fixed offset.

An object counts as held by an arm when the GraspManager attaches it to one of the arm's
bodies, or when it is marked grasped by that arm (or by any arm, for a checker without an
arm name) without an attachment; such an object rides on the arm's tip body with the
relative pose it has in the current world state.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import mujoco
import numpy as np

from mj_manipulator.collision.grasp_manager import GraspManager
from mj_manipulator.core.free_joints import free_joint_of

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class HeldObject:
    """A held object as the checker moves it: carrier body and the fixed relative pose."""

    name: str
    body_id: int
    qpos_adr: int
    carrier_body_id: int
    pos_carrier: np.ndarray  # object origin in the carrier frame
    quat_carrier: np.ndarray  # object orientation in the carrier frame (w, x, y, z)


def held_object_names(
    gm: GraspManager, robot_bodies: np.ndarray, arm_name: str | None
) -> list[str]:
    """Names of the objects ``gm`` says this arm holds (see the module docstring)."""
    attachments = gm.attachments
    grasped = gm.grasped_objects
    names = []
    for obj in dict.fromkeys([*attachments, *grasped]):
        att = attachments.get(obj)
        if att is not None and robot_bodies[att.body_id]:
            names.append(obj)
        elif obj in grasped and att is None:
            if arm_name is None or grasped[obj] == arm_name:
                names.append(obj)
        elif obj in grasped and arm_name is not None and grasped[obj] == arm_name:
            logger.warning(
                "object %r held by %r is attached to a body outside that arm; treating it "
                "as environment",
                obj,
                grasped[obj],
            )
    return names


def held_objects(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    gm: GraspManager,
    names: list[str],
    tip_body: int,
) -> list[HeldObject]:
    """The held objects ``names``, with ``data`` posed (kinematics done) in the source state."""
    attachments = gm.attachments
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
            carrier = tip_body
            T = relative_pose(data, carrier, body_id)
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, np.ascontiguousarray(T[:3, :3]).reshape(9))
        held.append(
            HeldObject(
                name=obj,
                body_id=body_id,
                qpos_adr=int(model.jnt_qposadr[jid]),
                carrier_body_id=int(carrier),
                pos_carrier=np.array(T[:3, 3]),
                quat_carrier=quat,
            )
        )
    return held


def move_with_carriers(
    data: mujoco.MjData, held: list[HeldObject], tmp3: np.ndarray, tmp4: np.ndarray
) -> None:
    """Write each held object's free-joint pose from its carrier's pose (kinematics done).

    ``tmp3`` and ``tmp4`` are scratch arrays of 3 and 4 floats.
    """
    for h in held:
        c = h.carrier_body_id
        mujoco.mju_rotVecQuat(tmp3, h.pos_carrier, data.xquat[c])
        a = h.qpos_adr
        data.qpos[a : a + 3] = data.xpos[c] + tmp3
        mujoco.mju_mulQuat(tmp4, data.xquat[c], h.quat_carrier)
        data.qpos[a + 3 : a + 7] = tmp4


def relative_pose(data: mujoco.MjData, body_a: int, body_b: int) -> np.ndarray:
    """Pose of body b in the frame of body a (4x4), from current kinematics."""
    Ta = np.eye(4)
    Ta[:3, :3] = data.xmat[body_a].reshape(3, 3)
    Ta[:3, 3] = data.xpos[body_a]
    Tb = np.eye(4)
    Tb[:3, :3] = data.xmat[body_b].reshape(3, 3)
    Tb[:3, 3] = data.xpos[body_b]
    return np.linalg.inv(Ta) @ Tb

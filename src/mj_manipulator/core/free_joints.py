"""Free-joint queries on a MuJoCo model: which bodies float, and where their qpos lives."""

from __future__ import annotations

import mujoco
import numpy as np

_FREE = int(mujoco.mjtJoint.mjJNT_FREE)


def free_joint_of(model: mujoco.MjModel, body_id: int) -> int | None:
    """Id of the free joint among ``body_id``'s joints, or None when the body has none."""
    start, count = int(model.body_jntadr[body_id]), int(model.body_jntnum[body_id])
    for joint in range(start, start + count):
        if int(model.jnt_type[joint]) == _FREE:
            return joint
    return None


def free_qpos_adr(model: mujoco.MjModel, body_name: str) -> int | None:
    """qpos address of the free joint of the body named ``body_name`` (None: no such joint)."""
    body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body_name)
    if body_id < 0:
        return None
    joint = free_joint_of(model, body_id)
    return None if joint is None else int(model.jnt_qposadr[joint])


def free_joint_bodies(model: mujoco.MjModel) -> dict[str, int]:
    """Names of bodies whose first joint is a free joint, mapped to that joint's id."""
    out: dict[str, int] = {}
    for joint in range(model.njnt):
        if int(model.jnt_type[joint]) != _FREE:
            continue
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.jnt_bodyid[joint]))
        if name and name not in out:
            out[name] = joint
    return out


def write_free_joint_pose(
    data: mujoco.MjData, qpos_adr: int, pose_world: np.ndarray, dof_adr: int | None = None
) -> None:
    """Write a world pose into a free joint's qpos (position, w-x-y-z quaternion).

    With ``dof_adr`` the joint's six velocities are zeroed too.
    """
    data.qpos[qpos_adr : qpos_adr + 3] = pose_world[:3, 3]
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(pose_world[:3, :3]).reshape(9))
    data.qpos[qpos_adr + 3 : qpos_adr + 7] = quat
    if dof_adr is not None:
        data.qvel[dof_adr : dof_adr + 6] = 0.0

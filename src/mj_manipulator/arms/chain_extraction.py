"""Read a serial chain's joint axes and offsets (H, P) out of a compiled MuJoCo model."""

from __future__ import annotations

import mujoco
import numpy as np

from mj_manipulator.core.mujoco_model import body_path

#: Entries smaller than this are set to exactly zero (EAIK compares geometry exactly).
SNAP_TOL = 1e-9


def snap_small(x: np.ndarray, tol: float = SNAP_TOL) -> np.ndarray:
    """Copy of ``x`` with entries of magnitude below ``tol`` set to exactly 0."""
    out = np.array(x, dtype=float)
    out[np.abs(out) < tol] = 0.0
    return out


def chain_joint_ids(model: mujoco.MjModel, tip_body_id: int, base_body_id: int) -> list[int]:
    """Joint ids between ``base_body_id`` (exclusive) and ``tip_body_id``, root first."""
    bodies = body_path(model, tip_body_id, base_body_id)
    if bodies is None:
        raise ValueError(f"base_body_id {base_body_id} is not an ancestor of body {tip_body_id}")
    joints: list[int] = []
    for body in reversed(bodies):
        adr, num = int(model.body_jntadr[body]), int(model.body_jntnum[body])
        joints.extend(range(adr, adr + num))
    return joints


def check_serial_chain(
    model: mujoco.MjModel, joint_ids, tip_body_id: int, base_body_id: int, *, revolute_only: bool
) -> None:
    """Raise ValueError unless ``joint_ids`` are exactly the chain joints, root to tip."""
    path = chain_joint_ids(model, tip_body_id, base_body_id)
    ids = [int(j) for j in joint_ids]
    if path != ids:
        names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in path]
        given = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in ids]
        raise ValueError(
            f"joint_ids must be the joints between the base body and the EE site, root first; "
            f"the chain has {names}, got {given}"
        )
    allowed = {int(mujoco.mjtJoint.mjJNT_HINGE)}
    if not revolute_only:
        allowed.add(int(mujoco.mjtJoint.mjJNT_SLIDE))
    for j in ids:
        if int(model.jnt_type[j]) not in allowed:
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
            kind = "hinge" if revolute_only else "hinge or slide"
            raise ValueError(f"joint {name!r} must be a {kind} joint for this solver")


def extract_chain(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    joint_ids,
    joint_qpos_indices,
    ee_site_id: int,
    base_body_id: int,
    *,
    revolute_only: bool = True,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint axes H (N x 3), offsets P ((N+1) x 3) and tip rotation at q = 0, base frame.

    ``P[0]`` runs from the base body origin to joint 1's anchor, ``P[i]`` between
    consecutive anchors and ``P[N]`` from the last anchor to the EE site; the tip rotation
    is the site orientation at q = 0 relative to the base body. Uses a scratch ``MjData``;
    ``data`` is only read (other joints keep their live values). Tiny entries are snapped to 0.
    """
    joint_ids = [int(j) for j in joint_ids]
    qpos_idx = np.asarray(joint_qpos_indices, dtype=int).reshape(-1)
    if len(joint_ids) == 0:
        raise ValueError("joint_ids must list at least one joint")
    if qpos_idx.shape[0] != len(joint_ids):
        raise ValueError(
            f"joint_qpos_indices must have {len(joint_ids)} entries, got {qpos_idx.shape[0]}"
        )
    if not 0 <= int(ee_site_id) < model.nsite:
        raise ValueError(f"ee_site_id must be in [0, {model.nsite}), got {ee_site_id}")
    if not 0 <= int(base_body_id) < model.nbody:
        raise ValueError(f"base_body_id must be in [0, {model.nbody}), got {base_body_id}")
    tip_body = int(model.site_bodyid[ee_site_id])
    check_serial_chain(model, joint_ids, tip_body, base_body_id, revolute_only=revolute_only)
    if not np.array_equal(qpos_idx, model.jnt_qposadr[joint_ids]):
        raise ValueError("joint_qpos_indices do not match the joints' qpos addresses")

    scratch = mujoco.MjData(model)
    scratch.qpos[:] = data.qpos
    scratch.mocap_pos[:] = data.mocap_pos
    scratch.mocap_quat[:] = data.mocap_quat
    scratch.qpos[qpos_idx] = 0.0
    mujoco.mj_kinematics(model, scratch)

    R_wb = scratch.xmat[base_body_id].reshape(3, 3)
    p_wb = scratch.xpos[base_body_id]
    axes = np.array([R_wb.T @ scratch.xaxis[j] for j in joint_ids])
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    anchors = np.array([R_wb.T @ (scratch.xanchor[j] - p_wb) for j in joint_ids])
    p_site = R_wb.T @ (scratch.site_xpos[ee_site_id] - p_wb)
    R_site = R_wb.T @ scratch.site_xmat[ee_site_id].reshape(3, 3)
    P = np.vstack([anchors[:1], np.diff(anchors, axis=0), (p_site - anchors[-1])[None]])
    return snap_small(axes), snap_small(P), snap_small(R_site)

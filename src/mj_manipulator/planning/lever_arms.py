"""Per-joint lever arms: how far any robot point can move per radian of each joint.

For a hinge joint i, every point p carried by it moves with speed |q̇_i| · dist(p, axis_i).
Along a straight joint-space segment the path length travelled by any point of the robot
(including a held object) is therefore at most Σ r_i |Δq_i|, where r_i bounds the distance
from joint i's axis to every collision geom downstream of it, over ALL configurations.

The bound is built from configuration-independent pieces (anchors a_k of the arm joints,
centres c_g and bounding radii ρ_g of the geoms):

* the vector a_{i+1} - a_i is fixed in the frame moved by joint i (a hinge's anchor stays on
  its own axis), so its component perpendicular to axis i is a constant;
* a geom owned by joint k (the last arm joint above its body) is rigid in that joint's frame,
  so |p - a_k| <= |c_g - a_k| + ρ_g for all its points p;
* the triangle inequality chains these:
  dist(p, axis_i) <= |P⊥_i (a_{i+1} - a_i)| + Σ_{j=i+1}^{k-1} |a_{j+1} - a_j| + |c_g - a_k| + ρ_g.

A slide joint moves every downstream point by exactly |Δq|, so its lever arm is 1, and the
anchor chain through it grows by its travel range. Non-arm joints downstream (fingers) are
treated as frozen at their current values, as they are during planning.
"""

from __future__ import annotations

import itertools
import logging
from collections.abc import Mapping, Sequence

import mujoco
import numpy as np

logger = logging.getLogger(__name__)

_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)
_SLIDE = int(mujoco.mjtJoint.mjJNT_SLIDE)


def _owner_joint_index(model: mujoco.MjModel, joint_ids: np.ndarray) -> np.ndarray:
    """For every body, the index (into joint_ids) of the deepest arm joint above it, or -1."""
    body_of_joint = {int(model.jnt_bodyid[j]): k for k, j in enumerate(joint_ids)}
    owner = np.full(model.nbody, -1, dtype=int)
    for b in range(1, model.nbody):  # parents precede children in MuJoCo's body order
        parent = int(model.body_parentid[b])
        own = body_of_joint.get(b, -1)  # several arm joints on one body: the last one wins
        owner[b] = own if own >= 0 else owner[parent]
    return owner


def _collidable(model: mujoco.MjModel, g: int) -> bool:
    return bool(model.geom_contype[g] or model.geom_conaffinity[g])


_SIGNS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)


def geom_box_corners(model: mujoco.MjModel, data: mujoco.MjData, g: int) -> np.ndarray:
    """World coordinates (8, 3) of the corners of geom ``g``'s local bounding box."""
    local = model.geom_aabb[g, :3] + _SIGNS * model.geom_aabb[g, 3:]
    return data.geom_xpos[g] + local @ data.geom_xmat[g].reshape(3, 3).T


def _validate_chain(model: mujoco.MjModel, joint_ids: np.ndarray) -> None:
    if joint_ids.ndim != 1 or joint_ids.size == 0:
        raise ValueError(f"joint_ids must be a non-empty 1-D sequence, got {joint_ids}")
    for j in joint_ids:
        if not 0 <= j < model.njnt:
            raise ValueError(f"joint_ids contains {j}, outside [0, {model.njnt})")
        if int(model.jnt_type[j]) not in (_HINGE, _SLIDE):
            raise ValueError(f"joint {j} must be a hinge or slide joint")
    for prev, nxt in itertools.pairwise(joint_ids):
        b, ancestor = int(model.jnt_bodyid[nxt]), int(model.jnt_bodyid[prev])
        while b != ancestor and b != 0:
            b = int(model.body_parentid[b])
        if b != ancestor:
            raise ValueError(
                f"joint_ids must follow the kinematic chain; {nxt} is not below {prev}"
            )


def geom_lever_arms(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    joint_ids: Sequence[int] | np.ndarray,
    *,
    attached_bodies: Mapping[int, int] | None = None,
    extra_radius: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Per collision geom: lever arms about every arm joint, and the joint that owns it.

    Returns ``(R, owner)``: ``R[g, i]`` bounds the distance from joint i's axis to any
    point of geom g over all configurations (1 for a slide joint, 0 when joint i does not
    move g); ``owner[g]`` is the deepest arm joint moving g, or -1 for static geoms.
    ``attached_bodies`` maps the body id of a held object (a free body) to the robot body
    carrying it: its geoms count as rigidly fixed to that body, at their pose in ``data``.
    ``extra_radius`` (m) pads every geom's bounding radius. ``data`` is read only.
    """
    joint_ids = np.asarray(joint_ids, dtype=int)
    _validate_chain(model, joint_ids)
    if extra_radius < 0:
        raise ValueError(f"extra_radius must be >= 0, got {extra_radius}")
    attached_bodies = dict(attached_bodies or {})

    scratch = mujoco.MjData(model)
    scratch.qpos[:] = data.qpos
    scratch.mocap_pos[:] = data.mocap_pos
    scratch.mocap_quat[:] = data.mocap_quat
    mujoco.mj_kinematics(model, scratch)

    n = joint_ids.size
    anchors = scratch.xanchor[joint_ids].copy()
    axes = scratch.xaxis[joint_ids].copy()
    is_slide = model.jnt_type[joint_ids] == _SLIDE
    travel = np.where(is_slide, model.jnt_range[joint_ids, 1] - model.jnt_range[joint_ids, 0], 0.0)

    # link[i] = |a_{i+1} - a_i| (+ travel of a slide joint i+1), perp[i] = its part ⊥ axis i
    link = np.zeros(n)
    perp_link = np.zeros(n)
    for i in range(n - 1):
        v = anchors[i + 1] - anchors[i]
        link[i] = np.linalg.norm(v) + travel[i + 1]
        perp_link[i] = np.linalg.norm(v - axes[i] * (axes[i] @ v)) + travel[i + 1]

    owner_of_body = _owner_joint_index(model, joint_ids)
    owner = owner_of_body[model.geom_bodyid].copy()
    for obj_body, holder_body in attached_bodies.items():
        if not 0 <= obj_body < model.nbody or not 0 <= holder_body < model.nbody:
            raise ValueError(f"attached_bodies entry {obj_body}->{holder_body} is not a body id")
        if owner_of_body[holder_body] < 0:
            raise ValueError(f"holder body {holder_body} is not moved by the arm joints")
        sub = np.zeros(model.nbody, dtype=bool)
        sub[obj_body] = True
        for b in range(obj_body + 1, model.nbody):
            sub[b] = sub[model.body_parentid[b]]
        owner[sub[model.geom_bodyid]] = owner_of_body[holder_body]

    R = np.zeros((model.ngeom, n))
    for g in range(model.ngeom):
        k = int(owner[g])
        if k < 0 or not _collidable(model, g):
            continue
        if model.geom_rbound[g] <= 0.0:
            raise ValueError(
                f"geom {g} moves with the arm but has no finite bounding radius (plane?)"
            )
        rho = float(model.geom_rbound[g]) + extra_radius
        rel = scratch.geom_xpos[g] - anchors[k]
        corners = geom_box_corners(model, scratch, g) - anchors[k]  # the geom lies in its box
        perp = corners - np.outer(corners @ axes[k], axes[k])
        # distance from axis k, and from anchor k (rigid in joint k's frame): sphere or box
        R[g, k] = min(
            np.linalg.norm(rel - axes[k] * (axes[k] @ rel)) + rho,
            float(np.max(np.linalg.norm(perp, axis=1))) + extra_radius,
        )
        tail = min(
            np.linalg.norm(rel) + rho,
            float(np.max(np.linalg.norm(corners, axis=1))) + extra_radius,
        )
        for i in range(k - 1, -1, -1):
            R[g, i] = perp_link[i] + tail
            tail += link[i]
        R[g, : k + 1][is_slide[: k + 1]] = 1.0
    owner[~np.array([_collidable(model, g) for g in range(model.ngeom)], dtype=bool)] = -1
    return R, owner


def compute_lever_arms(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    joint_ids: Sequence[int] | np.ndarray,
    *,
    attached_bodies: Mapping[int, int] | None = None,
    extra_radius: float = 0.0,
) -> np.ndarray:
    """Upper bounds r_i (m/rad for hinges, 1 for slides) on any robot point's speed per joint.

    The maximum over collision geoms of :func:`geom_lever_arms` (same arguments).
    """
    R, _ = geom_lever_arms(
        model, data, joint_ids, attached_bodies=attached_bodies, extra_radius=extra_radius
    )
    lever = R.max(axis=0) if R.size else np.zeros(len(joint_ids))
    return lever


class EdgeResolution:
    """Number of discrete checks a straight segment needs so no robot point moves > δ between.

    ``max_displacement`` δ defaults to 5 mm: between consecutive checked configurations no
    point of the robot or a held object travels farther than δ (path length, not chord).
    """

    def __init__(self, lever_arms, space, max_displacement: float = 0.005) -> None:
        lever_arms = np.asarray(lever_arms, dtype=float)
        if lever_arms.shape != (space.dof,):
            raise ValueError(f"lever_arms must have shape ({space.dof},), got {lever_arms.shape}")
        if np.any(lever_arms < 0) or not np.all(np.isfinite(lever_arms)):
            raise ValueError(f"lever_arms must be finite and >= 0, got {lever_arms}")
        if not max_displacement > 0:
            raise ValueError(f"max_displacement must be > 0, got {max_displacement}")
        self.lever_arms = lever_arms
        self.space = space
        self.max_displacement = float(max_displacement)

    def displacement_bound(self, q_from: np.ndarray, q_to: np.ndarray) -> float:
        """Upper bound (m) on the path length of any robot point along the segment."""
        return float(self.lever_arms @ np.abs(self.space.difference(q_from, q_to)))

    def num_steps(self, q_from: np.ndarray, q_to: np.ndarray) -> int:
        """Sub-segments (>= 1) the segment needs so each moves every point by at most δ."""
        bound = self.displacement_bound(q_from, q_to)
        return max(1, int(np.ceil(bound / self.max_displacement - 1e-12)))

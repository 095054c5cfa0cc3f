"""Which geoms belong to the arm, the gripper, held objects or the environment.

"Robot" is the kinematic subtree rooted at the first arm joint's body; the gripper is, by
default, every body strictly below the last arm joint's body. Each robot body also gets a
*segment*: 1 + the index of the deepest arm joint above it (0 outside the robot), so two
geoms in the same segment never move relative to each other when the arm joints move.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import mujoco
import numpy as np

from mj_manipulator.collision.contact_kinds import ARM, ENVIRONMENT, GRIPPER, HELD
from mj_manipulator.core.mujoco_model import subtree_mask


@dataclass(frozen=True)
class RobotGroups:
    """The robot's bodies split into arm and gripper, with each geom's static group."""

    #: Per body: part of the robot (the subtree of the first arm joint's body).
    robot_bodies: np.ndarray
    #: Per body: treated as gripper.
    gripper_bodies: np.ndarray
    #: Body of the last arm joint (unattached held objects ride on it).
    tip_body: int
    #: Per body: 1 + index of the deepest arm joint above it (0 outside the robot).
    body_segment: np.ndarray
    #: Per geom: ENVIRONMENT, ARM or GRIPPER (held objects not yet applied).
    static_group: np.ndarray


def robot_groups(
    model: mujoco.MjModel, joint_ids: np.ndarray, gripper_bodies: list[str] | None = None
) -> RobotGroups:
    """Groups of the robot driven by ``joint_ids`` (gripper: the named bodies, or the default)."""
    first_body = int(model.jnt_bodyid[joint_ids[0]])
    last_body = int(model.jnt_bodyid[joint_ids[-1]])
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
    return RobotGroups(
        robot_bodies=robot,
        gripper_bodies=gripper,
        tip_body=last_body,
        body_segment=_segments(model, joint_ids, robot),
        static_group=body_group[model.geom_bodyid],
    )


def _segments(model: mujoco.MjModel, joint_ids: np.ndarray, robot: np.ndarray) -> np.ndarray:
    """Per body: 1 + index of the deepest arm joint above it (0 outside the robot)."""
    joint_of_body = {int(model.jnt_bodyid[j]): k for k, j in enumerate(joint_ids)}
    seg = np.zeros(model.nbody, dtype=int)
    for b in range(1, model.nbody):
        if not robot[b]:
            continue
        k = joint_of_body.get(b)
        seg[b] = k + 1 if k is not None else seg[model.body_parentid[b]]
    return seg


def with_held(
    model: mujoco.MjModel, static_group: np.ndarray, held_bodies: Iterable[int]
) -> np.ndarray:
    """Per-geom groups with every geom of the held bodies' subtrees marked HELD."""
    group = static_group.copy()
    for body in held_bodies:
        group[subtree_mask(model, body)[model.geom_bodyid]] = HELD
    return group


def geom_segments(
    model: mujoco.MjModel, body_segment: np.ndarray, held: Iterable[tuple[int, int]]
) -> np.ndarray:
    """Per geom, its segment; a held object's geoms take the segment of the body carrying it.

    ``held`` lists (object body, carrier body) pairs.
    """
    seg = body_segment[model.geom_bodyid].copy()
    for body, carrier in held:
        geoms = subtree_mask(model, body)[model.geom_bodyid]
        seg[geoms] = body_segment[carrier]
    return seg


def geom_carriers(model: mujoco.MjModel, held: Iterable[tuple[int, int]]) -> np.ndarray:
    """Per geom, the body whose motion moves it: its own body, or for a held object's
    geoms the body carrying it. ``held`` lists (object body, carrier body) pairs."""
    carrier = model.geom_bodyid.astype(np.intp)
    for body, by in held:
        carrier[subtree_mask(model, body)[model.geom_bodyid]] = by
    return carrier

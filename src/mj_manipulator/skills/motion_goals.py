"""Goals and moves shared by the primitives and the behaviour-tree nodes.

Verified grasps (a collision-free pregrasp IK and a free straight approach), hand TSRs for
placing a held object, the first valid IK solution of a pose, straight-line paths and
speed-scaled limits: :mod:`mj_manipulator.skills.primitives` and :mod:`mj_manipulator.bt`
use these same functions, so both pick and place the same way.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from mj_manipulator.core.transforms import make_pose, pose_inverse
from mj_manipulator.planning.cartesian_path import (
    CartesianPathResult,
    plan_cartesian_path,
    translational_waypoints,
)
from mj_manipulator.tsr.placements import object_tsr_to_ee_tsr

if TYPE_CHECKING:  # pragma: no cover
    from mj_manipulator.core.config import KinematicLimits
    from mj_manipulator.model.arm import Arm
    from mj_manipulator.skills.grasp_sources import PlacementCandidate
    from mj_manipulator.tsr import TSR
    from mj_manipulator.world.environment import Environment

__all__ = [
    "GraspGoal",
    "first_valid_ik",
    "object_in_hand",
    "placement_hand_tsrs",
    "speed_scaled_limits",
    "straight_line_path",
    "verified_grasp_goals",
]

#: A configuration check, e.g. ``CollisionChecker.is_valid``.
ValidityCheck = Callable[[np.ndarray], bool]
#: Solutions of a pose tried before giving up on it (nearest first).
IK_TRIES = 3


@dataclass
class GraspGoal:
    """A sampled grasp whose pregrasp is reachable and whose straight approach is free."""

    q_pregrasp: np.ndarray
    T_grasp: np.ndarray
    T_pregrasp: np.ndarray
    approach: np.ndarray
    label: str = ""


def speed_scaled_limits(arm: Arm, speed_scale: float) -> KinematicLimits:
    """The arm's kinematic limits, velocity and acceleration scaled by ``speed_scale`` (<= 1)."""
    limits = arm.config.kinematic_limits
    if speed_scale < 1.0:
        limits = limits.scaled(speed_scale, speed_scale)
    return limits


def first_valid_ik(
    arm: Arm, is_valid: ValidityCheck, pose: np.ndarray, q_near: np.ndarray
) -> np.ndarray | None:
    """The first of the ``IK_TRIES`` solutions nearest ``q_near`` that passes ``is_valid``."""
    solver = arm.ik_solver
    if solver is None:
        raise ValueError(f"arm {arm.name!r} has no IK solver")
    for q in solver.solve_valid(pose, q_near)[:IK_TRIES]:
        if is_valid(q):
            return q
    return None


def straight_line_path(
    arm: Arm,
    is_valid: ValidityCheck,
    direction,
    distance: float,
    *,
    frame: str = "world",
    q_start: np.ndarray | None = None,
    allow_partial: bool = False,
) -> CartesianPathResult:
    """IK-continuous path moving the end effector ``distance`` along ``direction``."""
    q0 = arm.get_joint_positions() if q_start is None else q_start
    start = arm.forward_kinematics(q0)
    waypoints = translational_waypoints(start, direction, distance, frame=frame)
    return plan_cartesian_path(
        arm, waypoints, q_start=q0, is_valid=is_valid, allow_partial=allow_partial
    )


def verified_grasp_goals(
    arm: Arm,
    is_valid: ValidityCheck,
    pick: Callable[[int], tuple[TSR, str]],
    *,
    samples: int,
    max_goals: int,
    pregrasp_distance: float,
    rng: np.random.Generator,
) -> tuple[list[GraspGoal], int]:
    """Up to ``max_goals`` verified grasps, nearest pregrasp (joint space) first.

    Sample ``k`` draws a grasp pose from the region ``pick(k)`` returns (with its label);
    its pregrasp is the pose backed off ``pregrasp_distance`` along the hand's z axis.
    Returns the goals and how many samples had a valid pregrasp IK solution.
    """
    q_now = arm.get_joint_positions()
    back = make_pose(translation=[0.0, 0.0, -pregrasp_distance])
    reachable: list[tuple[float, np.ndarray, np.ndarray, np.ndarray, str]] = []
    for k in range(samples):
        region, label = pick(k)
        T_grasp = region.sample(rng)
        T_pregrasp = T_grasp @ back
        q = first_valid_ik(arm, is_valid, T_pregrasp, q_now)
        if q is not None:
            reachable.append((float(np.linalg.norm(q - q_now)), q, T_grasp, T_pregrasp, label))
    reachable.sort(key=lambda r: r[0])
    goals: list[GraspGoal] = []
    for _, q_pregrasp, T_grasp, T_pregrasp, label in reachable:
        if len(goals) >= max_goals:
            break
        start = arm.forward_kinematics(q_pregrasp)
        approach = plan_cartesian_path(arm, [start, T_grasp], q_start=q_pregrasp, is_valid=is_valid)
        if approach.success and approach.path is not None:
            goals.append(GraspGoal(q_pregrasp, T_grasp, T_pregrasp, approach.path, label))
    return goals, len(reachable)


def object_in_hand(env: Environment, arm: Arm, object_name: str) -> np.ndarray:
    """``T_object_ee``: the hand pose in the frame of the object it holds, now."""
    return pose_inverse(env.get_object_pose(object_name)) @ arm.get_ee_pose()


def placement_hand_tsrs(
    placements: Sequence[PlacementCandidate], T_object_ee: np.ndarray
) -> list[TSR]:
    """Hand TSRs that put the held object in the placements' object-pose TSRs."""
    return [object_tsr_to_ee_tsr(p.tsr, T_object_ee) for p in placements]

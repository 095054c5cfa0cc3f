"""The stages the primitives are built from: retimed execution, planning, straight lines.

Each step raises :class:`StageError` (stage name and reason) when it fails, so a primitive
can record the failure as an attempt and recover.
"""

from __future__ import annotations

import logging

import numpy as np

from mj_manipulator.skills.motion_goals import speed_scaled_limits, straight_line_path
from mj_manipulator.skills.primitive_types import ManipulationRobot as Robot
from mj_manipulator.skills.primitive_types import bound_context

__all__ = ["StageError", "arm_order", "execute_path", "line_path", "plan_to_goals", "try_retreat"]

logger = logging.getLogger(__name__)


class StageError(Exception):
    """A stage failed with a reason (raised and caught inside the primitives)."""

    def __init__(self, stage: str, reason: str) -> None:
        super().__init__(f"{stage}: {reason}")
        self.stage = stage
        self.reason = reason


def execute_path(
    robot: Robot, arm_name: str, path: np.ndarray, speed_scale: float, stage: str
) -> None:
    """Retime a joint path (scaled limits, every sample collision-checked) and execute it."""
    ctx = bound_context(robot)
    arm = robot.arms[arm_name]
    limits = speed_scaled_limits(arm, speed_scale)
    try:
        traj = arm.retime(path, limits=limits, control_dt=ctx.control_dt, entity=arm_name)
    except Exception as exc:  # RetimingError and anything numerical
        raise StageError(stage, f"retiming failed: {exc}") from exc
    result = ctx.execute(traj)
    if not result:
        raise StageError(stage, f"execution {result.status.value}: {result.message}")


def plan_to_goals(
    robot: Robot, arm_name: str, goals: list[np.ndarray], stage: str
) -> tuple[np.ndarray, int]:
    """Plan from the current configuration to any of ``goals``; (path, reached goal index)."""
    arm = robot.arms[arm_name]
    try:
        result = arm.plan_to_configurations(
            goals, timeout=robot.config.planning_timeout, seed=robot.next_seed()
        )
    except Exception as exc:
        raise StageError(stage, f"planner error: {type(exc).__name__}: {exc}") from exc
    if not result.success or result.path is None:
        raise StageError(stage, f"planning {result.status.value}: {result.message}")
    return np.asarray(result.path), int(result.goal_index or 0)


def line_path(
    robot: Robot,
    arm_name: str,
    direction,
    distance: float,
    stage: str,
    *,
    frame: str = "world",
    q_start: np.ndarray | None = None,
    allow_partial: bool = False,
) -> np.ndarray:
    """IK-continuous straight-line path from ``q_start`` (default: now) along ``direction``."""
    result = straight_line_path(
        robot.arms[arm_name],
        robot.collision_checker(arm_name).is_valid,
        direction,
        distance,
        frame=frame,
        q_start=q_start,
        allow_partial=allow_partial,
    )
    if result.path is None:
        raise StageError(stage, f"cartesian path failed: {result.reason}")
    return result.path


def try_retreat(robot: Robot, arm_name: str, distance: float) -> None:
    """Best-effort move straight up; never raises."""
    try:
        path = line_path(robot, arm_name, [0, 0, 1], distance, "retreat", allow_partial=True)
        if len(path) > 1:
            execute_path(robot, arm_name, path, robot.config.approach_speed_scale, "retreat")
    except Exception as exc:
        logger.info("retreat on %s skipped: %s", arm_name, exc)


def arm_order(robot: Robot, arm: str | None, object_name: str | None) -> list[str]:
    """``[arm]`` when one is named, else every arm (nearest base to ``object_name`` first)."""
    if arm is not None:
        if not isinstance(arm, str) or arm not in robot.arms:
            raise ValueError(f"arm: unknown arm {arm!r}; arms: {sorted(robot.arms)}")
        return [arm]
    names = list(robot.arms)
    if object_name is None or len(names) == 1:
        return names
    p = robot.env.get_object_pose(object_name)[:3, 3]

    def reach(n: str) -> float:
        base = robot.arms[n].forward_kinematics(robot.arms[n].get_joint_positions())[:3, 3]
        return float(np.linalg.norm(base - p))

    return sorted(names, key=reach)

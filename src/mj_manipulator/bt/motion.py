"""Motion nodes: plan (to TSRs or a configuration), retime, execute, straight-line moves.

Planning nodes write a joint path to ``{ns}/path``; :class:`Retime` turns it into
``{ns}/trajectory``; :class:`Execute` runs that on the context. :class:`CartesianMove` and
:class:`SafeRetract` plan, retime and execute a straight end-effector line in one step.
"""

from __future__ import annotations

import logging
from typing import Any, cast

import numpy as np

from mj_manipulator.bt.base import ManipulationNode, NodeError
from mj_manipulator.core.transforms import rotation_from_vector, validate_pose
from mj_manipulator.planning.cartesian_path import plan_cartesian_path, translational_waypoints
from mj_manipulator.skills.motion_goals import speed_scaled_limits, straight_line_path
from mj_manipulator.trajectory.trajectory import retime_path

logger = logging.getLogger(__name__)


# ---------------------------------------------------------------------------- shared steps
def retime_for_node(node: ManipulationNode, path: np.ndarray, speed_scale: float) -> Any:
    """TOPP-RA trajectory of ``path`` with the arm's limits scaled by ``speed_scale``.

    Every control sample is checked by the robot's live, grasp-aware collision checker.
    """
    robot, arm, arm_name = node.robot, node.arm, node.arm_name
    if not 0.0 < speed_scale <= 1.0:
        raise NodeError(f"speed_scale must be in (0, 1], got {speed_scale}")
    limits = speed_scaled_limits(arm, speed_scale)
    # retime_path annotates position_limits as sequences; it clips with the arrays directly.
    position_limits = cast(Any, arm.get_joint_limits())
    try:
        return retime_path(
            np.asarray(path, dtype=float),
            limits,
            control_dt=node.ctx.control_dt,
            is_valid=robot.collision_checker(arm_name).is_valid,
            position_limits=position_limits,
            entity=arm_name,
            joint_names=list(arm.config.joint_names),
        )
    except Exception as exc:  # RetimingError and numerical failures
        raise NodeError(f"retiming failed: {exc}") from exc


def execute_for_node(node: ManipulationNode, trajectory: Any, start_tolerance: float) -> str:
    """Run ``trajectory`` on the context after checking it starts where the arm is."""
    q_now = node.arm.get_joint_positions()
    start = np.asarray(trajectory.positions[0], dtype=float)
    if start.shape != q_now.shape:
        raise NodeError(f"trajectory has {start.size} joints, arm has {q_now.size}")
    offset = float(np.max(np.abs(start - q_now)))
    if offset > start_tolerance:
        raise NodeError(
            f"trajectory starts {offset:.3f} rad from the arm's configuration "
            f"(tolerance {start_tolerance}); re-plan from here"
        )
    result = node.ctx.execute(trajectory)
    if not result:
        status = getattr(result, "status", None)
        status_text = getattr(status, "value", "failed")
        message = getattr(result, "message", "")
        raise NodeError(f"execution {status_text}: {message}".rstrip(": "))
    return f"executed {len(trajectory.positions)} samples ({trajectory.duration:.2f} s)"


def _end_pose(T_start: np.ndarray, direction, twist, distance: float, frame: str) -> np.ndarray:
    """Goal pose ``distance`` along a direction (3) or a twist (6, [linear; angular])."""
    if twist is None:
        return translational_waypoints(T_start, direction, distance, frame=frame)[1]
    xi = np.asarray(twist, dtype=float).reshape(-1)
    v, w = xi[:3], xi[3:]
    speed = np.linalg.norm(v) if np.linalg.norm(v) > 1e-12 else np.linalg.norm(w)
    scale = distance / speed
    dp, dtheta = v * scale, w * scale
    angle = float(np.linalg.norm(dtheta))
    if angle >= np.pi:
        raise NodeError(f"twist rotates {angle:.2f} rad; split moves of pi or more")
    R = rotation_from_vector(dtheta)
    T_end = T_start.copy()
    if frame == "hand":
        T_end[:3, 3] += T_start[:3, :3] @ dp
        T_end[:3, :3] = T_start[:3, :3] @ R
    else:
        T_end[:3, 3] += dp
        T_end[:3, :3] = R @ T_start[:3, :3]
    return T_end


def _check_motion_args(direction, twist, frame: str) -> None:
    if (direction is None) == (twist is None):
        raise ValueError("give exactly one of direction (3-vector) or twist (6-vector)")
    if direction is not None:
        d = np.asarray(direction, dtype=float).reshape(-1)
        if d.shape != (3,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) < 1e-12:
            raise ValueError(f"direction must be a non-zero 3-vector, got {direction!r}")
    if twist is not None:
        xi = np.asarray(twist, dtype=float).reshape(-1)
        if xi.shape != (6,) or not np.all(np.isfinite(xi)) or np.linalg.norm(xi) < 1e-12:
            raise ValueError(
                f"twist must be a non-zero 6-vector [vx, vy, vz, wx, wy, wz], got {twist!r}"
            )
    if frame not in ("world", "hand"):
        raise ValueError(f"frame must be 'world' or 'hand', got {frame!r}")


def _check_distance(distance: float | str, name: str = "distance") -> None:
    if isinstance(distance, str):
        return
    if isinstance(distance, bool) or not np.isfinite(distance) or distance <= 0:
        raise ValueError(
            f"{name} must be > 0 or the name of a PrimitiveConfig field, got {distance!r}"
        )


# ---------------------------------------------------------------------------- planning
class PlanToTSRs(ManipulationNode):
    """Plan a collision-free path to any pose of the TSR list at ``{ns}/<tsrs_key>``.

    Reads ``tsrs_key`` (e.g. ``"pregrasp_tsrs"`` or ``"place_tsrs"``); writes ``path``.
    Fails with the planner's status (``timeout``, ``no_ik``, ...) in ``feedback_message``.
    """

    writes = ("path",)

    def __init__(
        self,
        ns: str,
        tsrs_key: str,
        name: str | None = None,
        *,
        timeout: float | str = "planning_timeout",
    ) -> None:
        super().__init__(ns, name, extra_reads=(tsrs_key,))
        _check_distance(timeout, "timeout")
        self.tsrs_key = tsrs_key
        self.timeout = timeout

    def run(self) -> str:
        """Plan and store the path."""
        self.write("path", None)
        tsrs = list(self.require(self.tsrs_key))
        if not tsrs:
            raise NodeError(f"{self.ns}/{self.tsrs_key} holds no TSR")
        robot = self.robot
        result = self.arm.plan_to_tsrs(
            tsrs, timeout=self.config_value(self.timeout, "timeout"), seed=robot.next_seed()
        )
        if not result.success or result.path is None:
            raise NodeError(f"planning {result.status.value}: {result.message}".rstrip(": "))
        self.write("path", np.asarray(result.path))
        return f"{len(result.path)} waypoints to TSR {result.goal_index} of {len(tsrs)}"


class PlanToConfig(ManipulationNode):
    """Plan a collision-free path to a joint configuration.

    The goal is ``configuration`` (an array or ``"home"``) or, when None, ``{ns}/goal_config``.
    Writes ``path``; fails with the planner's status in ``feedback_message``.
    """

    reads = ("goal_config",)
    writes = ("path",)

    def __init__(
        self,
        ns: str,
        name: str | None = None,
        *,
        configuration: Any = None,
        timeout: float | str = "planning_timeout",
    ) -> None:
        super().__init__(ns, name)
        _check_distance(timeout, "timeout")
        self.goal = configuration
        self.timeout = timeout

    def run(self) -> str:
        """Plan and store the path."""
        self.write("path", None)
        goal = self.configuration(self.goal)
        result = self.arm.plan_to_configuration(
            goal, timeout=self.config_value(self.timeout, "timeout"), seed=self.robot.next_seed()
        )
        if not result.success or result.path is None:
            raise NodeError(f"planning {result.status.value}: {result.message}".rstrip(": "))
        self.write("path", np.asarray(result.path))
        return f"{len(result.path)} waypoints"


# ---------------------------------------------------------------------------- timing/running
class Retime(ManipulationNode):
    """Time-parameterise ``{ns}/path`` into ``{ns}/trajectory`` (TOPP-RA, collision-checked)."""

    reads = ("path",)
    writes = ("trajectory",)

    def __init__(
        self, ns: str, name: str | None = None, *, speed_scale: float | str = "transit_speed_scale"
    ) -> None:
        super().__init__(ns, name)
        self.speed_scale = speed_scale

    def run(self) -> str:
        """Retime and store the trajectory."""
        self.write("trajectory", None)
        path = self.require("path")
        traj = retime_for_node(self, path, self.config_value(self.speed_scale, "speed_scale"))
        self.write("trajectory", traj)
        return f"{traj.duration:.2f} s trajectory"


class Execute(ManipulationNode):
    """Run ``{ns}/trajectory`` to the end; fails when execution was aborted or refused.

    Also fails, without moving, when the trajectory does not start within
    ``start_tolerance`` (rad, every joint) of the arm's configuration.
    """

    reads = ("trajectory",)

    def __init__(self, ns: str, name: str | None = None, *, start_tolerance: float = 0.1) -> None:
        super().__init__(ns, name)
        if not np.isfinite(start_tolerance) or start_tolerance <= 0:
            raise ValueError(f"start_tolerance must be > 0 (rad), got {start_tolerance}")
        self.start_tolerance = float(start_tolerance)

    def run(self) -> str:
        """Execute the stored trajectory."""
        return execute_for_node(self, self.require("trajectory"), self.start_tolerance)


# ---------------------------------------------------------------------------- straight lines
class CartesianMove(ManipulationNode):
    """Move the end effector in a straight line: plan through IK, retime, execute.

    Give a ``direction`` (3-vector) or a ``twist`` (6-vector ``[linear; angular]``) in the
    ``"world"`` or ``"hand"`` frame, and a ``distance`` (m; for a pure rotation twist, rad).
    A twist is scaled so its linear part covers ``distance``; position moves on a line and
    orientation by slerp. ``distance`` and ``speed_scale`` may name a PrimitiveConfig field
    (e.g. ``"lift_height"``). With ``allow_partial`` the node moves as far as the line is
    feasible and succeeds if it covered at least ``min_fraction`` of it.
    """

    def __init__(
        self,
        ns: str,
        name: str | None = None,
        *,
        direction=None,
        twist=None,
        distance: float | str,
        frame: str = "world",
        allow_partial: bool = False,
        min_fraction: float = 0.0,
        speed_scale: float | str = "approach_speed_scale",
    ) -> None:
        super().__init__(ns, name)
        _check_motion_args(direction, twist, frame)
        _check_distance(distance)
        if not 0.0 <= min_fraction <= 1.0:
            raise ValueError(f"min_fraction must be in [0, 1], got {min_fraction}")
        self.direction = None if direction is None else np.asarray(direction, dtype=float)
        self.twist = None if twist is None else np.asarray(twist, dtype=float)
        self.distance = distance
        self.frame = frame
        self.allow_partial = bool(allow_partial)
        self.min_fraction = float(min_fraction)
        self.speed_scale = speed_scale

    def run(self) -> str:
        """Plan the line from the current configuration and run it."""
        arm = self.arm
        distance = self.config_value(self.distance, "distance")
        q0 = arm.get_joint_positions()
        T_start = validate_pose(arm.forward_kinematics(q0), "start pose")
        T_end = _end_pose(T_start, self.direction, self.twist, distance, self.frame)
        checker = self.robot.collision_checker(self.arm_name)
        result = plan_cartesian_path(
            arm,
            [T_start, T_end],
            q_start=q0,
            is_valid=checker.is_valid,
            allow_partial=self.allow_partial,
        )
        if result.path is None:
            raise NodeError(f"cartesian path failed: {result.reason}")
        if result.fraction < self.min_fraction:
            raise NodeError(
                f"cartesian path covers {result.fraction:.0%} < {self.min_fraction:.0%}: "
                f"{result.reason}"
            )
        traj = retime_for_node(self, result.path, self.config_value(self.speed_scale, "speed"))
        execute_for_node(self, traj, start_tolerance=0.1)
        return f"moved {result.fraction:.0%} of {distance:.3f}"


class SafeRetract(ManipulationNode):
    """Move straight up (world z) by up to ``distance``; partial motion is fine.

    Succeeds if the arm moved, or if it could not move but is already clear (clearance to
    everything it may not touch at least ``clear_distance`` m). Fails only when it is stuck
    close to an obstacle or execution failed.
    """

    def __init__(
        self,
        ns: str,
        name: str | None = None,
        *,
        distance: float | str = "retreat_height",
        clear_distance: float = 0.02,
        speed_scale: float | str = "approach_speed_scale",
    ) -> None:
        super().__init__(ns, name)
        _check_distance(distance)
        if not np.isfinite(clear_distance) or clear_distance <= 0:
            raise ValueError(f"clear_distance must be > 0 (m), got {clear_distance}")
        self.distance = distance
        self.clear_distance = float(clear_distance)
        self.speed_scale = speed_scale

    def run(self) -> str:
        """Retract as far as possible, or confirm the arm is already clear."""
        arm = self.arm
        distance = self.config_value(self.distance, "distance")
        q0 = arm.get_joint_positions()
        checker = self.robot.collision_checker(self.arm_name)
        result = straight_line_path(
            arm, checker.is_valid, [0.0, 0.0, 1.0], distance, q_start=q0, allow_partial=True
        )
        if result.path is None or len(result.path) < 2:
            clearance = checker.clearance(q0, max_distance=max(0.1, 2 * self.clear_distance))
            if clearance >= self.clear_distance:
                return f"already clear ({clearance:.3f} m); no upward motion possible"
            raise NodeError(
                f"cannot move up ({result.reason}) and clearance is only {clearance:.3f} m"
            )
        traj = retime_for_node(self, result.path, self.config_value(self.speed_scale, "speed"))
        execute_for_node(self, traj, start_tolerance=0.1)
        return f"retracted {result.fraction * distance:.3f} of {distance:.3f} m"


__all__ = [
    "CartesianMove",
    "Execute",
    "PlanToConfig",
    "PlanToTSRs",
    "Retime",
    "SafeRetract",
    "execute_for_node",
    "retime_for_node",
]

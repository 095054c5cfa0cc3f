"""Straight-line end-effector paths solved through IK with branch continuity.

``plan_cartesian_path`` interpolates a list of end-effector poses (linear in position, slerp in
rotation) at a fixed Cartesian step, solves IK at every interpolated pose seeded from the
previous configuration, and accepts the nearest solution only if it stays on the same IK
branch (no joint moves more than ``max_joint_step`` between neighbours). The result is a
joint-space path whose samples all lie on the Cartesian line; retime it with ``arm.retime``.
"""

from __future__ import annotations

import itertools
import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mj_manipulator.core.transforms import (
    make_pose,
    matrix_to_quat,
    pose_error,
    quat_to_matrix,
    rotation_log,
    validate_pose,
)

logger = logging.getLogger(__name__)


@dataclass
class CartesianPathResult:
    """Outcome of a Cartesian path request."""

    success: bool
    path: np.ndarray | None
    fraction: float
    reason: str = ""
    poses: np.ndarray | None = None

    def __bool__(self) -> bool:
        return self.success


def _slerp(q0: np.ndarray, q1: np.ndarray, t: float) -> np.ndarray:
    dot = float(np.dot(q0, q1))
    if dot < 0.0:
        q1, dot = -q1, -dot
    if dot > 0.9995:
        q = q0 + t * (q1 - q0)
        return q / np.linalg.norm(q)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    return (np.sin((1 - t) * theta) * q0 + np.sin(t * theta) * q1) / np.sin(theta)


def interpolate_poses(
    waypoints: Sequence[np.ndarray], step: float, angle_step: float
) -> np.ndarray:
    """Poses every ``step`` metres / ``angle_step`` radians along the waypoint polyline."""
    out = [waypoints[0]]
    for A, B in itertools.pairwise(waypoints):
        dp, dr = pose_error(A, B)
        n = max(1, int(np.ceil(max(dp / step, dr / angle_step))))
        qa, qb = matrix_to_quat(A[:3, :3]), matrix_to_quat(B[:3, :3])
        for k in range(1, n + 1):
            t = k / n
            p = (1 - t) * A[:3, 3] + t * B[:3, 3]
            out.append(make_pose(quat_to_matrix(_slerp(qa, qb, t)), p))
    return np.asarray(out)


def translational_waypoints(
    start_pose: np.ndarray, direction, distance: float, *, frame: str = "world"
) -> list[np.ndarray]:
    """[start, start moved ``distance`` along ``direction`` (world or hand frame)]."""
    T = validate_pose(start_pose, "start_pose")
    d = np.asarray(direction, dtype=float).reshape(-1)
    if d.shape != (3,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) < 1e-12:
        raise ValueError(f"direction must be a non-zero 3-vector, got {direction!r}")
    if not np.isfinite(distance) or distance < 0:
        raise ValueError(f"distance must be >= 0, got {distance}")
    if frame not in ("world", "hand"):
        raise ValueError(f"frame must be 'world' or 'hand', got {frame!r}")
    d = d / np.linalg.norm(d)
    if frame == "hand":
        d = T[:3, :3] @ d
    end = T.copy()
    end[:3, 3] = T[:3, 3] + distance * d
    return [T, end]


def local_ik(
    arm: Any,
    target: np.ndarray,
    q_seed: np.ndarray,
    *,
    tol_pos: float = 1e-6,
    tol_rot: float = 1e-5,
    iterations: int = 20,
    damping: float = 1e-4,
) -> np.ndarray | None:
    """Damped Newton IK from ``q_seed`` (stays on the seed's branch); None if it does not converge.

    For the small steps of a Cartesian path this converges in 2-3 iterations and, unlike a
    global analytic solve, never hops to another branch or another locked-joint sample.
    """
    lower, upper = arm.get_joint_limits()
    q = np.asarray(q_seed, dtype=float).copy()
    for _ in range(iterations):
        T = arm.forward_kinematics(q)
        err = np.empty(6)
        err[:3] = target[:3, 3] - T[:3, 3]
        err[3:] = rotation_log(target[:3, :3] @ T[:3, :3].T)
        if np.linalg.norm(err[:3]) < tol_pos and np.linalg.norm(err[3:]) < tol_rot:
            return q
        J = arm.get_jacobian(q)
        dq = J.T @ np.linalg.solve(J @ J.T + damping * np.eye(6), err)
        q = np.clip(q + dq, lower, upper)
    return None


def plan_cartesian_path(
    arm: Any,
    waypoints: Sequence[np.ndarray],
    *,
    q_start: np.ndarray | None = None,
    step: float = 0.005,
    angle_step: float = 0.02,
    max_joint_step: float = 0.15,
    is_valid: Callable[[np.ndarray], bool] | None = None,
    allow_partial: bool = False,
) -> CartesianPathResult:
    """Joint path that moves the EE through ``waypoints`` on straight lines (see module doc).

    ``waypoints[0]`` should be the EE pose at ``q_start`` (default: the live configuration);
    the path starts at ``q_start``. With ``allow_partial`` the longest valid prefix is
    returned with ``fraction`` < 1 instead of failing.
    """
    if len(waypoints) < 2:
        raise ValueError("waypoints must hold at least two poses")
    poses = [validate_pose(T, f"waypoints[{i}]") for i, T in enumerate(waypoints)]
    if step <= 0 or angle_step <= 0 or max_joint_step <= 0:
        raise ValueError("step, angle_step and max_joint_step must be > 0")
    q = arm.get_joint_positions() if q_start is None else arm.validate_configuration(q_start)
    dense = interpolate_poses(poses, step, angle_step)
    path = [q.copy()]
    reason = ""
    for i, T in enumerate(dense[1:], start=1):
        q_next = local_ik(arm, T, q)
        if q_next is None:
            solutions = arm.ik_solver.solve_valid(T, q) if arm.ik_solver is not None else []
            q_next = solutions[0] if solutions else None
        if q_next is None:
            reason = f"no IK solution at {i}/{len(dense) - 1} along the line"
            break
        if np.max(np.abs(q_next - q)) > max_joint_step:
            reason = (
                f"IK branch switch at {i}/{len(dense) - 1} (joint jump "
                f"{np.max(np.abs(q_next - q)):.3f} rad > {max_joint_step})"
            )
            break
        if is_valid is not None and not is_valid(q_next):
            reason = f"collision at {i}/{len(dense) - 1} along the line"
            break
        path.append(q_next)
        q = q_next
    fraction = (len(path) - 1) / max(1, len(dense) - 1)
    done = len(path) == len(dense)
    if not done:
        logger.debug("cartesian path stopped: %s", reason)
    if done or (allow_partial and len(path) > 1):
        return CartesianPathResult(done, np.asarray(path), fraction, reason, dense[: len(path)])
    return CartesianPathResult(False, None, fraction, reason, None)

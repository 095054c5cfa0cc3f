"""Path constraints from TSRs, enforced by projecting configurations onto the constraint set.

Projection works on end-effector poses in the WORLD frame, so it is correct for any TSR
frame ``T0_w`` and offset ``Tw_e``: at each iteration the TSR gives the pose inside it that
is closest to the current EE pose, the world-frame pose error (translation; rotation vector
of ``R_target R^T``) is formed, and a damped pseudo-inverse step of the EE Jacobian moves
the joints. It stops when every TSR reports ``distance < tolerance``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import mujoco
import numpy as np

from mj_manipulator.planning.joint_space import JointSpace


def tsr_closest_pose(tsr: Any, T: np.ndarray) -> np.ndarray:
    """The pose inside ``tsr`` nearest to ``T`` (uses ``closest_pose`` or ``project``)."""
    fn = getattr(tsr, "closest_pose", None) or getattr(tsr, "project", None)
    if fn is None:
        raise TypeError(f"{type(tsr).__name__} has neither closest_pose() nor project()")
    return np.asarray(fn(T), dtype=float)


def tsr_distance(tsr: Any, T: np.ndarray) -> float:
    """Distance from pose ``T`` to ``tsr`` (first element of ``tsr.distance(T)``)."""
    d = tsr.distance(T)
    return float(d[0] if isinstance(d, tuple) else d)


def tsr_distance_and_closest(tsr: Any, T: np.ndarray) -> tuple[float, np.ndarray]:
    """(distance, closest pose inside ``tsr``) with one projection when the TSR allows it."""
    nearest = getattr(tsr, "nearest", None)
    if nearest is not None:
        return nearest(T)
    closest_bw = getattr(tsr, "closest_bw", None)
    if closest_bw is not None and hasattr(tsr, "pose_at"):
        bw, translation, angle = closest_bw(T)
        return float(translation + angle), np.asarray(tsr.pose_at(bw), dtype=float)
    return tsr_distance(tsr, T), tsr_closest_pose(tsr, T)


def world_pose_error(T: np.ndarray, T_target: np.ndarray) -> np.ndarray:
    """6-vector [translation; rotation vector] taking ``T`` to ``T_target``, world frame."""
    err = np.empty(6)
    err[:3] = T_target[:3, 3] - T[:3, 3]
    R = T_target[:3, :3] @ T[:3, :3].T
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(R).reshape(9))
    mujoco.mju_quat2Vel(err[3:], quat, 1.0)
    return err


class ConstraintProjector:
    """Projects configurations onto the intersection of one or more constraint TSRs."""

    def __init__(
        self,
        tsrs: Sequence[Any],
        space: JointSpace,
        fk: Callable[[np.ndarray], np.ndarray],
        jacobian: Callable[[np.ndarray], np.ndarray],
        *,
        tolerance: float = 1e-3,
        max_iterations: int = 60,
        damping: float = 1e-6,
        max_joint_step: float = 0.2,
    ) -> None:
        if not tsrs:
            raise ValueError("tsrs must contain at least one constraint TSR")
        for i, t in enumerate(tsrs):
            if not hasattr(t, "distance"):
                raise TypeError(f"constraint_tsrs[{i}] has no distance(); expected a TSR")
        if tolerance <= 0:
            raise ValueError(f"tolerance must be > 0, got {tolerance}")
        self.tsrs = list(tsrs)
        self.space = space
        self.fk = fk
        self.jacobian = jacobian
        self.tolerance = float(tolerance)
        self.max_iterations = int(max_iterations)
        self.damping = float(damping)
        self.max_joint_step = float(max_joint_step)
        self.projections = 0

    def violation(self, q: np.ndarray) -> float:
        """Largest TSR distance of the EE pose at ``q`` (0 when inside every TSR)."""
        T = self.fk(q)
        return max(tsr_distance(t, T) for t in self.tsrs)

    def satisfied(self, q: np.ndarray) -> bool:
        """True when ``q`` meets every constraint within the tolerance."""
        return self.violation(q) < self.tolerance

    def project(self, q: np.ndarray) -> np.ndarray | None:
        """A nearby configuration satisfying every constraint, or None if projection fails."""
        self.projections += 1
        q = np.array(q, dtype=float)
        lower, upper, cont = self.space.lower, self.space.upper, self.space.continuous
        m = len(self.tsrs)
        for _ in range(self.max_iterations):
            T = self.fk(q)
            errs = []
            worst = 0.0
            for t in self.tsrs:
                dist, closest = tsr_distance_and_closest(t, T)
                worst = max(worst, dist)
                errs.append(world_pose_error(T, closest))
            if worst < self.tolerance:
                return q
            J = self.jacobian(q)
            e = np.concatenate(errs)
            Js = np.vstack([J] * m) if m > 1 else J
            A = Js @ Js.T + self.damping * np.eye(6 * m)
            dq = Js.T @ np.linalg.solve(A, e)
            n = float(np.linalg.norm(dq))
            if n > self.max_joint_step:
                dq *= self.max_joint_step / n
            if n < 1e-12:
                return None
            q = q + dq
            q = np.where(cont, q, np.clip(q, lower, upper))
        return q if self.satisfied(q) else None

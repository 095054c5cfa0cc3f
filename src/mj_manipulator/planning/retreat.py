"""Straight end-effector retreats: the way out of a shelf, a box or the space under a table.

A configuration whose hand reaches into a narrow space usually got there along the hand's
approach axis (``z`` of the EE frame, as for every grasp site here), and the way out is
the same line backwards - a thin tube in joint space that random tree extensions rarely
find. :class:`Retreat` follows that line from a tree root with damped least-squares
steps of the EE Jacobian, orientation held, until it has gone ``distance`` metres or a
step is blocked; the search adds the steps as tree nodes. Edges are checked like every
other tree edge (lazily, then validated with the final path).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from mj_manipulator.planning.constraints import world_pose_error
from mj_manipulator.planning.joint_space import JointSpace


class Retreat:
    """Backs the end effector out along its approach axis, ``step`` metres at a time."""

    def __init__(
        self,
        space: JointSpace,
        fk: Callable[[np.ndarray], np.ndarray],
        jacobian: Callable[[np.ndarray], np.ndarray],
        distance: float,
        step: float = 0.02,
        damping: float = 1e-6,
    ) -> None:
        if not distance > 0 or not step > 0:
            raise ValueError(f"distance and step must be > 0, got {distance} and {step}")
        self.space = space
        self.fk = fk
        self.jacobian = jacobian
        self.distance = float(distance)
        self.step = float(step)
        self.damping = float(damping)

    def path(
        self, q: np.ndarray, edge_ok: Callable[[np.ndarray, np.ndarray], bool]
    ) -> list[np.ndarray]:
        """Configurations after ``q`` along the retreat, up to the first blocked step."""
        space = self.space
        T0 = self.fk(q)
        direction = -T0[:3, 2]
        out: list[np.ndarray] = []
        current = np.array(q, dtype=float)
        eye = self.damping * np.eye(6)
        for k in range(1, round(self.distance / self.step) + 1):
            target = T0.copy()
            target[:3, 3] += direction * (k * self.step)
            err = world_pose_error(self.fk(current), target)
            J = self.jacobian(current)
            step = J.T @ np.linalg.solve(J @ J.T + eye, err)
            q_new = current + step
            if not space.within_limits(q_new) or not edge_ok(current, q_new):
                break
            out.append(q_new)
            current = q_new
        return out

"""Straight end-effector retreats: the way out of a shelf, a box or the space under a table.

A configuration whose hand reaches into a narrow space usually got there along the hand's
approach axis (``z`` of the EE frame, as for every grasp site here), and the way out is
the same line backwards - a thin tube in joint space that random tree extensions rarely
find. When that line is blocked (a hand pointing down under a table), the way out is
usually towards the robot's base, level, or straight up. :class:`Retreat` follows these
lines from a tree root in that order, each with damped least-squares steps of the EE
Jacobian, orientation held and joints clipped to their limits, until it has gone
``distance`` metres, a step is blocked, or the limits keep the hand more than two steps
off the line; a line that gets less than half way out is followed by the next one, from
the root again. The search adds the steps as tree nodes. Edges are checked like every
other tree edge (lazily, then validated with the final path).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from mj_manipulator.planning.constraints import world_pose_error
from mj_manipulator.planning.joint_space import JointSpace

_UP = np.array([0.0, 0.0, 1.0])


class Retreat:
    """Backs the end effector out of narrow spaces, ``step`` metres at a time.

    ``origin`` (world position of the arm's base, optional) adds the level line towards
    it to the approach axis and the vertical. ``admit`` (optional) must accept every step
    too: constrained plans pass the constraint test, so a line stops where it would leave
    the constraint (the steps hold the hand's orientation, so a line that only constrains
    orientation, like carrying upright, is followed to its end).
    """

    def __init__(
        self,
        space: JointSpace,
        fk: Callable[[np.ndarray], np.ndarray],
        jacobian: Callable[[np.ndarray], np.ndarray],
        distance: float,
        step: float = 0.02,
        damping: float = 1e-6,
        origin: np.ndarray | None = None,
        admit: Callable[[np.ndarray], bool] | None = None,
    ) -> None:
        if not distance > 0 or not step > 0:
            raise ValueError(f"distance and step must be > 0, got {distance} and {step}")
        self.space = space
        self.fk = fk
        self.jacobian = jacobian
        self.distance = float(distance)
        self.step = float(step)
        self.damping = float(damping)
        self.origin = None if origin is None else np.asarray(origin, dtype=float).copy()
        self.admit = admit

    def directions(self, T: np.ndarray) -> list[np.ndarray]:
        """Unit directions to try from EE pose ``T``, in order."""
        out = [-T[:3, 2]]
        if self.origin is not None:
            level = self.origin - T[:3, 3]
            level[2] = 0.0
            n = float(np.linalg.norm(level))
            if n > 1e-6:
                out.append(level / n)
        if all(float(d @ _UP) < 0.99 for d in out):  # not when a line already goes up
            out.append(_UP)
        return out

    def paths(
        self, q: np.ndarray, edge_ok: Callable[[np.ndarray, np.ndarray], bool]
    ) -> list[list[np.ndarray]]:
        """Retreat lines from ``q`` (each a list of configurations after ``q``)."""
        T0 = self.fk(q)
        out = []
        for direction in self.directions(T0):
            path = self.line(q, T0, direction, edge_ok)
            if path:
                out.append(path)
            if len(path) * self.step >= 0.5 * self.distance:
                break
        return out

    def line(
        self,
        q: np.ndarray,
        T0: np.ndarray,
        direction: np.ndarray,
        edge_ok: Callable[[np.ndarray, np.ndarray], bool],
    ) -> list[np.ndarray]:
        """Configurations after ``q`` along one line, up to the first blocked step."""
        space = self.space
        out: list[np.ndarray] = []
        current = np.array(q, dtype=float)
        eye = self.damping * np.eye(6)
        lo, hi = space.lower, space.upper
        for k in range(1, round(self.distance / self.step) + 1):
            target = T0.copy()
            target[:3, 3] += direction * (k * self.step)
            err = world_pose_error(self.fk(current), target)
            if float(np.abs(err[:3]).max()) > 2.0 * self.step:
                break  # joint limits keep the hand off the line
            J = self.jacobian(current)
            step = J.T @ np.linalg.solve(J @ J.T + eye, err)
            q_new = np.where(space.continuous, current + step, np.clip(current + step, lo, hi))
            if not edge_ok(current, q_new) or (self.admit is not None and not self.admit(q_new)):
                break
            out.append(q_new)
            current = q_new
        return out

    def path(
        self, q: np.ndarray, edge_ok: Callable[[np.ndarray, np.ndarray], bool]
    ) -> list[np.ndarray]:
        """The retreat along the approach axis alone (see :meth:`paths`)."""
        T0 = self.fk(q)
        return self.line(q, T0, -T0[:3, 2], edge_ok)

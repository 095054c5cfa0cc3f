"""Clearance rows of the Cartesian QP: a velocity damper on every near geom pair.

For a pair with signed distance ``d``, witness points ``p1`` (on geom 1) and ``p2`` (on
geom 2) and unit normal ``n`` (the direction in which ``p2`` moving away from ``p1``
increases ``d``), the distance changes at ``ḋ = nᵀ (J2(p2) - J1(p1)) qd`` to first order,
with ``Ji(p)`` the translational Jacobian of the point ``p`` fixed to the body that moves
geom ``i`` (zero for the environment). Each step adds the row::

    nᵀ (J2 - J1) qd + s >= b,      0 <= s <= max(b, 0),
    b = min(gain (d_safe - d) / dt, escape_speed)

Above ``d_safe`` (``b < 0``) the slack is pinned to zero: a hard constraint that ``qd = 0``
always meets. Below it the row asks to move back out, and the slack (penalised in the
objective) gives up only that push-out when the other limits make it impossible, never
the rule "do not get closer". See ``docs/cartesian-control.md``, section 8.
"""

from __future__ import annotations

import logging
from typing import Any

import mujoco
import numpy as np

from mj_manipulator.collision.checker import CollisionChecker
from mj_manipulator.collision.proximity import NearPairs, ProximityQuery
from mj_manipulator.control.cartesian.types import CollisionAvoidance
from mj_manipulator.control.clearance_qp import ClearanceSolution, OsqpClearanceQP

logger = logging.getLogger(__name__)

__all__ = ["AvoidanceOption", "ClearanceRows", "CollisionAvoidance", "resolve_avoidance"]


#: What ``collision_avoidance=`` accepts: on/off, a configuration, or None (the default).
AvoidanceOption = bool | CollisionAvoidance | None

_STOCK_AVOIDANCE = CollisionAvoidance()


def resolve_avoidance(
    option: AvoidanceOption, default: CollisionAvoidance | None
) -> CollisionAvoidance | None:
    """The configuration ``option`` asks for: None keeps ``default``, True means the
    default's settings (or the stock ones), False turns avoidance off."""
    if option is None:
        return default
    if isinstance(option, CollisionAvoidance):
        return option
    if option is True:
        return default if default is not None else _STOCK_AVOIDANCE
    if option is False:
        return None
    raise TypeError(
        f"collision_avoidance must be a bool, a CollisionAvoidance or None, got {option!r}"
    )


class ClearanceRows:
    """Near pairs of one controller's arm turned into damper rows, and their OSQP solver.

    ``checker`` decides which pairs count (grasp-aware) and places held objects;
    Jacobians are evaluated in the controller's ``data`` (kinematics and ``mj_comPos``
    done at the same configuration).
    """

    def __init__(
        self,
        checker: CollisionChecker,
        data: mujoco.MjData,
        dof_index: np.ndarray | slice,
        dof: int,
    ) -> None:
        self.query = ProximityQuery(checker)
        self.model = checker.model
        self._data = data
        self._dof_index = dof_index
        self.dof = dof
        self._solvers: dict[bool, OsqpClearanceQP] = {}
        self._solver_key: tuple[Any, ...] | None = None
        self._jac = np.zeros((0, 2, 3, self.model.nv))
        #: The pairs of the latest step, and whether OSQP solved it (a row cut off the box
        #: QP's solution).
        self.last_pairs: NearPairs | None = None
        self.solved = False

    def near(self, q: np.ndarray, config: CollisionAvoidance) -> NearPairs:
        """Pairs within the margin at ``q`` (at most ``max_pairs``, closest first)."""
        pairs = self.query.near_pairs(
            q, config.margin, max_pairs=config.max_pairs, hand_contact=config.hand_contact
        )
        self.last_pairs = pairs
        self.solved = False
        return pairs

    def rows(
        self, pairs: NearPairs, dt: float, config: CollisionAvoidance
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(C, b, s_max) of the damper rows ``C qd + s >= b``, ``0 <= s <= s_max``."""
        model, data = self.model, self._data
        k = len(pairs)
        if self._jac.shape[0] < k:
            self._jac = np.zeros((k, 2, 3, model.nv))
        jac = self._jac[:k]
        jac.fill(0.0)
        for i, (b1, b2) in enumerate(zip(pairs.body1.tolist(), pairs.body2.tolist(), strict=True)):
            if b1 >= 0:
                mujoco.mj_jac(model, data, jac[i, 0], None, pairs.point1[i], b1)
            if b2 >= 0:
                mujoco.mj_jac(model, data, jac[i, 1], None, pairs.point2[i], b2)
        # nᵀ (J2 - J1), restricted to the arm's joints
        rate = np.einsum("kj,kjv->kv", pairs.normal, jac[:, 1] - jac[:, 0])
        C = rate[:, self._dof_index]
        b = np.minimum((config.d_safe - pairs.distance) * (config.gain / dt), config.escape_speed)
        return C, b, np.maximum(b, 0.0)

    def solver(self, config: CollisionAvoidance, slack: bool) -> OsqpClearanceQP:
        """The OSQP instance for ``config``, with or without slack variables (rebuilt when
        its size or settings change)."""
        s = config.osqp
        key = (
            config.max_pairs,
            config.slack_penalty,
            s.eps_abs,
            s.eps_rel,
            s.max_iter,
            s.adaptive_rho,
        )
        if key != self._solver_key:
            self._solvers = {}
            self._solver_key = key
        solver = self._solvers.get(slack)
        if solver is None:
            solver = OsqpClearanceQP(
                self.dof, config.max_pairs, s, slack=slack, slack_linear=config.slack_penalty
            )
            self._solvers[slack] = solver
        return solver

    def solve(
        self,
        H: np.ndarray,
        g: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        rows: tuple[np.ndarray, np.ndarray, np.ndarray],
        config: CollisionAvoidance,
    ) -> ClearanceSolution:
        """The QP with the box and the damper rows ``rows``; the slack variables only
        when some row asks for a push-out (``b > 0``)."""
        C, b, s_max = rows
        self.solved = True
        slack = bool((b > 0.0).any())
        return self.solver(config, slack).solve(H, g, lower, upper, C, b, s_max)

    def reset(self) -> None:
        """Drop the solvers' warm starts."""
        for solver in self._solvers.values():
            solver.reset()

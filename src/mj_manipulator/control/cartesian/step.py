"""One Cartesian control step: a box-constrained damped least-squares QP.

Each :meth:`CartesianStepper.step` solves::

    min_qd  ||S (J qd - v)||² + λ ||qd||²     s.t.  lb <= qd <= ub

where ``S = diag(1, 1, 1, L, L, L)`` weighs rotation against translation with the length
scale ``L`` and the box ``[lb, ub]`` combines the joint velocity limits with the joint
position limits turned into velocity limits for the step ``dt``. The solution is clipped
into the box and the position bounds are shrunk by a few ulps, so the returned ``qd`` and
``q_next = q + qd * dt`` respect the limits exactly, whatever the solver tolerance.
See ``docs/cartesian-control.md`` for the derivation.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING, Self

import mujoco
import numpy as np

from mj_manipulator.collision.checker import CollisionChecker
from mj_manipulator.collision.proximity import NearPairs
from mj_manipulator.control.cartesian.clearance import (
    AvoidanceOption,
    ClearanceRows,
    CollisionAvoidance,
    resolve_avoidance,
)
from mj_manipulator.control.cartesian.types import (
    FRAMES,
    LIMIT_COLLISION,
    LIMIT_JOINT,
    LIMIT_VELOCITY,
    CartesianControllerConfig,
    CartesianStepResult,
    control_period,
)
from mj_manipulator.control.cartesian_qp import make_box_qp_solver
from mj_manipulator.core import validation as check

if TYPE_CHECKING:  # pragma: no cover
    from mj_manipulator.model.arm import Arm

logger = logging.getLogger(__name__)

# Position-derived bounds are multiplied by this so that q + qd * dt stays inside the
# limit after the three roundings of (limit - q) / dt * dt + q (see the docs).
_SHRINK = 1.0 - 8.0 * np.finfo(float).eps
# Stand-in range for continuous joints: far beyond any velocity bound, still finite.
_UNBOUNDED = 1e100
# Slack (m/s) or row multiplier above which a clearance row counts as limiting the step.
_ROW_ACTIVE = 1e-7


def _as_index(indices) -> np.ndarray | slice:
    """A slice when ``indices`` are consecutive (cheaper to apply), else an int array."""
    idx = np.asarray(indices, dtype=int)
    if idx.size and np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size)):
        return slice(int(idx[0]), int(idx[0]) + idx.size)
    return idx


class CartesianStepper:
    """Single control steps of :class:`CartesianController`: kinematics, bounds and the QP.

    Kinematics are evaluated in a private ``MjData``, so nothing here touches the
    simulation; one instance keeps one QP warm start and is not thread-safe. ``checker``
    (default: a grasp-aware ``CollisionChecker`` of the arm, built on first use) decides
    which geom pairs the clearance constraints keep apart.
    """

    def __init__(
        self,
        arm: Arm,
        config: CartesianControllerConfig | None = None,
        *,
        checker: CollisionChecker | None = None,
    ) -> None:
        if checker is not None and not isinstance(checker, CollisionChecker):
            raise TypeError(f"checker must be a CollisionChecker, got {type(checker).__name__}")
        if config is None:
            config = CartesianControllerConfig()
        if not isinstance(config, CartesianControllerConfig):
            raise TypeError(
                f"config must be a CartesianControllerConfig, got {type(config).__name__}"
            )
        for attr in ("joint_qpos_indices", "joint_qvel_indices", "ee_site_id", "env"):
            if not hasattr(arm, attr):
                raise TypeError(f"arm must be an mj_manipulator Arm (missing {attr!r})")
        self.arm = arm
        self.config = config
        n = arm.dof
        self.dof = n
        limits = arm.config.kinematic_limits
        self._vmax = limits.velocity * config.velocity_scale
        self._amax = limits.acceleration * config.acceleration_scale
        lower, upper = arm.get_joint_limits()
        lo = lower + config.position_margin
        hi = upper - config.position_margin
        continuous = np.asarray(arm.is_continuous, dtype=bool)
        lo[continuous] = -_UNBOUNDED
        hi[continuous] = _UNBOUNDED
        if np.any(lo > hi):
            raise ValueError(
                f"position_margin {config.position_margin} leaves no range for joints "
                f"{np.flatnonzero(lo > hi).tolist()}"
            )
        # Bounds are handled as stacked rows [upper side; lower side negated] so both
        # sides take one numpy call each: row 0 bounds +qd, row 1 bounds -qd.
        self._limits = np.vstack((hi, -lo))
        self._sign = np.array([[1.0], [-1.0]])
        two_over_acc = 2.0 / self._amax
        self._two_over_acc = np.vstack((two_over_acc, two_over_acc))
        self._dt_cached = None
        self._vel2 = np.vstack((self._vmax, self._vmax))
        self._weights = np.array([1.0, 1.0, 1.0, *([config.length_scale] * 3)])
        self._weights_col = self._weights[:, None].copy()
        self._damping = config.damping * np.eye(n)
        self._solver = make_box_qp_solver(
            config.solver, n, osqp_settings=config.osqp, pgd_settings=config.pgd
        )
        model = arm.env.model
        self._model = model
        self._data = mujoco.MjData(model)
        self._qpos_idx = _as_index(arm.joint_qpos_indices)
        self._dof_idx = _as_index(arm.joint_qvel_indices)
        self._site = int(arm.ee_site_id)
        self._body = int(model.site_bodyid[self._site])
        tcp = arm.config.tcp_offset
        self._tcp = None if tcp is None else np.asarray(tcp, dtype=float)
        self._jacp = np.zeros((3, model.nv))
        self._jacr = np.zeros((3, model.nv))
        self._J = np.zeros((6, n))
        self._pos = np.zeros(3)
        self._rot = np.eye(3)
        self._checker = checker
        self._clearance: ClearanceRows | None = None
        self.last_result: CartesianStepResult | None = None

    @classmethod
    def from_arm(
        cls,
        arm: Arm,
        config: CartesianControllerConfig | None = None,
        *,
        checker: CollisionChecker | None = None,
    ) -> Self:
        """Build a controller for ``arm`` (same as the constructor)."""
        return cls(arm, config, checker=checker)

    @property
    def checker(self) -> CollisionChecker:
        """The collision checker of the clearance constraints (built on first use)."""
        if self._checker is None:
            self._checker = CollisionChecker.for_arm(self.arm)
        return self._checker

    @property
    def near_pairs(self) -> NearPairs | None:
        """The geom pairs within the margin at the latest step with collision avoidance."""
        return None if self._clearance is None else self._clearance.last_pairs

    def _avoidance(self, option: AvoidanceOption) -> CollisionAvoidance | None:
        return resolve_avoidance(option, self.config.collision_avoidance)

    def _clearance_rows(self) -> ClearanceRows:
        if self._clearance is None:
            self._clearance = ClearanceRows(self.checker, self._data, self._dof_idx, self.dof)
        return self._clearance

    @property
    def solver_name(self) -> str:
        """Name of the QP solver in use."""
        return self._solver.name

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Re-sync to the measured state: drop the solver warm start and the last result."""
        self._solver.reset()
        if self._clearance is not None:
            self._clearance.reset()
        self.last_result = None

    # ------------------------------------------------------------------ kinematics
    def _update_kinematics(self, q: np.ndarray) -> None:
        """EE position, rotation and 6 x dof world Jacobian at ``q`` into the caches."""
        model, data, live = self._model, self._data, self.arm.env.data
        data.qpos[:] = live.qpos
        data.qpos[self._qpos_idx] = q
        if model.nmocap:
            data.mocap_pos[:] = live.mocap_pos
            data.mocap_quat[:] = live.mocap_quat
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        rot = data.site_xmat[self._site].reshape(3, 3)
        pos = data.site_xpos[self._site]
        if self._tcp is None:
            self._rot[:] = rot
            self._pos[:] = pos
        else:
            self._rot[:] = rot @ self._tcp[:3, :3]
            self._pos[:] = pos + rot @ self._tcp[:3, 3]
        mujoco.mj_jac(model, data, self._jacp, self._jacr, self._pos, self._body)
        self._J[:3] = self._jacp[:, self._dof_idx]
        self._J[3:] = self._jacr[:, self._dof_idx]

    def jacobian(self, q=None) -> np.ndarray:
        """6 x dof EE Jacobian (rows [linear; angular], world frame) at ``q`` or the live state."""
        q = self._resolve_q(q)
        self._update_kinematics(q)
        return self._J.copy()

    def ee_pose(self, q=None) -> np.ndarray:
        """EE pose (4x4, world) at ``q`` or the live state, from the controller's kinematics."""
        q = self._resolve_q(q)
        self._update_kinematics(q)
        T = np.eye(4)
        T[:3, :3] = self._rot
        T[:3, 3] = self._pos
        return T

    def _resolve_q(self, q) -> np.ndarray:
        if q is None:
            return self.arm.env.data.qpos[self._qpos_idx].copy()
        return np.array(check.real_array(q, "q", shape=(self.dof,)))

    # ------------------------------------------------------------------ bounds
    def _bounds(self, q: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Stacked box ``[ub; -lb]``, which entries come from position limits, and ``[q; -q]``."""
        if dt != self._dt_cached:
            vel = self._vmax
            if self.config.max_joint_step is not None:
                vel = np.minimum(vel, self.config.max_joint_step / dt)
            self._vel2 = np.vstack((vel, vel))
            self._dt_cached = dt
        q_signed = self._sign * q
        room = self._limits - q_signed  # [upper - q; q - lower], clamped at zero below
        np.maximum(room, 0.0, out=room)
        pos = room / dt
        if self.config.brake_at_limits:
            # Largest v with v*dt + v²/(2a) <= room, written without cancellation.
            brake = (2.0 * room) / (np.sqrt(dt * dt + room * self._two_over_acc) + dt)
            np.minimum(pos, brake, out=pos)
        pos *= _SHRINK
        box = np.minimum(self._vel2, pos)
        return box, pos < self._vel2, q_signed

    def velocity_bounds(self, dt: float, q=None) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) joint-velocity box the QP uses at ``q`` (default: live) for ``dt``."""
        dt = control_period(dt)
        q = self._resolve_q(q)
        box, _, _ = self._bounds(q, dt)
        return -box[1], box[0].copy()

    # ------------------------------------------------------------------ one step
    def step(
        self,
        twist,
        dt: float,
        frame: str = "world",
        q=None,
        *,
        collision_avoidance: AvoidanceOption = None,
    ) -> CartesianStepResult:
        """One control step toward ``twist`` [v; ω] over ``dt`` seconds, from ``q`` or live.

        ``frame="world"`` takes the twist in world axes, ``"hand"`` in the EE's own axes; the
        linear part is the velocity of the EE point either way. ``collision_avoidance``
        (True, False, a :class:`CollisionAvoidance`, or None for the config's default)
        adds clearance constraints for the geom pairs near each other. Nothing is applied
        to the robot; send ``result.q_next`` / ``result.qd`` to it yourself.
        """
        v = check.twist(twist)
        dt = control_period(dt)
        frame = check.choice(frame, "frame", FRAMES)
        avoidance = self._avoidance(collision_avoidance)
        q = self._resolve_q(q)
        self._update_kinematics(q)
        return self._solve(v, dt, frame, q, avoidance)

    def _solve_qp(
        self,
        H: np.ndarray,
        g: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        q: np.ndarray,
        dt: float,
        avoidance: CollisionAvoidance | None,
    ) -> tuple[np.ndarray, str, bool]:
        """(solution, status, a clearance row limits it).

        The box QP always runs. With avoidance on, the pairs within the margin give
        clearance rows; when the box solution already meets every row it is also the
        optimum of the constrained problem (the rows only remove points), so it is kept
        and OSQP runs only when a row cuts it off.
        """
        x, status = self._solver.solve(H, g, lower, upper)
        if avoidance is None:
            return x, status, False
        clearance = self._clearance_rows()
        pairs = clearance.near(q, avoidance)
        if len(pairs) == 0:
            return x, status, False
        rows = clearance.rows(pairs, dt, avoidance)
        C, b, _ = rows
        if (C @ np.minimum(np.maximum(x, lower), upper) >= b).all():
            return x, status, False
        solution = clearance.solve(H, g, lower, upper, rows, avoidance)
        blocked = (solution.slack > _ROW_ACTIVE).any() or (solution.row_force > _ROW_ACTIVE).any()
        return solution.x, solution.status, bool(blocked)

    def _exact_step(
        self,
        x: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        q: np.ndarray,
        dt: float,
        q_signed: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(qd, q_next) from a solver's ``x``: clipped into the box, position limits exact."""
        qd = np.minimum(np.maximum(x, lower), upper)
        q_next = q + qd * dt
        outside = self._sign * q_next > np.maximum(self._limits, q_signed)
        if outside.any():  # rounding beat the ulp margin: hold those joints (exactly safe)
            joints = outside.any(axis=0)
            logger.debug("holding joints %s to keep q_next inside limits", np.flatnonzero(joints))
            qd[joints] = 0.0
            q_next = q + qd * dt
        return qd, q_next

    @staticmethod
    def _limiting_factor(
        qd: np.ndarray,
        H: np.ndarray,
        g: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        from_pos: np.ndarray,
        blocked: bool,
    ) -> str | None:
        """What held the step back: a clearance row, a position limit, a velocity limit."""
        if blocked:
            return LIMIT_COLLISION
        hit_upper = qd == upper
        hit_lower = qd == lower
        if not (hit_upper | hit_lower).any():
            return None
        # A bound binds when the objective's gradient pushes the joint through it.
        grad = H @ qd + g
        gtol = 1e-9 * float(np.abs(g).max())
        bind_upper = hit_upper & (grad < -gtol)
        bind_lower = hit_lower & (grad > gtol)
        if (bind_upper & from_pos[0]).any() or (bind_lower & from_pos[1]).any():
            return LIMIT_JOINT
        if bind_upper.any() or bind_lower.any():
            return LIMIT_VELOCITY
        return None

    def step_joints(
        self,
        qd,
        dt: float,
        q=None,
        *,
        collision_avoidance: AvoidanceOption = None,
    ) -> CartesianStepResult:
        """The joint velocity closest to ``qd`` inside the limits (and clearance rows).

        The joint-space counterpart of :meth:`step`, for joint-space commands such as
        teleop's pose input: minimises ``||x - qd||²`` under the same box and, with
        ``collision_avoidance``, the same clearance constraints. ``twist_achieved`` is the
        EE twist of the result (world frame), ``twist_error`` that of the shortfall, and
        ``achieved_fraction`` the share of ``qd`` kept (``qd·x / |qd|²``).
        """
        want = check.vector(qd, "qd", self.dof)
        dt = control_period(dt)
        avoidance = self._avoidance(collision_avoidance)
        q = self._resolve_q(q)
        self._update_kinematics(q)
        H = np.eye(self.dof)
        g = -want
        box, from_pos, q_signed = self._bounds(q, dt)
        lower, upper = -box[1], box[0]
        x, status, blocked = self._solve_qp(H, g, lower, upper, q, dt, avoidance)
        out, q_next = self._exact_step(x, lower, upper, q, dt, q_signed)
        denom = float(want @ want)
        fraction = float(want @ out) / denom if denom > 0.0 else 1.0
        limiting = self._limiting_factor(out, H, g, lower, upper, from_pos, blocked)
        achieved, error = self._J @ out, self._J @ (want - out)
        result = CartesianStepResult(out, q_next, achieved, error, fraction, limiting, status)
        self.last_result = result
        return result

    def _solve(
        self,
        v: np.ndarray,
        dt: float,
        frame: str,
        q: np.ndarray,
        avoidance: CollisionAvoidance | None = None,
    ) -> CartesianStepResult:
        J, rot, w = self._J, self._rot, self._weights
        hand = frame == "hand"
        v_world = np.concatenate((rot @ v[:3], rot @ v[3:])) if hand else v
        Jw = J * self._weights_col
        vw = v_world * w
        H = Jw.T @ Jw
        H += self._damping
        g = -(Jw.T @ vw)
        box, from_pos, q_signed = self._bounds(q, dt)
        upper = box[0]
        lower = -box[1]
        x, status, blocked = self._solve_qp(H, g, lower, upper, q, dt, avoidance)
        qd, q_next = self._exact_step(x, lower, upper, q, dt, q_signed)

        achieved_world = J @ qd
        denom = float(vw @ vw)
        fraction = float(vw @ (achieved_world * w)) / denom if denom > 0.0 else 1.0
        error_world = v_world - achieved_world
        if hand:
            achieved = np.concatenate((rot.T @ achieved_world[:3], rot.T @ achieved_world[3:]))
            error = np.concatenate((rot.T @ error_world[:3], rot.T @ error_world[3:]))
        else:
            achieved, error = achieved_world, error_world
        limiting = self._limiting_factor(qd, H, g, lower, upper, from_pos, blocked)
        result = CartesianStepResult(qd, q_next, achieved, error, fraction, limiting, status)
        self.last_result = result
        return result

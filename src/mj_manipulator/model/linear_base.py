"""LinearBase: one actuated slide joint (a lift or a rail) that contexts run as an entity.

A ``LinearBase`` exposes what :class:`~mj_manipulator.execution.sim_context.SimContext`
needs from an entity (``joint_qpos_indices``, ``joint_qvel_indices``, ``actuator_ids``,
``config.kinematic_limits``, ``get_joint_limits``) and plans its own motions:
``plan_to(position)`` is a time-optimal trapezoid inside the velocity and acceleration
limits (retimed like every arm path, so execution validates it the same way), with the
entity name set so ``ctx.execute`` knows what to move::

    lift = LinearBase.from_joint(env, "lift", "lift_joint", velocity=0.2, acceleration=0.5)
    with SimContext(env.model, env.data, arms, entities={"lift": lift}) as ctx:
        ctx.execute(lift.plan_to(0.3))
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np

from mj_manipulator.core import validation as check
from mj_manipulator.core.config import EntityConfig, KinematicLimits
from mj_manipulator.core.mujoco_model import name_to_id
from mj_manipulator.trajectory.trajectory import DEFAULT_CONTROL_DT, Trajectory, retime_path

__all__ = ["LinearBase"]

logger = logging.getLogger(__name__)

#: Targets closer than this (m) to the current position need no motion.
POSITION_TOLERANCE = 1e-6


class LinearBase:
    """A controllable entity made of one limited slide joint and (optionally) its actuator.

    ``config.joint_names`` names the slide joint; ``config.actuator_names`` its position
    actuator (found from the joint when omitted; physics mode needs one). Positions are in
    metres along the joint axis, inside the joint's range.
    """

    def __init__(self, env: Any, config: EntityConfig, *, grasp_manager: Any | None = None) -> None:
        if not isinstance(config, EntityConfig):
            raise TypeError(f"config must be an EntityConfig, got {type(config).__name__}")
        if len(config.joint_names) != 1:
            raise ValueError(f"a LinearBase has one joint, got {config.joint_names}")
        self.env = env
        self.config = config
        self.grasp_manager = grasp_manager
        model = env.model
        jid = name_to_id(model, mujoco.mjtObj.mjOBJ_JOINT, config.joint_names[0], "joint")
        if int(model.jnt_type[jid]) != int(mujoco.mjtJoint.mjJNT_SLIDE):
            raise ValueError(f"joint {config.joint_names[0]!r} must be a slide joint")
        if not model.jnt_limited[jid]:
            raise ValueError(f"joint {config.joint_names[0]!r} must have a range (limited)")
        self.joint_id = int(jid)
        self.joint_ids = np.array([jid], dtype=int)
        self.joint_qpos_indices = np.array([model.jnt_qposadr[jid]], dtype=int)
        self.joint_qvel_indices = np.array([model.jnt_dofadr[jid]], dtype=int)
        self.actuator_ids = self._resolve_actuator(model)
        self.lower, self.upper = (float(v) for v in model.jnt_range[jid])
        #: Body the joint moves (everything below it rides on the base).
        self.body_id = int(model.jnt_bodyid[jid])

    @classmethod
    def from_joint(
        cls,
        env: Any,
        name: str,
        joint_name: str,
        *,
        velocity: float,
        acceleration: float,
        actuator_name: str | None = None,
        grasp_manager: Any | None = None,
    ) -> LinearBase:
        """A base ``name`` on ``joint_name`` with speed (m/s) and acceleration (m/s^2) limits."""
        limits = KinematicLimits(np.array([velocity], float), np.array([acceleration], float))
        config = EntityConfig(
            name=name,
            joint_names=[joint_name],
            kinematic_limits=limits,
            actuator_names=None if actuator_name is None else [actuator_name],
        )
        return cls(env, config, grasp_manager=grasp_manager)

    def _resolve_actuator(self, model: mujoco.MjModel) -> np.ndarray:
        names = self.config.actuator_names
        if names:
            if len(names) != 1:
                raise ValueError(f"a LinearBase has one actuator, got {names}")
            return np.array([name_to_id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, names[0], "actuator")])
        for a in range(model.nu):
            if (
                model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
                and model.actuator_trnid[a, 0] == self.joint_id
            ):
                return np.array([a], dtype=int)
        logger.debug("base %r has no actuator: kinematic mode only", self.name)
        return np.zeros(0, dtype=int)

    # ------------------------------------------------------------------ properties
    @property
    def name(self) -> str:
        """The entity name (``config.name``)."""
        return self.config.name

    @property
    def dof(self) -> int:
        """Number of joints: one."""
        return 1

    @property
    def limits(self) -> KinematicLimits:
        """Speed and acceleration limits."""
        return self.config.kinematic_limits

    def get_joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) position limits as length-1 arrays (the joint's range)."""
        return np.array([self.lower]), np.array([self.upper])

    def axis(self) -> np.ndarray:
        """Unit direction of the joint axis in the world frame, from the live data."""
        axis = np.array(self.env.data.xaxis[self.joint_id], dtype=float)
        return axis / np.linalg.norm(axis)

    # ------------------------------------------------------------------ state
    def get_position(self) -> float:
        """Current position (m) from the live data."""
        return float(self.env.data.qpos[self.joint_qpos_indices[0]])

    @property
    def position(self) -> float:
        """Current position (m); same as :meth:`get_position`."""
        return self.get_position()

    def get_joint_positions(self) -> np.ndarray:
        """Current position as a length-1 array (the Arm convention)."""
        return self.env.data.qpos[self.joint_qpos_indices].copy()

    def validate_position(self, position: Any, name: str = "position") -> float:
        """``position`` as a float inside the joint range, or a TypeError/ValueError naming it."""
        value = check.number(position, name)
        if not self.lower <= value <= self.upper:
            raise ValueError(
                f"{name} = {value:.6g} is outside the limits of {self.name!r} "
                f"[{self.lower:.6g}, {self.upper:.6g}]"
            )
        return value

    def set_position(self, position: Any) -> None:
        """Teleport the base (and its actuator target) to ``position`` in the live data."""
        value = self.validate_position(position)
        data = self.env.data
        data.qpos[self.joint_qpos_indices] = value
        data.qvel[self.joint_qvel_indices] = 0.0
        if self.actuator_ids.size:
            data.ctrl[self.actuator_ids] = value
        mujoco.mj_forward(self.env.model, data)

    # ------------------------------------------------------------------ planning
    def plan_to(
        self,
        position: Any,
        *,
        start: Any = None,
        speed_scale: float = 1.0,
        control_dt: float = DEFAULT_CONTROL_DT,
        is_valid: Callable[[np.ndarray], bool] | None = None,
    ) -> Trajectory:
        """A trajectory from ``start`` (default: now) to ``position``, at rest at both ends.

        The motion is the time-optimal trapezoid (or triangle) inside the base's limits,
        scaled by ``speed_scale`` in (0, 1]. ``position`` and ``start`` must lie inside the
        joint range (ValueError otherwise). ``is_valid(q)`` (e.g. the arm clear of the
        world with the base at ``q[0]``) must hold at every sample, else ``RetimingError``.
        """
        target = self.validate_position(position)
        q0 = self.get_position() if start is None else self.validate_position(start, "start")
        speed_scale = check.in_range(speed_scale, "speed_scale", 0.0, 1.0)
        if speed_scale == 0.0:
            raise ValueError("speed_scale must be > 0")
        limits = self.limits.scaled(speed_scale, speed_scale) if speed_scale < 1 else self.limits
        path = np.array([[q0], [target]]) if abs(target - q0) > POSITION_TOLERANCE else [[q0]]
        return retime_path(
            path,
            limits,
            control_dt=control_dt,
            max_deviation=0.0,
            is_valid=is_valid,
            position_limits=([self.lower], [self.upper]),
            entity=self.name,
            joint_names=list(self.config.joint_names),
        )

    def __repr__(self) -> str:
        return (
            f"LinearBase(name={self.name!r}, joint={self.config.joint_names[0]!r}, "
            f"range=[{self.lower:.3g}, {self.upper:.3g}])"
        )

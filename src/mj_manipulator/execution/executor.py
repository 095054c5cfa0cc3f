"""Joint commanders: turn (position, velocity) targets into MuJoCo state or actuator controls."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Protocol

import mujoco
import numpy as np

logger = logging.getLogger(__name__)

#: Joint or actuator indices: a sequence of ints or an integer array.
Indices = Sequence[int] | np.ndarray


class JointExecutor(Protocol):
    """Anything the loop can send a joint target to once per tick."""

    def apply(self, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Command joint positions ``q`` and velocities ``qd`` (None: zero)."""
        ...


class KinematicExecutor:
    """Writes commanded joint positions and velocities straight into ``qpos`` / ``qvel``.

    Also mirrors the command into the actuators' ``ctrl`` so a later switch to physics
    holds the same pose instead of snapping back.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        qpos_indices: Indices,
        qvel_indices: Indices,
        actuator_ids: Indices = (),
    ) -> None:
        self.model = model
        self.data = data
        self.qpos_indices = np.asarray(qpos_indices, dtype=int)
        self.qvel_indices = np.asarray(qvel_indices, dtype=int)
        self.actuator_ids = np.asarray(actuator_ids, dtype=int)

    def apply(self, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Set the joints to ``q`` (and velocities to ``qd``, default zero)."""
        self.data.qpos[self.qpos_indices] = q
        self.data.qvel[self.qvel_indices] = 0.0 if qd is None else qd
        if self.actuator_ids.size == len(self.qpos_indices):
            self.data.ctrl[self.actuator_ids] = q


class PhysicsExecutor:
    """Drives affine position actuators with a position target plus velocity feed-forward.

    MuJoCo position servos compute ``force = kp * ctrl - kp * q - kd * qdot``. Commanding
    ``ctrl = q_des + (kd / kp) * qd_des`` yields ``kp (q_des - q) + kd (qd_des - qdot)``: a PD
    servo that tracks the desired velocity instead of damping toward zero, which removes most
    of the lag a plain position servo shows on a moving trajectory.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        qpos_indices: Indices,
        qvel_indices: Indices,
        actuator_ids: Indices,
        *,
        velocity_feedforward: bool = True,
        lookahead: float = 0.0,
    ) -> None:
        self.model = model
        self.data = data
        self.qpos_indices = np.asarray(qpos_indices, dtype=int)
        self.qvel_indices = np.asarray(qvel_indices, dtype=int)
        self.actuator_ids = np.asarray(actuator_ids, dtype=int)
        if self.actuator_ids.size != self.qpos_indices.size:
            raise ValueError(
                f"actuator_ids must have one actuator per joint ({self.qpos_indices.size}), "
                f"got {self.actuator_ids.size}; physics mode needs position actuators"
            )
        kp = model.actuator_gainprm[self.actuator_ids, 0].astype(float)
        kd = -model.actuator_biasprm[self.actuator_ids, 2].astype(float)
        if np.any(kp <= 0):
            raise ValueError(f"actuators {self.actuator_ids.tolist()} are not position servos")
        if lookahead < 0:
            raise ValueError(f"lookahead must be >= 0 s, got {lookahead}")
        # A command is held for a whole control period: aiming at the middle of the period
        # (lookahead = dt / 2) removes the zero-order-hold half-period lag as well.
        self.kd_over_kp = (kd / kp + lookahead) if velocity_feedforward else np.zeros_like(kp)
        limited = model.actuator_ctrllimited[self.actuator_ids].astype(bool)
        lo = model.actuator_ctrlrange[self.actuator_ids, 0].astype(float)
        hi = model.actuator_ctrlrange[self.actuator_ids, 1].astype(float)
        self.ctrl_low = np.where(limited, lo, -np.inf)
        self.ctrl_high = np.where(limited, hi, np.inf)

    def apply(self, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Set actuator controls so the servos track ``q`` with velocity ``qd``."""
        ctrl = q if qd is None else q + self.kd_over_kp * qd
        self.data.ctrl[self.actuator_ids] = np.clip(ctrl, self.ctrl_low, self.ctrl_high)

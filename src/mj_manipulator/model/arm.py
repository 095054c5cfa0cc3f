"""The generic Arm: one class for every robot, resolved from MuJoCo names."""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from mj_manipulator.core import validation as check
from mj_manipulator.core.config import ArmConfig
from mj_manipulator.core.mujoco_model import add_subtree_gravcomp, name_to_id
from mj_manipulator.core.transforms import pose_inverse, validate_pose
from mj_manipulator.core.validation import vector
from mj_manipulator.planning.arm_planner import plan_for_arm, point_tsrs, retime_for_arm

if TYPE_CHECKING:  # pragma: no cover
    from mj_manipulator.core.protocols import Gripper, IKSolver
    from mj_manipulator.world.environment import Environment

__all__ = ["Arm", "add_subtree_gravcomp"]

logger = logging.getLogger(__name__)

#: How far (rad or m) ``set_joint_positions`` may place a joint outside its limits (an arm
#: resting on a limit in physics reads a hair past it).
SET_LIMIT_TOLERANCE = 1e-3

#: Nominal range given to joints that MuJoCo marks as unlimited.
UNLIMITED_JOINT_RANGE = 2.0 * np.pi

_SUPPORTED_JOINTS = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))


def _planning_limits(timeout: Any, seed: Any) -> tuple[float | None, Any]:
    """``timeout`` (None or finite seconds > 0) and ``seed`` checked at the planning entry."""
    return check.optional_positive(timeout, "timeout"), check.seed(seed)


class Arm:
    """A serial arm in a MuJoCo model: joints, actuators, EE site, kinematics and limits.

    The Arm reads the live ``env.data`` but computes forward kinematics and Jacobians
    for arbitrary configurations in a private scratch ``MjData``, so queries never move
    the simulated robot. One Arm is not thread-safe; give each thread its own fork.
    """

    def __init__(
        self,
        env: Environment,
        config: ArmConfig,
        *,
        ik_solver: IKSolver | None = None,
        gripper: Gripper | None = None,
        grasp_manager: Any | None = None,
    ) -> None:
        if not isinstance(config, ArmConfig):
            raise TypeError(f"config must be an ArmConfig, got {type(config).__name__}")
        self.env = env
        self.config = config
        self.ik_solver = ik_solver
        self.gripper = gripper
        self.grasp_manager = grasp_manager
        register = getattr(grasp_manager, "register_arm", None)
        if callable(register):
            register(config.name)
        model = env.model
        self.joint_ids = np.array(
            [name_to_id(model, mujoco.mjtObj.mjOBJ_JOINT, n, "joint") for n in config.joint_names],
            dtype=int,
        )
        for name, jid in zip(config.joint_names, self.joint_ids, strict=True):
            if int(model.jnt_type[jid]) not in _SUPPORTED_JOINTS:
                raise ValueError(f"joint {name!r} must be a hinge or slide joint")
        self.joint_qpos_indices = model.jnt_qposadr[self.joint_ids].astype(int)
        self.joint_qvel_indices = model.jnt_dofadr[self.joint_ids].astype(int)
        self.actuator_ids = self._resolve_actuators()
        self.ee_site_id = name_to_id(model, mujoco.mjtObj.mjOBJ_SITE, config.ee_site, "site")
        self._tcp = None if config.tcp_offset is None else np.array(config.tcp_offset, dtype=float)
        self._scratch = mujoco.MjData(model)
        self._jacp = np.zeros((3, model.nv))
        self._jacr = np.zeros((3, model.nv))
        lower = model.jnt_range[self.joint_ids, 0].astype(float).copy()
        upper = model.jnt_range[self.joint_ids, 1].astype(float).copy()
        limited = model.jnt_limited[self.joint_ids].astype(bool)
        self.is_continuous = ~limited
        lower[~limited] = -UNLIMITED_JOINT_RANGE
        upper[~limited] = UNLIMITED_JOINT_RANGE
        self._lower, self._upper = lower, upper
        self._ft_ids = self._resolve_ft_sensors()
        self._ft_tare = np.zeros(6)
        self._ft_unavailable: str | None = None
        self._ft_source: Callable[[], np.ndarray] | None = None

    def on_environment(self, env: Environment) -> Arm:
        """This arm (same config and IK solver, no gripper) bound to another environment.

        Planning uses it on its fork; ``env`` must hold a model with the same joint layout.
        """
        return Arm(env, self.config, ik_solver=self.ik_solver, grasp_manager=self.grasp_manager)

    # ------------------------------------------------------------------ resolution
    def _resolve_actuators(self) -> np.ndarray:
        model = self.env.model
        if self.config.actuator_names is not None:
            return np.array(
                [
                    name_to_id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n, "actuator")
                    for n in self.config.actuator_names
                ],
                dtype=int,
            )
        ids = []
        for jid in self.joint_ids:
            match = [
                a
                for a in range(model.nu)
                if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
                and model.actuator_trnid[a, 0] == jid
            ]
            if not match:
                logger.debug("joint id %d has no actuator; arm is kinematic-only", jid)
                return np.zeros(0, dtype=int)
            ids.append(match[0])
        return np.array(ids, dtype=int)

    def _resolve_ft_sensors(self) -> tuple[np.ndarray, np.ndarray] | None:
        cfg, model = self.config, self.env.model
        if cfg.ft_force_sensor is None or cfg.ft_torque_sensor is None:
            return None  # ArmConfig requires both or neither
        out = []
        for name in (cfg.ft_force_sensor, cfg.ft_torque_sensor):
            sid = name_to_id(model, mujoco.mjtObj.mjOBJ_SENSOR, name, "sensor")
            if model.sensor_dim[sid] != 3:
                raise ValueError(f"sensor {name!r} must be 3-dimensional")
            adr = model.sensor_adr[sid]
            out.append(np.arange(adr, adr + 3))
        return out[0], out[1]

    # ------------------------------------------------------------------ properties
    @property
    def name(self) -> str:
        """The arm's name from its config."""
        return self.config.name

    @property
    def dof(self) -> int:
        """Number of arm joints."""
        return len(self.joint_ids)

    @property
    def model(self) -> mujoco.MjModel:
        """The environment's MjModel."""
        return self.env.model

    @property
    def data(self) -> mujoco.MjData:
        """The environment's live MjData."""
        return self.env.data

    @property
    def has_ft_sensor(self) -> bool:
        """True when a wrist force/torque reading exists (MuJoCo sensors or a driver source)."""
        return self._ft_ids is not None or self._ft_source is not None

    # ------------------------------------------------------------------ checks
    def validate_configuration(self, q, name: str = "q") -> np.ndarray:
        """Return ``q`` as a finite float vector of length ``dof`` or raise a ValueError."""
        return vector(q, name, self.dof)

    def get_joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) joint position limits; unlimited joints get ±2π."""
        return self._lower.copy(), self._upper.copy()

    def within_limits(self, q, tol: float = 0.0) -> bool:
        """True when every joint of ``q`` lies inside its limits (widened by ``tol``)."""
        q = self.validate_configuration(q)
        tol = check.non_negative(tol, "tol")
        return bool(np.all(q >= self._lower - tol) and np.all(q <= self._upper + tol))

    def clip_to_limits(self, q) -> np.ndarray:
        """``q`` clipped into the joint limits."""
        return np.clip(self.validate_configuration(q), self._lower, self._upper)

    # ------------------------------------------------------------------ live state
    def get_joint_positions(self) -> np.ndarray:
        """Current joint positions from the live data (a copy)."""
        return self.env.data.qpos[self.joint_qpos_indices].copy()

    def get_joint_velocities(self) -> np.ndarray:
        """Current joint velocities from the live data (a copy)."""
        return self.env.data.qvel[self.joint_qvel_indices].copy()

    def set_joint_positions(self, q, *, zero_velocity: bool = True) -> None:
        """Teleport the arm to ``q`` in the live data and recompute kinematics.

        ``q`` must lie inside the joint limits (to ``SET_LIMIT_TOLERANCE``).
        """
        q = self.validate_configuration(q)
        if not self.within_limits(q, SET_LIMIT_TOLERANCE):
            j = int(np.argmax(np.maximum(self._lower - q, q - self._upper)))
            raise ValueError(
                f"q[{j}] = {q[j]:.6g} is outside the joint limits of {self.name!r} "
                f"[{self._lower[j]:.6g}, {self._upper[j]:.6g}]"
            )
        data = self.env.data
        data.qpos[self.joint_qpos_indices] = q
        if zero_velocity:
            data.qvel[self.joint_qvel_indices] = 0.0
        mujoco.mj_forward(self.env.model, data)

    def get_ee_pose(self) -> np.ndarray:
        """End-effector pose (4x4, world) at the live joint positions."""
        return self._fk_from_qpos(self.env.data.qpos, None)

    # ------------------------------------------------------------------ kinematics
    def _fk_from_qpos(self, qpos: np.ndarray, q: np.ndarray | None) -> np.ndarray:
        scratch = self._scratch
        scratch.qpos[:] = qpos
        if q is not None:
            scratch.qpos[self.joint_qpos_indices] = q
        scratch.mocap_pos[:] = self.env.data.mocap_pos
        scratch.mocap_quat[:] = self.env.data.mocap_quat
        mujoco.mj_kinematics(self.env.model, scratch)
        T = np.eye(4)
        T[:3, :3] = scratch.site_xmat[self.ee_site_id].reshape(3, 3)
        T[:3, 3] = scratch.site_xpos[self.ee_site_id]
        if self._tcp is not None:
            T = T @ self._tcp
        return T

    def forward_kinematics(self, q) -> np.ndarray:
        """End-effector pose (4x4, world) at ``q``; the live data is untouched."""
        q = self.validate_configuration(q)
        return self._fk_from_qpos(self.env.data.qpos, q)

    def get_site_pose(self) -> np.ndarray:
        """Pose of the EE site itself (without ``tcp_offset``) at the live joint positions."""
        T = self.get_ee_pose()
        if self._tcp is not None:
            T = T @ pose_inverse(self._tcp)
        return T

    def get_jacobian(self, q=None) -> np.ndarray:
        """6 x dof Jacobian of the EE point, rows [linear; angular], world frame.

        Evaluated at ``q`` (default: the live configuration) in the scratch data.
        """
        q = self.get_joint_positions() if q is None else self.validate_configuration(q)
        T = self._fk_from_qpos(self.env.data.qpos, q)
        model, scratch = self.env.model, self._scratch
        mujoco.mj_comPos(model, scratch)
        point = T[:3, 3].copy()
        body = model.site_bodyid[self.ee_site_id]
        mujoco.mj_jac(model, scratch, self._jacp, self._jacr, point, body)
        J = np.empty((6, self.dof))
        J[:3] = self._jacp[:, self.joint_qvel_indices]
        J[3:] = self._jacr[:, self.joint_qvel_indices]
        return J

    # ------------------------------------------------------------------ IK
    def inverse_kinematics(self, pose, q_init=None, *, valid_only: bool = True) -> list[np.ndarray]:
        """IK solutions for an EE pose, nearest to ``q_init`` first (needs an ik_solver)."""
        if self.ik_solver is None:
            raise RuntimeError(f"arm {self.name!r} has no IK solver (built with with_ik='none'?)")
        pose = validate_pose(pose, "pose")
        if q_init is not None:
            q_init = self.validate_configuration(q_init, "q_init")
        if valid_only:
            return self.ik_solver.solve_valid(pose, q_init)
        return self.ik_solver.solve(pose, q_init)

    # ------------------------------------------------------------------ planning
    # Thin pass-throughs to mj_manipulator.planning, which works on any ArmLike. Every plan
    # runs on the arm's planning fork, never on the live data; defaults come from
    # ``config.planning_defaults``; failures are PlanningResults.
    def plan_to_configuration(self, q, *, constraint_tsrs=None, timeout=None, seed=None, **kw):
        """Plan a collision-free path from the current configuration to ``q``."""
        timeout, seed = _planning_limits(timeout, seed)
        goal = self.validate_configuration(q, "q")
        return plan_for_arm(
            self, goal=goal, constraint_tsrs=constraint_tsrs, timeout=timeout, seed=seed, **kw
        )

    def plan_to_configurations(self, qs, *, constraint_tsrs=None, timeout=None, seed=None, **kw):
        """Plan to whichever of the configurations ``qs`` is reached first (``goal_index``)."""
        timeout, seed = _planning_limits(timeout, seed)
        return plan_for_arm(
            self, goal=qs, constraint_tsrs=constraint_tsrs, timeout=timeout, seed=seed, **kw
        )

    def plan_to_pose(self, pose, *, constraint_tsrs=None, timeout=None, seed=None, **kw):
        """Plan to an EE pose (4x4, world): a point TSR goal, IK inside the planner."""
        timeout, seed = _planning_limits(timeout, seed)
        return self.plan_to_poses(
            [validate_pose(pose, "pose")],
            constraint_tsrs=constraint_tsrs,
            timeout=timeout,
            seed=seed,
            **kw,
        )

    def plan_to_poses(self, poses, *, constraint_tsrs=None, timeout=None, seed=None, **kw):
        """Plan to any of several EE poses (union of point TSRs; ``goal_index`` says which)."""
        timeout, seed = _planning_limits(timeout, seed)
        return self.plan_to_tsrs(
            point_tsrs(poses), constraint_tsrs=constraint_tsrs, timeout=timeout, seed=seed, **kw
        )

    def plan_to_tsrs(self, goal_tsrs, *, constraint_tsrs=None, timeout=None, seed=None, **kw):
        """Plan to a union of goal TSRs (EE pose regions); ``goal_index`` names the one reached."""
        timeout, seed = _planning_limits(timeout, seed)
        return plan_for_arm(
            self,
            goal_tsrs=goal_tsrs,
            constraint_tsrs=constraint_tsrs,
            timeout=timeout,
            seed=seed,
            **kw,
        )

    def retime(self, path, **kw):
        """TOPP-RA trajectory for a path (array or successful PlanningResult), collision-checked."""
        return retime_for_arm(self, path, **kw)

    # ------------------------------------------------------------------ F/T
    def set_ft_unavailable(self, reason: str | None) -> None:
        """Mark F/T readings unavailable (e.g. kinematic simulation) with a reason, or clear it."""
        self._ft_unavailable = reason

    def set_ft_source(self, source: Callable[[], np.ndarray] | None) -> None:
        """Read the wrench from ``source()`` (e.g. a hardware driver) instead of MuJoCo sensors."""
        self._ft_source = source

    def _read_ft(self) -> np.ndarray:
        if self._ft_source is not None:
            return np.asarray(self._ft_source(), dtype=float).reshape(6)
        if self._ft_unavailable is not None and self._ft_ids is not None:
            raise RuntimeError(f"arm {self.name!r}: {self._ft_unavailable}")
        if self._ft_ids is None:
            raise RuntimeError(
                f"arm {self.name!r} has no F/T sensor; set ft_force_sensor and "
                "ft_torque_sensor in its ArmConfig"
            )
        sd = self.env.data.sensordata
        return np.concatenate([sd[self._ft_ids[0]], sd[self._ft_ids[1]]])

    def get_ft_wrench(self) -> np.ndarray:
        """Tared wrist wrench [fx, fy, fz, tx, ty, tz] in the sensor frame (physics mode)."""
        return self._read_ft() - self._ft_tare

    def tare_ft(self) -> None:
        """Record the current F/T reading as zero (removes tool weight and bias)."""
        self._ft_tare = self._read_ft().copy()

    def __repr__(self) -> str:
        return f"Arm(name={self.name!r}, dof={self.dof}, ee_site={self.config.ee_site!r})"

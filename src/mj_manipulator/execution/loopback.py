"""LoopbackDriver: a RobotDriver played by a second, independent MuJoCo simulation.

It is how the hardware path is tested without hardware, and a template for a real driver.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np

from mj_manipulator.core.free_joints import free_joint_bodies
from mj_manipulator.core.transforms import pose_from_pos_quat
from mj_manipulator.execution.executor import PhysicsExecutor
from mj_manipulator.execution.robot_driver import GripperReading


class LoopbackDriver:
    """A RobotDriver played by an independent MuJoCo physics simulation ("the real robot").

    ``arms`` are Arms built on a model with the same structure as ``world_model``; only their
    names, indices and grippers are used, re-bound to the loopback's own data. ``entities``
    (e.g. a ``LinearBase``) are played the same way, by their joint indices and actuators.
    """

    def __init__(
        self,
        world_model: mujoco.MjModel,
        arms: Mapping[str, Any],
        *,
        world_data: mujoco.MjData | None = None,
        realtime: bool = False,
        wrench_sensors: Mapping[str, tuple[str, str]] | None = None,
        entities: Mapping[str, Any] | None = None,
    ) -> None:
        self.model = copy.deepcopy(world_model)
        self.data = mujoco.MjData(self.model)
        if world_data is not None:
            self._copy_state(world_data)
        mujoco.mj_forward(self.model, self.data)
        self.realtime = realtime
        self._last_cycle = time.perf_counter()
        self._joints: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self._executors: dict[str, PhysicsExecutor] = {}
        self._grippers: dict[str, Any] = {}
        for name, arm in {**dict(entities or {}), **dict(arms)}.items():
            qpos = np.asarray(arm.joint_qpos_indices, dtype=int)
            qvel = np.asarray(arm.joint_qvel_indices, dtype=int)
            self._joints[name] = (qpos, qvel)
            self._executors[name] = PhysicsExecutor(
                self.model, self.data, qpos, qvel, arm.actuator_ids
            )
            self._executors[name].apply(self.data.qpos[qpos].copy())
            gripper = getattr(arm, "gripper", None)
            if gripper is not None and hasattr(gripper, "rebind"):
                self._grippers[name] = gripper.rebind(self.model, self.data)
        self._wrench_adr: dict[str, np.ndarray] = {}
        for name, (force, torque) in (wrench_sensors or {}).items():
            adrs = []
            for sensor in (force, torque):
                sid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SENSOR, sensor)
                if sid < 0:
                    raise ValueError(f"wrench_sensors: no sensor named {sensor!r}")
                a = int(self.model.sensor_adr[sid])
                adrs.extend(range(a, a + 3))
            self._wrench_adr[name] = np.asarray(adrs, dtype=int)
        self._substeps = 1

    def _copy_state(self, src: mujoco.MjData) -> None:
        spec = int(mujoco.mjtState.mjSTATE_INTEGRATION)
        state = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, src, state, spec)
        mujoco.mj_setState(self.model, self.data, state, spec)

    def _check(self, name: str) -> None:
        if name not in self._joints:
            raise ValueError(f"unknown arm {name!r}; driver arms: {sorted(self._joints)}")

    def send_joint_command(self, name: str, q: np.ndarray, qd: np.ndarray) -> None:
        """Set the loopback robot's servo targets."""
        self._check(name)
        self._executors[name].apply(np.asarray(q, float), np.asarray(qd, float))

    def read_joint_state(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Measured joints of the loopback robot."""
        self._check(name)
        qpos, qvel = self._joints[name]
        return self.data.qpos[qpos].copy(), self.data.qvel[qvel].copy()

    def command_gripper(self, name: str, fraction: float) -> None:
        """Drive the loopback gripper actuator."""
        self._check(name)
        if name in self._grippers:
            self._grippers[name].command(float(np.clip(fraction, 0.0, 1.0)))

    def read_gripper(self, name: str) -> GripperReading:
        """Opening, motion and object detection (both fingers in contact) of the gripper."""
        self._check(name)
        gripper = self._grippers.get(name)
        if gripper is None:
            return GripperReading(0.0, False, False)
        return GripperReading(
            position=gripper.get_position(),
            moving=gripper.get_speed() > 2e-3,
            object_detected=bool(gripper.held_body_ids()),
        )

    def read_wrench(self, name: str) -> np.ndarray | None:
        """Wrist wrench from the loopback's MuJoCo sensors, when configured."""
        adr = self._wrench_adr.get(name)
        return None if adr is None else self.data.sensordata[adr].copy()

    def read_object_poses(self) -> dict[str, np.ndarray]:
        """Ground-truth poses of free bodies: the loopback's stand-in for perception."""
        out = {}
        model, data = self.model, self.data
        for name, joint in free_joint_bodies(model).items():
            adr = int(model.jnt_qposadr[joint])
            out[name] = pose_from_pos_quat(data.qpos[adr : adr + 3], data.qpos[adr + 3 : adr + 7])
        return out

    def wait_for_cycle(self, dt: float) -> None:
        """Step the loopback physics by one control period (paced to wall time if realtime)."""
        n = max(1, round(dt / self.model.opt.timestep))
        for _ in range(n):
            mujoco.mj_step(self.model, self.data)
        if self.realtime:
            delay = self._last_cycle + dt - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            self._last_cycle = time.perf_counter()

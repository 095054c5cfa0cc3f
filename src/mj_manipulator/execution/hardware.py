"""HardwareContext: the ExecutionContext over a real robot, through a small driver interface.

The local MuJoCo model becomes a mirror of the robot: every control cycle the context sends
the current joint targets to the driver, waits for the next cycle, reads the measured joint
states, gripper openings and (if the driver has perception) object poses back into the
local ``MjData``. Planning, collision checking and grasp bookkeeping keep working on that
mirror, so task code written against SimContext runs unchanged.

:class:`LoopbackDriver` plays the robot with a second, independent MuJoCo simulation. It is
how the abstraction is tested without hardware, and a template for a real driver.
"""

from __future__ import annotations

import copy
import logging
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import mujoco
import numpy as np

from mj_manipulator.core.free_joints import free_joint_bodies, free_qpos_adr, write_free_joint_pose
from mj_manipulator.core.results import ExecutionResult, ExecutionStatus
from mj_manipulator.core.transforms import pose_from_pos_quat
from mj_manipulator.execution.arm_controller import GripperActionConfig, SimArmController
from mj_manipulator.execution.commanded import Commanded
from mj_manipulator.execution.executor import PhysicsExecutor
from mj_manipulator.execution.sim_context import SimContext
from mj_manipulator.execution.tasks import TaskGenerator

logger = logging.getLogger(__name__)


@dataclass
class GripperReading:
    """What a gripper reports: closing fraction (0 open, 1 closed), motion and object detection."""

    position: float
    moving: bool
    object_detected: bool


@runtime_checkable
class RobotDriver(Protocol):
    """The minimum a robot needs to offer: joint commands and state, gripper, wrench."""

    def send_joint_command(self, name: str, q: np.ndarray, qd: np.ndarray) -> None:
        """Command joint positions and feed-forward velocities for one arm or entity."""
        ...

    def read_joint_state(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Measured (positions, velocities) of one arm or entity."""
        ...

    def command_gripper(self, name: str, fraction: float) -> None:
        """Command an arm's gripper to a closing fraction in [0, 1]."""
        ...

    def read_gripper(self, name: str) -> GripperReading:
        """The arm's gripper state."""
        ...

    def read_wrench(self, name: str) -> np.ndarray | None:
        """Wrist wrench [fx, fy, fz, tx, ty, tz], or None without a sensor."""
        ...

    def wait_for_cycle(self, dt: float) -> None:
        """Block until the next control cycle (a real driver paces to its controller)."""
        ...


class _DriverExecutor:
    """Executor that forwards joint targets to the driver."""

    def __init__(self, driver: RobotDriver, name: str) -> None:
        self.driver = driver
        self.name = name

    def apply(self, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Send the target to the robot."""
        self.driver.send_joint_command(self.name, q, np.zeros_like(q) if qd is None else qd)


class HardwareArmController(SimArmController):
    """``ctx.arm(name)`` on hardware: gripper actions go through the driver."""

    def __init__(
        self, ctx: HardwareContext, name: str, config: GripperActionConfig | None = None
    ) -> None:
        super().__init__(ctx, name, config)
        self.driver = ctx.driver

    def _close_task(self, object_name: str | None) -> TaskGenerator:
        return self._driver_gripper_task(1.0, self.config.close_timeout)

    def _open_task(self) -> TaskGenerator:
        return self._driver_gripper_task(0.0, self.config.open_timeout)

    def _driver_gripper_task(self, fraction: float, timeout: float) -> TaskGenerator:
        self.driver.command_gripper(self.name, fraction)
        max_ticks = round(timeout / self.ctx.control_dt)
        for k in range(max_ticks):
            yield
            reading = self.driver.read_gripper(self.name)
            if k > 3 and not reading.moving:
                break
        return ExecutionResult(ExecutionStatus.SUCCEEDED, "gripper settled")

    def _pick_held(self, object_name: str | None) -> str | None:
        if not self.driver.read_gripper(self.name).object_detected:
            return None
        if object_name is not None:
            return object_name
        return super()._pick_held(None)


class HardwareContext(SimContext):
    """ExecutionContext for a real robot behind a :class:`RobotDriver`."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        arms: Mapping[str, Any],
        driver: RobotDriver,
        *,
        entities: Mapping[str, Any] | None = None,
        control_dt: float = 0.008,
        grasp_manager: Any | None = None,
    ) -> None:
        if not isinstance(driver, RobotDriver):
            raise TypeError("driver must implement the RobotDriver protocol")
        self.driver = driver
        super().__init__(
            model,
            data,
            arms,
            physics=False,
            entities=entities,
            control_dt=control_dt,
            grasp_manager=grasp_manager,
        )
        for name, arm in self.arms.items():
            if hasattr(arm, "set_ft_source") and driver.read_wrench(name) is not None:
                arm.set_ft_unavailable(None)
                arm.set_ft_source(lambda n=name: driver.read_wrench(n))
        for verifier in self.verifiers.values():
            verifier.ft_available = True

    def _make_commanded(self, name: str, item: Any) -> Commanded:
        """The commanded joints of one arm or entity, whose targets go to the driver."""
        cmd = super()._make_commanded(name, item)
        cmd.executor = _DriverExecutor(self.driver, name)
        return cmd

    @property
    def can_settle_objects(self) -> bool:
        """Real objects settle by themselves; nothing to simulate."""
        return False

    def __enter__(self) -> HardwareContext:
        self._read_back()
        super().__enter__()
        return self

    def _advance_world(self) -> None:
        self.driver.wait_for_cycle(self.config.control_dt)
        self._read_back()
        self.data.time += self.config.control_dt

    def _read_back(self) -> None:
        """Mirror the measured robot (and perceived objects) into the local MjData."""
        data = self.data
        for cmd in self._commanded.values():
            q, qd = self.driver.read_joint_state(cmd.name)
            data.qpos[cmd.qpos_indices] = q
            data.qvel[cmd.qvel_indices] = qd
        for name, arm in self.arms.items():
            gripper = getattr(arm, "gripper", None)
            if gripper is not None and hasattr(gripper, "set_kinematic_position"):
                gripper.set_kinematic_position(self.driver.read_gripper(name).position)
        perceive = getattr(self.driver, "read_object_poses", None)
        if perceive is not None:
            for obj, pose in perceive().items():
                adr = free_qpos_adr(self.model, obj)
                if adr is not None:
                    write_free_joint_pose(data, adr, pose)
        elif self.grasp_manager is not None:
            mujoco.mj_kinematics(self.model, data)
            self.grasp_manager.update_attached_poses(data)
        mujoco.mj_forward(self.model, data)

    def arm(self, name: str) -> Any:
        """Per-arm controller whose gripper actions go through the driver."""
        if name not in self.arms:
            raise ValueError(f"unknown arm {name!r}; arms: {sorted(self.arms)}")
        handle = self._arm_handles.get(name)
        if handle is None:
            handle = HardwareArmController(self, name)
            self._arm_handles[name] = handle
        return handle


class LoopbackDriver:
    """A RobotDriver played by an independent MuJoCo physics simulation ("the real robot").

    ``arms`` are Arms built on a model with the same structure as ``world_model``; only their
    names, indices and grippers are used, re-bound to the loopback's own data.
    """

    def __init__(
        self,
        world_model: mujoco.MjModel,
        arms: Mapping[str, Any],
        *,
        world_data: mujoco.MjData | None = None,
        realtime: bool = False,
        wrench_sensors: Mapping[str, tuple[str, str]] | None = None,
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
        for name, arm in arms.items():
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

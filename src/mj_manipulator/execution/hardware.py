"""HardwareContext: the ExecutionContext over a real robot, through a small driver interface.

The local MuJoCo model becomes a mirror of the robot: every control cycle the context sends
the current joint targets to the driver, waits for the next cycle, reads the measured joint
states, gripper openings and (if the driver has perception) object poses back into the
local ``MjData``. Planning, collision checking and grasp bookkeeping keep working on that
mirror, so task code written against SimContext runs unchanged.

Every driver call goes through a :class:`~mj_manipulator.execution.driver_link.DriverLink`:
a driver that raises, overruns its cycle, disconnects or returns NaN, wrongly shaped or
frozen readings latches a *fault* (``ctx.fault``). The context then stops safely: it holds
every joint at its last valid measured position (at its last command when the readings are
frozen) with zero velocity and sends that at once; the running ``execute()`` returns
``FAULT`` naming the fault; the loop keeps running; ``estop()`` still works; commands are
refused until :meth:`HardwareContext.clear_fault` (which first checks the driver reads well).

:class:`LoopbackDriver` (in :mod:`~mj_manipulator.execution.loopback`) plays the robot with
a second, independent MuJoCo simulation.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np

from mj_manipulator.core.free_joints import free_qpos_adr, write_free_joint_pose
from mj_manipulator.core.results import ExecutionResult, ExecutionStatus
from mj_manipulator.execution.arm_controller import GripperActionConfig, SimArmController
from mj_manipulator.execution.commanded import Commanded
from mj_manipulator.execution.driver_link import DriverLink, HardwareFaultConfig
from mj_manipulator.execution.estop import Fault
from mj_manipulator.execution.loopback import LoopbackDriver
from mj_manipulator.execution.robot_driver import GripperReading, RobotDriver
from mj_manipulator.execution.safe_stop import hold_joints
from mj_manipulator.execution.sim_context import SimContext
from mj_manipulator.execution.tasks import TaskGenerator

__all__ = [
    "GripperReading",
    "HardwareArmController",
    "HardwareContext",
    "HardwareFaultConfig",
    "LoopbackDriver",
    "RobotDriver",
]

logger = logging.getLogger(__name__)


class _DriverExecutor:
    """Executor that forwards joint targets to the driver (through the checked link)."""

    def __init__(self, link: DriverLink, name: str) -> None:
        self.link = link
        self.name = name

    def apply(self, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Send the target to the robot."""
        self.link.send(self.name, q, np.zeros_like(q) if qd is None else qd)


class HardwareArmController(SimArmController):
    """``ctx.arm(name)`` on hardware: gripper actions go through the driver."""

    def __init__(
        self, ctx: HardwareContext, name: str, config: GripperActionConfig | None = None
    ) -> None:
        super().__init__(ctx, name, config)
        self.driver = ctx.driver
        self.link = ctx.driver_link

    def _close_task(self, object_name: str | None) -> TaskGenerator:
        return self._driver_gripper_task(1.0, self.config.close_timeout)

    def _open_task(self) -> TaskGenerator:
        return self._driver_gripper_task(0.0, self.config.open_timeout)

    def _driver_gripper_task(self, fraction: float, timeout: float) -> TaskGenerator:
        failed = ExecutionResult(ExecutionStatus.FAULT, f"gripper of {self.name!r}: driver fault")
        if not self.link.command_gripper(self.name, fraction):
            return failed
        max_ticks = round(timeout / self.ctx.control_dt)
        for k in range(max_ticks):
            yield
            reading = self.link.read_gripper(self.name)
            if reading is None:
                return failed
            if k > 3 and not reading.moving:
                break
        return ExecutionResult(ExecutionStatus.SUCCEEDED, "gripper settled")

    def _pick_held(self, object_name: str | None) -> str | None:
        reading = self.link.read_gripper(self.name)
        if reading is None or not reading.object_detected:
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
        faults: HardwareFaultConfig | None = None,
    ) -> None:
        if not isinstance(driver, RobotDriver):
            raise TypeError("driver must implement the RobotDriver protocol")
        if faults is not None and not isinstance(faults, HardwareFaultConfig):
            raise TypeError(f"faults must be a HardwareFaultConfig, got {type(faults).__name__}")
        self.driver = driver
        self.driver_link = DriverLink(
            driver,
            on_fault=self._on_driver_fault,
            clock=lambda: float(self.data.time),
            config=faults or HardwareFaultConfig(),
        )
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
                arm.set_ft_source(lambda n=name: self.driver_link.read_wrench(n))
        for verifier in self.verifiers.values():
            verifier.ft_available = True

    def _make_commanded(self, name: str, item: Any) -> Commanded:
        """The commanded joints of one arm or entity, whose targets go to the driver."""
        cmd = super()._make_commanded(name, item)
        cmd.executor = _DriverExecutor(self.driver_link, name)
        return cmd

    @property
    def can_settle_objects(self) -> bool:
        """Real objects settle by themselves; nothing to simulate."""
        return False

    def __enter__(self) -> HardwareContext:
        self._read_back()
        super().__enter__()
        return self

    # ------------------------------------------------------------------ faults
    def _on_driver_fault(self, fault: Fault) -> None:
        """Latch a driver fault and send the safe stop now, mid-tick if need be."""
        self.latch_fault(fault)
        hold_joints(self._commanded, self._estop)  # the mirror holds only valid readings
        self._commanded.apply()

    def _clear_fault(self) -> None:
        """Clear only once the driver reads well again; hold where the robot is."""
        problem = self.driver_link.probe(self._commanded.dofs())
        if problem is not None:
            raise RuntimeError(f"cannot clear the fault: {problem}")
        self.driver_link.reset()
        self._read_back()
        self._commanded.hold()
        self._commanded.apply()
        self._estop.clear_fault()

    # ------------------------------------------------------------------ the cycle
    def _advance_world(self) -> None:
        self.driver_link.wait_for_cycle(self.config.control_dt)
        self._read_back()
        self.data.time += self.config.control_dt

    def _read_back(self) -> None:
        """Mirror the measured robot (and perceived objects) into the local MjData.

        Only validated readings are written; after a bad one the mirror keeps the last good.
        """
        data, link = self.data, self.driver_link
        for cmd in self._commanded.values():
            reading = link.read_joints(cmd.name, cmd.dof)
            if reading is None:
                continue
            data.qpos[cmd.qpos_indices], data.qvel[cmd.qvel_indices] = reading
            link.check_fresh(cmd.name, reading[0], cmd.target_q)
        for name, arm in self.arms.items():
            gripper = getattr(arm, "gripper", None)
            if gripper is not None and hasattr(gripper, "set_kinematic_position"):
                gripper_reading = link.read_gripper(name)
                if gripper_reading is not None:
                    gripper.set_kinematic_position(float(gripper_reading.position))
        poses = link.read_object_poses()
        if poses is not None:
            for obj, pose in poses.items():
                adr = free_qpos_adr(self.model, obj)
                if adr is not None:
                    write_free_joint_pose(data, adr, pose)
        elif self.grasp_manager is not None:
            mujoco.mj_kinematics(self.model, data)
            self.grasp_manager.update_attached_poses(data)
        mujoco.mj_forward(self.model, data)

    def arm(self, name: str) -> Any:
        """Per-arm controller whose gripper actions go through the driver."""
        if not isinstance(name, str) or name not in self.arms:
            raise ValueError(f"unknown arm {name!r}; arms: {sorted(self.arms)}")
        handle = self._arm_handles.get(name)
        if handle is None:
            handle = HardwareArmController(self, name)
            self._arm_handles[name] = handle
        return handle

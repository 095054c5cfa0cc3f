"""Per-arm gripper actions inside a SimContext: grasp and release as loop tasks."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from mj_manipulator.core.results import ExecutionResult, ExecutionStatus
from mj_manipulator.execution.ownership import OwnerLevel
from mj_manipulator.execution.tasks import TaskGenerator, TaskRunner

logger = logging.getLogger(__name__)


@dataclass
class GripperActionConfig:
    """Timing of gripper actions (seconds) and the kinematic closing increment."""

    close_timeout: float = 1.5
    open_timeout: float = 1.0
    settle_ticks: int = 8
    still_speed: float = 2e-3
    kinematic_step: float = 0.02
    kinematic_settle_time: float = 1.0


class SimArmController:
    """``ctx.arm(name)``: grasp and release for one arm's gripper, in physics or kinematics."""

    def __init__(self, ctx: TaskRunner, name: str, config: GripperActionConfig | None = None):
        self.ctx = ctx
        self.name = name
        self.config = config or GripperActionConfig()

    @property
    def arm(self) -> Any:
        """The Arm this controller acts for."""
        return self.ctx.arms[self.name]

    @property
    def gripper(self) -> Any:
        """The arm's gripper (raises when the arm has none)."""
        gripper = getattr(self.arm, "gripper", None)
        if gripper is None:
            raise RuntimeError(f"arm {self.name!r} has no gripper")
        return gripper

    # ------------------------------------------------------------------ grasp
    def grasp(self, object_name: str | None = None) -> str | None:
        """Close the gripper; return the name of the object really held, else None.

        With ``object_name`` the grasp succeeds only if that object ends up touching both
        fingers; without it, whatever free body is between both fingers is returned.
        """
        if object_name is not None:
            if not isinstance(object_name, str):
                raise TypeError(f"object_name must be a body name (str), got {object_name!r}")
            bid = mujoco.mj_name2id(self.ctx.model, mujoco.mjtObj.mjOBJ_BODY, object_name)
            if bid < 0:
                raise ValueError(f"object_name: no body named {object_name!r}")
        gen = self._close_task(object_name)
        handle = self.ctx.submit(gen, [self.name], level=OwnerLevel.GRIPPER, label="grasp")
        result = self.ctx.run(handle)
        if not result.success:
            logger.info("grasp on %s did not complete: %s", self.name, result.message)
            return None
        held = self._pick_held(object_name)
        if held is None:
            logger.info("grasp on %s: nothing held between the fingers", self.name)
            return None
        self._register_grasp(held)
        return held

    def _close_task(self, object_name: str | None) -> TaskGenerator:
        """Task that closes the gripper (physics actuator or kinematic finger sweep)."""
        if self.ctx.physics:
            return self._close_physics()
        return self._close_kinematic(object_name)

    def _open_task(self) -> TaskGenerator:
        """Task that opens the gripper."""
        return self._open_physics() if self.ctx.physics else self._open_kinematic()

    def _close_physics(self) -> TaskGenerator:
        gripper, cfg = self.gripper, self.config
        gripper.command(1.0)
        still = 0
        max_ticks = round(cfg.close_timeout / self.ctx.control_dt)
        for k in range(max_ticks):
            yield
            still = still + 1 if (k > 3 and gripper.get_speed() < cfg.still_speed) else 0
            if still >= cfg.settle_ticks:
                break
        return ExecutionResult(ExecutionStatus.SUCCEEDED, "closed")

    def _close_kinematic(self, object_name: str | None) -> TaskGenerator:
        gripper, cfg = self.gripper, self.config
        target = None
        if object_name is not None:
            target = mujoco.mj_name2id(self.ctx.model, mujoco.mjtObj.mjOBJ_BODY, object_name)
        fraction = gripper.get_position()
        while fraction < 1.0:
            fraction = min(1.0, fraction + cfg.kinematic_step)
            gripper.set_kinematic_position(fraction)
            yield
            held = gripper.held_body_ids()
            if (target is None and held) or (target is not None and target in held):
                break
        return ExecutionResult(ExecutionStatus.SUCCEEDED, "closed")

    def _pick_held(self, object_name: str | None) -> str | None:
        gripper = self.gripper
        held = gripper.held_body_ids()
        if not held:
            return None
        model = self.ctx.model
        if object_name is not None:
            bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, object_name)
            return object_name if bid in held else None
        anchor = self.ctx.data.xpos[gripper.attach_body_id]
        best = min(held, key=lambda b: float(np.linalg.norm(self.ctx.data.xpos[b] - anchor)))
        return model.body(best).name

    def _register_grasp(self, object_name: str) -> None:
        verifier = self.ctx.verifiers.get(self.name)
        if verifier is not None:
            verifier.mark_grasped(object_name)
        gm = self.ctx.grasp_manager
        if gm is None:
            return
        gm.mark_grasped(object_name, self.name)
        gm.attach_object(object_name, self.gripper.attach_body)

    # ------------------------------------------------------------------ release
    def release(self, object_name: str | None = None) -> None:
        """Open the gripper and forget what this arm held (or just ``object_name``).

        An ``object_name`` that is no body, or that this arm does not hold, is a ValueError
        (nothing moves).
        """
        if object_name is not None:
            self._check_releasable(object_name)
        if getattr(self.ctx, "is_estopped", False):  # the fingers stay shut: so does the record
            logger.warning("release on %s refused: the E-stop is engaged", self.name)
            return
        verifier = self.ctx.verifiers.get(self.name)
        if verifier is not None:
            verifier.mark_released()
        gm = self.ctx.grasp_manager
        held: list[str] = []
        if gm is not None:
            held = list(gm.get_grasped_by(self.name))
            if object_name is not None:
                held = [o for o in held if o == object_name]
            for obj in held:
                gm.detach_object(obj)
                gm.mark_released(obj)
        gen = self._open_task()
        handle = self.ctx.submit(gen, [self.name], level=OwnerLevel.GRIPPER, label="release")
        self.ctx.run(handle)
        if not self.ctx.physics and held and self.ctx.can_settle_objects:
            self.ctx.settle_objects(self.config.kinematic_settle_time)

    def _check_releasable(self, object_name: object) -> None:
        if not isinstance(object_name, str):
            raise TypeError(f"object_name must be a body name (str), got {object_name!r}")
        if mujoco.mj_name2id(self.ctx.model, mujoco.mjtObj.mjOBJ_BODY, object_name) < 0:
            raise ValueError(f"object_name: no body named {object_name!r}")
        gm = self.ctx.grasp_manager
        if gm is not None:
            held = list(gm.get_grasped_by(self.name))
            if object_name not in held:
                raise ValueError(
                    f"object_name: arm {self.name!r} does not hold {object_name!r} (holds {held})"
                )

    def _open_physics(self) -> TaskGenerator:
        gripper, cfg = self.gripper, self.config
        gripper.command(0.0)
        max_ticks = round(cfg.open_timeout / self.ctx.control_dt)
        still = 0
        for k in range(max_ticks):
            yield
            if gripper.get_position() < 0.02:
                break
            still = still + 1 if (k > 3 and gripper.get_speed() < cfg.still_speed) else 0
            if still >= cfg.settle_ticks:
                break
        return ExecutionResult(ExecutionStatus.SUCCEEDED, "opened")

    def _open_kinematic(self) -> TaskGenerator:
        gripper, cfg = self.gripper, self.config
        fraction = gripper.get_position()
        while fraction > 0.0:
            fraction = max(0.0, fraction - 2 * cfg.kinematic_step)
            gripper.set_kinematic_position(fraction)
            yield
        return ExecutionResult(ExecutionStatus.SUCCEEDED, "opened")

    # ------------------------------------------------------------------ queries
    def holding(self) -> str | None:
        """Name of the object this arm's grasp manager says it holds, if any."""
        gm = self.ctx.grasp_manager
        if gm is None:
            return None
        objs = list(gm.get_grasped_by(self.name))
        return objs[0] if objs else None

    def gripper_position(self) -> float:
        """Closing fraction of the gripper: 0 open, 1 closed."""
        return self.gripper.get_position()

"""Typing protocols: the contracts between the generic layer and robot-specific parts."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from mj_manipulator.trajectory.trajectory import Trajectory


@runtime_checkable
class IKSolver(Protocol):
    """Inverse kinematics for one arm: EE pose (4x4, world frame) to joint configurations."""

    def solve(self, pose: np.ndarray, q_init: np.ndarray | None = None) -> list[np.ndarray]:
        """Every exact solution, ordered by distance to ``q_init`` (or the current state)."""
        ...

    def solve_valid(self, pose: np.ndarray, q_init: np.ndarray | None = None) -> list[np.ndarray]:
        """Solutions inside the joint limits, ordered by distance to ``q_init``."""
        ...


@runtime_checkable
class Gripper(Protocol):
    """A gripper the execution layer can open, close and query."""

    @property
    def hand_type(self) -> str:
        """Registry key of the TSR hand template (e.g. ``"franka"``, ``"robotiq_2f85"``)."""
        ...

    @property
    def actuator_id(self) -> int:
        """MuJoCo id of the gripper's actuator."""
        ...

    @property
    def ctrl_open(self) -> float:
        """Actuator control value for fully open."""
        ...

    @property
    def ctrl_closed(self) -> float:
        """Actuator control value for fully closed."""
        ...

    def get_position(self) -> float:
        """Opening in [0, 1]: 0 fully open, 1 fully closed."""
        ...

    def is_holding(self, object_name: str | None = None) -> bool:
        """True when both fingers touch ``object_name`` (or any object when None)."""
        ...


@runtime_checkable
class ArmController(Protocol):
    """Per-arm handle a context returns from ``ctx.arm(name)``."""

    def grasp(self, object_name: str | None = None) -> str | None:
        """Close the gripper; return the held object's name, or None when nothing is held."""
        ...

    def release(self, object_name: str | None = None) -> None:
        """Open the gripper and forget the held object."""
        ...


@runtime_checkable
class ExecutionContext(Protocol):
    """What task code talks to: simulated (kinematic or physics) or real robot alike."""

    def execute(self, item: Trajectory | Any) -> bool:
        """Run a trajectory or plan result to completion; False when aborted or failed."""
        ...

    def step(self, targets: dict[str, np.ndarray] | None = None) -> None:
        """Advance one control period, commanding joint-position targets per arm name."""
        ...

    def step_cartesian(self, arm_name: str, q: np.ndarray, qd: np.ndarray) -> None:
        """Advance one control period with a position and velocity command for one arm."""
        ...

    def sync(self) -> None:
        """Bring planning state (attached objects, forward kinematics) in line with the robot."""
        ...

    def hold(self) -> None:
        """Hold every arm at its current position (grippers keep their state)."""
        ...

    def arm(self, name: str) -> ArmController:
        """The per-arm controller for ``name``."""
        ...

    @property
    def control_dt(self) -> float:
        """Control period in seconds."""
        ...


@runtime_checkable
class GraspSource(Protocol):
    """Produces grasp and placement TSRs for objects and destinations."""

    def get_grasps(self, object_name: str, hand_type: str) -> list[Any]:
        """Grasp TSRs for an object instance or type name."""
        ...

    def get_placements(self, destination: str, object_name: str) -> list[Any]:
        """Placement TSRs for putting ``object_name`` at ``destination``."""
        ...

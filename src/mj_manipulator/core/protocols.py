"""Typing protocols: the contracts between the generic layer and robot-specific parts."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    import mujoco

    from mj_manipulator.core.config import ArmConfig
    from mj_manipulator.core.results import ExecutionResult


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
class ModelHolder(Protocol):
    """Anything that owns a MuJoCo model and its live data (an ``Environment``)."""

    @property
    def model(self) -> mujoco.MjModel:
        """The compiled model."""
        ...

    @property
    def data(self) -> mujoco.MjData:
        """The live simulation data."""
        ...


@runtime_checkable
class ArmLike(Protocol):
    """What planning and collision checking need from an arm (``mj_manipulator.arm.Arm``).

    The layers below the Arm depend on this protocol, not on the class, so the Arm can
    delegate its planning methods to them without an import cycle.
    """

    env: Any
    config: ArmConfig
    ik_solver: IKSolver | None
    grasp_manager: Any
    joint_ids: np.ndarray
    joint_qpos_indices: np.ndarray
    joint_qvel_indices: np.ndarray
    is_continuous: np.ndarray

    @property
    def name(self) -> str:
        """The arm's name."""
        ...

    @property
    def dof(self) -> int:
        """Number of arm joints."""
        ...

    def get_joint_positions(self) -> np.ndarray:
        """Current joint positions from the live data."""
        ...

    def get_joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) joint position limits."""
        ...

    def validate_configuration(self, q: Any, name: str = "q") -> np.ndarray:
        """``q`` as a finite vector of length ``dof``, or a ValueError naming ``name``."""
        ...

    def forward_kinematics(self, q: Any) -> np.ndarray:
        """EE pose (4x4, world) at ``q``; the live data is untouched."""
        ...

    def get_jacobian(self, q: Any = None) -> np.ndarray:
        """6 x dof EE Jacobian [linear; angular] at ``q``."""
        ...

    def on_environment(self, env: Any) -> ArmLike:
        """The same arm (config, IK solver) bound to another environment, e.g. a fork."""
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
class OwnershipLike(Protocol):
    """Arbitration of arms between controllers (``execution.ownership.OwnershipRegistry``)."""

    def acquire(
        self,
        name: str,
        level: int,
        token: object,
        on_preempt: Callable[[], None] | None = None,
    ) -> bool:
        """Take ``name`` at ``level`` for ``token``; False when a higher or equal owner has it."""
        ...

    def release(self, name: str, token: object) -> None:
        """Give ``name`` back if ``token`` still owns it."""
        ...

    def owner(self, name: str) -> Any:
        """The current ownership record of ``name`` (None when idle)."""
        ...


@runtime_checkable
class ExecutionContext(Protocol):
    """What task code talks to: simulated (kinematic or physics) or real robot alike.

    ``SimContext`` and ``HardwareContext`` implement it; servo primitives, teleop, the
    pick-and-place primitives and the behaviour-tree leaves use nothing else.
    """

    @property
    def arms(self) -> Mapping[str, Any]:
        """The arms this context commands, by name."""
        ...

    @property
    def ownership(self) -> OwnershipLike:
        """Who commands each arm right now."""
        ...

    @property
    def grasp_manager(self) -> Any:
        """The grasp bookkeeping shared with planning (None when the robot has none)."""
        ...

    @property
    def control_dt(self) -> float:
        """Control period in seconds."""
        ...

    @property
    def time(self) -> float:
        """Current (simulated or robot) time in seconds."""
        ...

    @property
    def physics(self) -> bool:
        """True when forces are simulated or real (physics mode or hardware)."""
        ...

    @property
    def is_estopped(self) -> bool:
        """True while the E-stop is engaged: no command moves an arm."""
        ...

    @property
    def background_running(self) -> bool:
        """True while a background loop thread ticks the context independently of callers."""
        ...

    def estop(self, reason: str = "E-stop") -> None:
        """Stop every arm now and refuse motion until ``clear_estop`` (any thread)."""
        ...

    def clear_estop(self) -> None:
        """Release the E-stop."""
        ...

    def execute(
        self, item: Any, *, arm: str | None = None, timeout: float | None = None
    ) -> ExecutionResult:
        """Run a trajectory, a list of them or a planning result (base first).

        A successful planning result's path is retimed by its arm (``arm``, or the one arm
        with the path's dof); a failed one returns ``FAILED`` without moving anything.
        """
        ...

    def step(self, targets: Mapping[str, np.ndarray] | None = None) -> None:
        """Advance one control period, commanding joint-position targets per arm name."""
        ...

    def step_cartesian(self, arm_name: str, q: np.ndarray, qd: np.ndarray) -> None:
        """Advance one control period with a position and velocity command for one arm."""
        ...

    def advance(self, seconds: float) -> None:
        """Let time pass for ``seconds`` while holding the current targets."""
        ...

    def sync(self) -> None:
        """Bring planning state (attached objects, forward kinematics) in line with the robot."""
        ...

    def hold(self) -> None:
        """Hold every arm at its current position (grippers keep their state)."""
        ...

    def arm(self, name: str) -> ArmController:
        """The per-arm controller (grasp, release) for ``name``."""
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

"""The vocabulary of the primitives: their settings, their results, what they need of a robot."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from mj_manipulator.collision.checker import CollisionChecker
    from mj_manipulator.core.protocols import ExecutionContext
    from mj_manipulator.model.arm import Arm
    from mj_manipulator.skills.grasp_sources import CatalogGraspSource
    from mj_manipulator.world.environment import Environment


@dataclass
class PrimitiveConfig:
    """Distances, speeds, sample counts and timeouts of the primitives."""

    pregrasp_distance: float = 0.08
    lift_height: float = 0.12
    retreat_height: float = 0.06
    grasp_samples: int = 32
    grasp_goals: int = 6
    place_samples: int = 32
    place_goals: int = 6
    max_grasp_rounds: int = 3
    max_place_rounds: int = 3
    planning_timeout: float = 4.0
    approach_speed_scale: float = 0.4
    transit_speed_scale: float = 1.0
    settle_time: float = 0.8
    container_margin: float = 0.0
    drop_spacing: float = 0.09


@dataclass
class AttemptRecord:
    """One try of one stage that did not work, and why."""

    primitive: str
    stage: str
    reason: str
    object_name: str | None = None
    arm: str | None = None


@dataclass
class PrimitiveResult:
    """Outcome of a primitive: success, what it acted on, failed attempts and timing."""

    success: bool
    primitive: str
    object_name: str | None = None
    arm: str | None = None
    destination: str | None = None
    reason: str = ""
    attempts: list[AttemptRecord] = field(default_factory=list)
    wall_time: float = 0.0
    sim_time: float = 0.0

    def __bool__(self) -> bool:
        return self.success


class ManipulationRobot(Protocol):
    """What ``pickup``, ``place``, ``go_home`` and the behaviour-tree nodes use of a robot.

    ``RobotBase`` provides it. Every member is read-only here: the primitives never rebind
    them; they hand each finished result back through :meth:`record_result`.
    """

    @property
    def env(self) -> Environment:
        """The environment holding the arms and objects."""
        ...

    @property
    def arms(self) -> Mapping[str, Arm]:
        """The arms by name."""
        ...

    @property
    def config(self) -> PrimitiveConfig:
        """Distances, speeds, sample counts and timeouts of the primitives."""
        ...

    @property
    def rng(self) -> np.random.Generator:
        """The generator every sampled grasp and placement draws from."""
        ...

    @property
    def ctx(self) -> ExecutionContext | None:
        """The execution context every motion goes through (None until one is bound)."""
        ...

    @property
    def grasp_source(self) -> CatalogGraspSource:
        """Grasp and placement TSRs for the robot's objects."""
        ...

    def record_result(self, result: PrimitiveResult) -> None:
        """Keep a finished primitive's result and pass it to the result listeners."""
        ...

    def collision_checker(self, arm_name: str) -> CollisionChecker:
        """Grasp-aware live collision checker of one arm."""
        ...

    def next_seed(self) -> int:
        """A planner seed drawn from the robot's generator."""
        ...

    def home_configuration(self, arm_name: str) -> np.ndarray:
        """Home joint configuration of one arm."""
        ...

    def holding(self, arm: str | None = None) -> str | None:
        """Name of the object held by ``arm`` (or any arm)."""
        ...

    def gripper_has(self, arm_name: str, object_name: str) -> bool:
        """True when the arm's fingers both touch ``object_name``."""
        ...

    def on_surface(
        self, object_name: str, surface: str = "worktop", tol: float = 0.02, *, upright: bool = True
    ) -> bool:
        """True when the object rests on the named surface."""
        ...

    def find_objects(self, target: str | None = None) -> list[str]:
        """Graspable objects matching ``target``, nearest first."""
        ...


def bound_context(robot: ManipulationRobot) -> ExecutionContext:
    """The robot's execution context; RuntimeError when none is bound."""
    ctx = robot.ctx
    if ctx is None:
        raise RuntimeError(
            "robot has no execution context; use `with robot.session() as ctx:` or bind(ctx)"
        )
    return ctx

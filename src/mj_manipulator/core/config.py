"""Configuration dataclasses: arm description, kinematic limits, planning defaults."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mj_manipulator.core.transforms import validate_pose
from mj_manipulator.core.validation import positive_vector, vector


@dataclass
class KinematicLimits:
    """Per-joint velocity (rad/s) and acceleration (rad/s^2) limits, both strictly positive."""

    velocity: np.ndarray
    acceleration: np.ndarray

    def __post_init__(self) -> None:
        self.velocity = positive_vector(self.velocity, "velocity")
        self.acceleration = positive_vector(
            self.acceleration, "acceleration", self.velocity.shape[0]
        )

    @property
    def dof(self) -> int:
        """Number of joints these limits describe."""
        return int(self.velocity.shape[0])

    def scaled(
        self, velocity_scale: float = 1.0, acceleration_scale: float = 1.0
    ) -> KinematicLimits:
        """Return a copy with limits multiplied by the given factors in (0, 1]."""
        for name, s in (
            ("velocity_scale", velocity_scale),
            ("acceleration_scale", acceleration_scale),
        ):
            if not 0.0 < s <= 1.0:
                raise ValueError(f"{name} must be in (0, 1], got {s}")
        return KinematicLimits(
            self.velocity * velocity_scale, self.acceleration * acceleration_scale
        )


@dataclass
class PlanningDefaults:
    """Defaults the Arm's planning methods use when a call does not override them.

    This is the one place these defaults are set: ``CBiRRTConfig`` takes its defaults for
    the same fields from here, and ``CBiRRTConfig.from_planning_defaults`` maps an arm's
    values onto the planner field by field. ``seed`` is used by the arm only (the planner
    gets it per call). Every other planner knob has its default in ``CBiRRTConfig``.
    """

    timeout: float = 5.0
    max_iterations: int = 20000
    step_size: float = 0.5
    goal_bias: float = 0.1
    shortcut_iterations: int = 200
    smoothing: bool = True
    ik_samples: int = 16
    seed: int | None = None

    def __post_init__(self) -> None:
        if self.timeout <= 0:
            raise ValueError(f"timeout must be > 0, got {self.timeout}")
        if self.max_iterations <= 0:
            raise ValueError(f"max_iterations must be > 0, got {self.max_iterations}")
        if self.step_size <= 0:
            raise ValueError(f"step_size must be > 0, got {self.step_size}")
        if not 0.0 <= self.goal_bias <= 1.0:
            raise ValueError(f"goal_bias must be in [0, 1], got {self.goal_bias}")

    @classmethod
    def fast(cls) -> PlanningDefaults:
        """Short timeout and light smoothing, for interactive use."""
        return cls(timeout=1.0, max_iterations=5000, shortcut_iterations=50)

    @classmethod
    def thorough(cls) -> PlanningDefaults:
        """Long timeout and heavy smoothing, for offline or hard problems."""
        return cls(timeout=30.0, max_iterations=200000, shortcut_iterations=1000, ik_samples=64)


@dataclass
class EntityConfig:
    """A controllable entity that is not an arm (linear base, mobile base, ...)."""

    name: str
    joint_names: list[str]
    kinematic_limits: KinematicLimits
    actuator_names: list[str] | None = None
    entity_type: str = "base"

    def __post_init__(self) -> None:
        if not self.name:
            raise ValueError("name must be a non-empty string")
        if not self.joint_names:
            raise ValueError("joint_names must list at least one joint")
        if self.kinematic_limits.dof != len(self.joint_names):
            raise ValueError(
                f"kinematic_limits has {self.kinematic_limits.dof} joints but joint_names has "
                f"{len(self.joint_names)}"
            )


@dataclass
class ArmConfig:
    """Everything the generic Arm needs to know about one robot arm, by MuJoCo names."""

    name: str
    joint_names: list[str]
    kinematic_limits: KinematicLimits
    ee_site: str
    entity_type: str = "arm"
    actuator_names: list[str] | None = None
    tcp_offset: np.ndarray | None = None
    home: np.ndarray | None = None
    planning_defaults: PlanningDefaults = field(default_factory=PlanningDefaults)
    ft_force_sensor: str | None = None
    ft_torque_sensor: str | None = None

    def __post_init__(self) -> None:
        if not self.name:
            raise ValueError("name must be a non-empty string")
        if not self.joint_names:
            raise ValueError("joint_names must list at least one joint")
        if len(set(self.joint_names)) != len(self.joint_names):
            raise ValueError(f"joint_names has duplicates: {self.joint_names}")
        if self.kinematic_limits.dof != len(self.joint_names):
            raise ValueError(
                f"kinematic_limits has {self.kinematic_limits.dof} joints but joint_names has "
                f"{len(self.joint_names)}"
            )
        if self.actuator_names is not None and len(self.actuator_names) != len(self.joint_names):
            raise ValueError(
                f"actuator_names must have one entry per joint ({len(self.joint_names)}), "
                f"got {len(self.actuator_names)}"
            )
        if self.tcp_offset is not None:
            self.tcp_offset = validate_pose(self.tcp_offset, "tcp_offset")
        if self.home is not None:
            self.home = vector(self.home, "home", len(self.joint_names))
        if (self.ft_force_sensor is None) != (self.ft_torque_sensor is None):
            raise ValueError("ft_force_sensor and ft_torque_sensor must be given together")

    @property
    def dof(self) -> int:
        """Number of arm joints."""
        return len(self.joint_names)

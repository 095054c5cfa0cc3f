"""PlanResult: a multi-part plan (a base motion, then arm motions) that contexts execute.

``ctx.execute(plan)`` runs the base trajectory first, then each arm trajectory in order,
and stops at the first part that does not succeed. A plan with ``success=False`` moves
nothing and ends ``FAILED`` with its ``message``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from mj_manipulator.trajectory.trajectory import Trajectory

__all__ = ["PlanResult"]


@dataclass
class PlanResult:
    """A base trajectory (or None) and arm trajectories by arm name, in execution order."""

    base_trajectory: Trajectory | None = None
    arm_trajectories: dict[str, Trajectory] = field(default_factory=dict)
    success: bool = True
    message: str = ""

    def __post_init__(self) -> None:
        if self.base_trajectory is not None and not isinstance(self.base_trajectory, Trajectory):
            raise TypeError(
                f"base_trajectory must be a Trajectory or None, got "
                f"{type(self.base_trajectory).__name__}"
            )
        arms = dict(self.arm_trajectories)
        for name, traj in arms.items():
            if not isinstance(name, str):
                raise TypeError(f"arm_trajectories keys must be arm names (str), got {name!r}")
            if not isinstance(traj, Trajectory):
                raise TypeError(
                    f"arm_trajectories[{name!r}] must be a Trajectory, got {type(traj).__name__}"
                )
            if traj.entity is None:
                arms[name] = replace(traj, entity=name)
            elif traj.entity != name:
                raise ValueError(f"arm_trajectories[{name!r}] is a trajectory of {traj.entity!r}")
        self.arm_trajectories = arms

    @classmethod
    def failure(cls, message: str) -> PlanResult:
        """A failed plan: executing it moves nothing and reports ``message``."""
        return cls(success=False, message=str(message))

    def trajectories(self) -> list[Trajectory]:
        """Every part in execution order: the base first, then the arms."""
        base = [] if self.base_trajectory is None else [self.base_trajectory]
        return base + list(self.arm_trajectories.values())

    @property
    def duration(self) -> float:
        """Total duration (s) of the parts, run one after the other."""
        return float(sum(t.duration for t in self.trajectories()))

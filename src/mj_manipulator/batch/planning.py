"""Batch planning: many problems (configurations, poses, TSR sets) planned in parallel.

Every worker builds the same world once (:class:`PlanWorld`: a robot build function, a
scenario and its layout seed), takes a snapshot collision checker of it
(:meth:`CollisionChecker.snapshot`: the world frozen as built) and its own arm planner,
and plans the problems it is sent. Each problem carries its own seed and planning never
writes to the world, so a problem's path depends only on (world, problem): 1 worker or
many give identical paths. Every returned path is re-checked waypoint by waypoint with
the snapshot checker (``verified``).
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mj_manipulator.batch.task_clock import restart as restart_task_clock
from mj_manipulator.batch.worker import resolve_builder, worker_name
from mj_manipulator.core import validation


@dataclass(frozen=True)
class PlanWorld:
    """The world problems are planned in: ``builder(scenario, seed=seed)`` and one arm."""

    builder: str
    scenario: str | None = None
    seed: int = 0
    arm: str | None = None
    """Arm to plan for (default: the robot's first arm, by name)."""


@dataclass(frozen=True)
class PlanProblem:
    """One planning problem: exactly one of ``goal`` (configuration(s)), ``poses``, ``tsrs``."""

    goal: Any = None
    poses: Any = None
    tsrs: Any = None
    start: Any = None
    """Start configuration (default: the arm's home)."""
    seed: int = 0
    timeout: float = 10.0

    def __post_init__(self) -> None:
        given = [x is not None for x in (self.goal, self.poses, self.tsrs)]
        if sum(given) != 1:
            raise ValueError("give exactly one of goal, poses or tsrs")
        validation.integer(self.seed, "seed", minimum=0)
        validation.positive(self.timeout, "timeout")


@dataclass
class PlanOutcome:
    """A planned problem: status, path (N, dof) or None, and how it went."""

    index: int
    status: str
    path: np.ndarray | None = None
    goal_index: int | None = None
    iterations: int = 0
    planning_time: float = 0.0
    message: str = ""
    verified: bool | None = None
    worker: str | None = None

    @property
    def success(self) -> bool:
        """True when a path came back."""
        return self.path is not None


class _PlanningWorld:
    def __init__(self, world: PlanWorld) -> None:
        scenario: Any = world.scenario
        if scenario is not None:
            from mj_manipulator.scenarios import load_scenario

            scenario = load_scenario(scenario)
        self.robot = resolve_builder(world.builder)(scenario, seed=world.seed)
        self.arm_name = world.arm or sorted(self.robot.arms)[0]
        self.arm = self.robot.arms[self.arm_name]
        self.checker = self.robot.collision_checker(self.arm_name).snapshot()


_local = threading.local()


def _world_for(world: PlanWorld) -> _PlanningWorld:
    cached = getattr(_local, "worlds", None)
    if cached is None or world not in cached:
        cached = {world: _PlanningWorld(world)}  # keep one world per thread
        _local.worlds = cached
    return cached[world]


def plan_problem(task: tuple[int, PlanWorld, PlanProblem]) -> PlanOutcome:
    """Plan one problem in this process's copy of its world (the backends' task function)."""
    from mj_manipulator.planning.arm_planner import planning_context, point_tsrs

    index, world, problem = task
    built = _world_for(world)
    restart_task_clock()  # the timeout covers planning, not the world build
    arm = built.arm
    start = problem.start
    if start is None:
        start = built.robot.home_configuration(built.arm_name)
    kwargs: dict[str, Any] = {}
    if problem.goal is not None:
        kwargs["goal"] = np.asarray(problem.goal, dtype=float)
    elif problem.poses is not None:
        kwargs["goal_tsrs"] = point_tsrs(problem.poses)
    else:
        kwargs["goal_tsrs"] = list(problem.tsrs)
    result = planning_context(arm).plan(
        start=np.asarray(start, dtype=float),
        timeout=problem.timeout,
        seed=problem.seed,
        **kwargs,
    )
    path = None if result.path is None else np.asarray(result.path, dtype=float)
    verified = None
    if path is not None:
        verified = bool(all(built.checker.is_valid(q) for q in path))
    return PlanOutcome(
        index=index,
        status=str(getattr(result.status, "value", result.status)),
        path=path,
        goal_index=result.goal_index,
        iterations=result.iterations,
        planning_time=result.planning_time,
        message=result.message,
        verified=verified,
        worker=worker_name(),
    )


def plan_batch(
    world: PlanWorld, problems: Sequence[PlanProblem], backend: Any
) -> list[PlanOutcome]:
    """Plan every problem on ``backend``; outcomes come back in problem order."""
    tasks = [(i, world, p) for i, p in enumerate(problems)]
    timeout = max((p.timeout for p in problems), default=None)
    out: dict[int, PlanOutcome] = {}
    for result in backend.run(plan_problem, tasks, timeout=timeout):
        if result.ok:
            out[result.index] = result.value
        else:
            out[result.index] = PlanOutcome(
                index=result.index, status=str(result.failure), message=result.message
            )
    return [out[i] for i in range(len(tasks))]

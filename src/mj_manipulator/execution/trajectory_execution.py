"""Trajectory execution: what ``ctx.execute`` accepts, which arm runs it, the task that plays it.

``execute`` takes a ``Trajectory`` (anything with ``positions`` and ``timestamps``), a list of
them, an object holding them (``base_trajectory``, ``trajectory``, ``trajectories``,
``arm_trajectories`` by arm name, as in a
:class:`~mj_manipulator.trajectory.plan_result.PlanResult`; the base runs first and the
parts run in order, stopping at the first that fails; one with ``success=False`` moves
nothing and ends ``FAILED`` with its ``message``), or a planning result (anything with
``success`` and an (N, dof) ``path``, such as
:class:`~mj_manipulator.planning.result.PlanningResult`). A successful planning result is
retimed with its arm's own limits and collision checker (``arm.retime``); a failed one is
reported as ``FAILED`` with the planner's message and nothing moves.

Every trajectory is checked before anything moves (see
:mod:`~mj_manipulator.execution.trajectory_checks`): malformed or over-limit samples raise
ValueError/TypeError; one made for another control period is resampled; one that does not
start at the arm's measured position ends ``FAILED`` when its turn comes, before it moves.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable, Mapping
from typing import Any, Protocol

import mujoco
import numpy as np

from mj_manipulator.core import validation as check
from mj_manipulator.core.results import ExecutionResult, ExecutionStatus
from mj_manipulator.execution.commanded import JointCommands
from mj_manipulator.execution.ownership import OwnerLevel
from mj_manipulator.execution.sim_config import SimContextConfig
from mj_manipulator.execution.tasks import TaskGenerator, TaskHandle
from mj_manipulator.execution.trajectory_checks import (
    CheckedTrajectory,
    JointBounds,
    check_trajectory,
    start_gap,
)
from mj_manipulator.trajectory.retiming import RetimingError

logger = logging.getLogger(__name__)

#: Called as ``listener(name, trajectory)`` just before a trajectory starts on ``name``.
TrajectoryListener = Callable[[str, Any], None]


class TrajectoryHost(Protocol):
    """What trajectory execution needs from its context (``SimContext`` provides it)."""

    arms: dict[str, Any]
    data: mujoco.MjData
    config: SimContextConfig

    @property
    def control_dt(self) -> float:
        """Control period in seconds."""
        ...

    def submit(
        self,
        generator: TaskGenerator,
        names: Iterable[str],
        *,
        level: OwnerLevel = OwnerLevel.TRAJECTORY,
        label: str = "task",
    ) -> TaskHandle:
        """Queue a task commanding ``names``."""
        ...

    def run(self, handle: TaskHandle, timeout: float | None = None) -> ExecutionResult:
        """Wait for a task to finish."""
        ...

    def set_target(self, name: str, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Set the joint target of one arm or entity."""
        ...


def is_trajectory(item: Any) -> bool:
    """True for a ``Trajectory`` or anything shaped like one (``positions``, ``timestamps``)."""
    return hasattr(item, "positions") and hasattr(item, "timestamps")


def is_planning_result(item: Any) -> bool:
    """True for a ``PlanningResult`` or anything shaped like one (``success``, ``path``)."""
    return hasattr(item, "success") and hasattr(item, "path")


def planning_failure_message(result: Any) -> str:
    """The planner's message for a failed result, or its status when the message is empty."""
    message = getattr(result, "message", "")
    if message:
        return str(message)
    status = getattr(result, "status", None)
    return f"planning failed ({getattr(status, 'name', status)})"


def collect(item: Any) -> list[Any]:
    """The trajectories and planning results in ``item``, in execution order.

    Raises TypeError for something that holds neither (a failed result without a path
    gives an empty list).
    """
    if item is None:
        return []
    if is_trajectory(item):
        return [item]
    if isinstance(item, (list, tuple)):
        out = []
        for sub in item:
            out.extend(collect(sub))
        return out
    base = getattr(item, "base_trajectory", None)
    arm = getattr(item, "trajectory", None)
    many = getattr(item, "trajectories", None)
    by_arm = getattr(item, "arm_trajectories", None)
    out = collect(base) + collect(arm)
    if many is not None and not callable(many):
        out += collect(list(many))
    if isinstance(by_arm, Mapping):
        out += collect(list(by_arm.values()))
    if out:
        return out
    if is_planning_result(item):
        return [item]
    if getattr(item, "success", True) is False:
        return []
    if isinstance(by_arm, Mapping) or hasattr(item, "base_trajectory"):
        return []  # an empty plan
    raise TypeError(f"item: cannot execute a {type(item).__name__}; expected a Trajectory")


class TrajectoryExecution:
    """Runs trajectories and planning results on a context, one task per trajectory.

    ``commands`` are the arms and entities the context commands (dof, limits, indices).
    """

    def __init__(self, host: TrajectoryHost, commands: JointCommands) -> None:
        self._host = host
        self._commands = commands
        self._dofs: Mapping[str, int] = commands.dofs()
        self._listeners: list[TrajectoryListener] = []

    def add_listener(self, listener: TrajectoryListener) -> None:
        """Call ``listener(name, trajectory)`` before each trajectory starts (viewers, logs)."""
        if not callable(listener):
            raise TypeError(f"listener must be callable, got {type(listener).__name__}")
        self._listeners.append(listener)

    def remove_listener(self, listener: TrajectoryListener) -> None:
        """Stop calling ``listener``; one that was never added is ignored."""
        if listener in self._listeners:
            self._listeners.remove(listener)

    def _notify(self, name: str, traj: Any) -> None:
        """Tell every listener; one that raises is logged and never stops the motion."""
        for listener in list(self._listeners):
            try:
                listener(name, traj)
            except Exception:
                logger.exception("trajectory listener %r raised", listener)

    def execute(
        self, item: Any, *, arm: str | None = None, timeout: float | None = None
    ) -> ExecutionResult:
        """Run ``item``; ``arm`` names the arm for planning results (default: found by dof)."""
        if arm is not None and (not isinstance(arm, str) or arm not in self._host.arms):
            raise ValueError(f"arm: unknown arm {arm!r}; arms: {sorted(self._host.arms)}")
        timeout = check.optional_positive(timeout, "timeout")
        if not is_trajectory(item) and getattr(item, "success", True) is False:
            # a failed plan moves nothing, whatever parts it holds
            silent = not getattr(item, "message", "") and getattr(item, "status", None) is None
            message = "nothing to execute" if silent else planning_failure_message(item)
            return ExecutionResult(ExecutionStatus.FAILED, message)
        steps = collect(item)
        if not steps:
            return ExecutionResult(ExecutionStatus.FAILED, "nothing to execute")
        for step in steps:
            if not is_trajectory(step) and not step.success:
                return ExecutionResult(ExecutionStatus.FAILED, planning_failure_message(step))
        try:
            trajectories = [s if is_trajectory(s) else self._retime(s, arm) for s in steps]
        except RetimingError as exc:
            return ExecutionResult(ExecutionStatus.FAILED, f"retiming the planned path: {exc}")
        planned = []
        for k, traj in enumerate(trajectories):
            name = self._target(traj)
            what = "item" if len(trajectories) == 1 else f"item trajectory {k}"
            planned.append((name, traj, self._check(name, traj, what)))
        last = ExecutionResult(ExecutionStatus.SUCCEEDED)
        for name, traj, checked in planned:
            self._notify(name, traj)
            handle = self._host.submit(
                self._task(name, checked), [name], label=f"trajectory:{name}"
            )
            last = self._host.run(handle, timeout)
            if not last.success:
                return last
        return last

    def _check(self, name: str, traj: Any, what: str) -> CheckedTrajectory:
        """The samples of ``traj`` for ``name`` at the context's period (raises when bad)."""
        cmd = self._commands[name]
        lower = cmd.lower if cmd.lower is not None else np.full(cmd.dof, -np.inf)
        upper = cmd.upper if cmd.upper is not None else np.full(cmd.dof, np.inf)
        config = self._host.config
        return check_trajectory(
            traj,
            cmd.dof,
            JointBounds(lower, upper, cmd.velocity_limits),
            self._host.control_dt,
            limit_tolerance=config.joint_limit_tolerance,
            velocity_tolerance=config.velocity_tolerance,
            what=what,
        )

    def _retime(self, result: Any, arm: str | None) -> Any:
        """The trajectory of a successful planning result, retimed by the arm that runs it."""
        path = None if result.path is None else np.asarray(result.path, dtype=float)
        if path is None or path.ndim != 2:
            raise ValueError("a successful planning result needs an (N, dof) path")
        name = arm if arm is not None else self._arm_for(path.shape[1])
        if self._dofs[name] != path.shape[1]:
            raise ValueError(f"path has {path.shape[1]} joints, {name!r} has {self._dofs[name]}")
        retime = getattr(self._host.arms[name], "retime", None)
        if retime is None:
            raise TypeError(f"arm {name!r} cannot retime a path; execute a Trajectory instead")
        return retime(path, control_dt=self._host.control_dt, entity=name)

    def _arm_for(self, dof: int) -> str:
        """The only arm, or the only arm with ``dof`` joints."""
        arms = list(self._host.arms)
        if len(arms) == 1:
            return arms[0]
        matches = [n for n in arms if self._dofs[n] == dof]
        if len(matches) == 1:
            return matches[0]
        raise ValueError(
            f"{len(matches)} of the arms {sorted(arms)} have {dof} joints; "
            "pass execute(result, arm=name)"
        )

    def _target(self, traj: Any) -> str:
        """The arm or entity a trajectory commands: its ``entity``, else the only match."""
        name = getattr(traj, "entity", None)
        if isinstance(name, str) and name in self._dofs:
            return name
        if name is None and len(self._host.arms) == 1:
            return next(iter(self._host.arms))
        shape = np.shape(traj.positions)
        if len(shape) != 2:
            raise ValueError(f"item positions must be an (N, dof) array, got shape {shape}")
        dof = shape[1]
        matches = [n for n, d in self._dofs.items() if d == dof]
        if name is None and len(matches) == 1:
            return matches[0]
        raise ValueError(
            f"trajectory entity {name!r} is not one of {sorted(self._dofs)}; "
            "set Trajectory.entity to the arm's name"
        )

    def _task(self, name: str, checked: CheckedTrajectory) -> TaskGenerator:
        """Task that commands one trajectory sample per tick (the last one without velocity).

        It first checks that the trajectory starts at the measured position and fails
        (moving nothing) when it does not.
        """
        positions, velocities = checked.positions, checked.velocities
        cmd = self._commands[name]
        tolerance = self._host.config.start_tolerance
        gap, joint = start_gap(positions[0], self._host.data.qpos[cmd.qpos_indices])
        if gap > tolerance:
            return ExecutionResult(
                ExecutionStatus.FAILED,
                f"the trajectory starts {gap:.4g} away from the measured position of {name!r} "
                f"(joint {joint}; start_tolerance {tolerance}); plan from the current state",
            )
        for k in range(positions.shape[0]):
            if k > 0:
                yield
            last = k == positions.shape[0] - 1
            qd = None if (velocities is None or last) else velocities[k]
            self._host.set_target(name, positions[k], qd)
        return ExecutionResult(ExecutionStatus.SUCCEEDED, f"{len(positions)} samples")

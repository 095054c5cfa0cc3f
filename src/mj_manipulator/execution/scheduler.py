"""The task scheduler: starts tasks under arm ownership, advances them each tick, finishes them.

Every method here runs on the loop (the thread that ticks, or under the tick lock), except
the ``cancel_*`` methods, which only mark handles and are safe from any thread: the loop
finishes a cancelled task at its next tick.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

from mj_manipulator.core.results import CommandRefusedError, ExecutionResult, ExecutionStatus
from mj_manipulator.execution.estop import EStop
from mj_manipulator.execution.ownership import OwnerLevel, OwnershipRegistry
from mj_manipulator.execution.tasks import TaskGenerator, TaskHandle

logger = logging.getLogger(__name__)


@dataclass
class _Task:
    handle: TaskHandle
    names: tuple[str, ...]
    level: OwnerLevel
    generator: TaskGenerator
    ticks: int = 0


class TaskScheduler:
    """The running tasks of one loop and the ownership of the arms they command.

    ``hold(names)`` is called for the arms of a task that ends in any way but success, so
    they stay where they are.
    """

    def __init__(
        self,
        ownership: OwnershipRegistry,
        estop: EStop,
        hold: Callable[[tuple[str, ...]], None],
    ) -> None:
        self.ownership = ownership
        self._estop = estop
        self._hold = hold
        self.tasks: list[_Task] = []

    def start(
        self,
        handle: TaskHandle,
        generator: TaskGenerator,
        names: tuple[str, ...],
        level: OwnerLevel,
    ) -> None:
        """Take ``names`` at ``level`` and run ``generator`` from the next tick, or refuse it."""
        cancelled = handle._cancel_reason
        if cancelled is not None or handle.done:  # given up before it started
            generator.close()
            status, message = cancelled or (ExecutionStatus.ABORTED, "cancelled")
            handle._finish(ExecutionResult(status, message))
            return
        if self._estop.engaged:
            generator.close()
            handle._finish(ExecutionResult(ExecutionStatus.REFUSED, self._estop.refusal()))
            return
        acquired = []
        for n in names:
            ok = self.ownership.acquire(
                n,
                level,
                handle,
                on_preempt=lambda n=n: self.cancel_commanding(
                    n, ExecutionStatus.PREEMPTED, f"{n!r} taken by a higher owner"
                ),
            )
            if not ok:
                for m in acquired:
                    self.ownership.release(m, handle)
                generator.close()
                owner = self.ownership.owner(n)
                handle._finish(
                    ExecutionResult(
                        ExecutionStatus.REFUSED,
                        f"{n!r} is owned at level {owner.level.name if owner else '?'}",
                    )
                )
                return
            acquired.append(n)
        self.tasks.append(_Task(handle, names, level, generator))

    def advance(self) -> None:
        """Advance every task by one step; finish those that returned, failed or were cancelled."""
        for task in list(self.tasks):
            reason = task.handle._cancel_reason
            if reason is not None:
                self._finish(task, ExecutionResult(reason[0], reason[1], task.ticks))
                continue
            try:
                next(task.generator)
                task.ticks += 1
            except StopIteration as stop:
                task.ticks += 1
                value = stop.value
                result = (
                    value
                    if isinstance(value, ExecutionResult)
                    else ExecutionResult(ExecutionStatus.SUCCEEDED, "", task.ticks, value)
                )
                result.ticks = task.ticks
                self._finish(task, result)
            except CommandRefusedError as exc:  # the E-stop was engaged from another thread
                self._finish(task, ExecutionResult(exc.status, str(exc), task.ticks))
            except Exception as exc:
                logger.exception("task %s failed", task.handle.name)
                self._finish(
                    task, ExecutionResult(ExecutionStatus.FAILED, f"{type(exc).__name__}: {exc}")
                )

    def _finish(self, task: _Task, result: ExecutionResult) -> None:
        if task in self.tasks:
            self.tasks.remove(task)
        task.generator.close()
        for name in task.names:
            self.ownership.release(name, task.handle)
        if result.status is not ExecutionStatus.SUCCEEDED:
            self._hold(task.names)
        task.handle._finish(result)

    def finish(self, handle: TaskHandle, result: ExecutionResult) -> None:
        """Finish the task of ``handle`` now with ``result`` (its arms hold), if it runs."""
        for task in list(self.tasks):
            if task.handle is handle:
                self._finish(task, result)
                return
        handle._finish(result)

    def finish_all(self, status: ExecutionStatus, message: str) -> None:
        """Finish every task now with ``status`` (their arms hold)."""
        for task in list(self.tasks):
            self._finish(task, ExecutionResult(status, message, task.ticks))

    def abandon_all(self, result: ExecutionResult) -> None:
        """Resolve every handle with ``result`` and drop the tasks (the context is closing)."""
        for task in list(self.tasks):
            task.handle._finish(result)
        self.tasks.clear()

    def cancel_commanding(self, name: str, status: ExecutionStatus, message: str) -> None:
        """Ask every task that commands ``name`` to stop at the next tick (any thread)."""
        for task in list(self.tasks):
            if name in task.names:
                task.handle.cancel(status, message)

    def cancel_all(self, status: ExecutionStatus, message: str) -> None:
        """Ask every task to stop at the next tick (any thread)."""
        for task in list(self.tasks):
            task.handle.cancel(status, message)

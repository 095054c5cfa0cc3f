"""Tasks: generators the loop advances once per control period, and their handles.

A task sets joint targets and ``yield``s once per period; when it returns, its return value
(an ``ExecutionResult``) finishes the handle. ``TaskRunner`` is what per-arm helpers such as
the gripper actions need from the context that runs them.
"""

from __future__ import annotations

import threading
from collections.abc import Generator, Iterable
from typing import Any, Protocol

import mujoco

from mj_manipulator.core.results import ExecutionResult, ExecutionStatus
from mj_manipulator.execution.ownership import OwnerLevel

TaskGenerator = Generator[None, None, Any]


class TaskHandle:
    """A submitted task: wait for it, cancel it, read its result."""

    def __init__(self, name: str) -> None:
        self.name = name
        self._done = threading.Event()
        self._result: ExecutionResult | None = None
        self._cancel_reason: tuple[ExecutionStatus, str] | None = None

    def cancel(self, status: ExecutionStatus = ExecutionStatus.ABORTED, message: str = "") -> None:
        """Ask the loop to stop this task at its next tick."""
        if self._cancel_reason is None:
            self._cancel_reason = (status, message or f"{self.name} cancelled")

    @property
    def done(self) -> bool:
        """True once the task has finished."""
        return self._done.is_set()

    def wait_done(self, timeout: float | None = None) -> bool:
        """Block until the task finishes or ``timeout`` passes; True when it finished."""
        return self._done.wait(timeout)

    def wait(self, timeout: float | None = None) -> ExecutionResult:
        """Block until the task finishes and return its result."""
        if not self._done.wait(timeout):
            raise TimeoutError(f"task {self.name!r} did not finish within {timeout} s")
        assert self._result is not None
        return self._result

    def _finish(self, result: ExecutionResult) -> None:
        if not self._done.is_set():
            self._result = result
            self._done.set()


class TaskRunner(Protocol):
    """The part of a context that submits and runs tasks (``SimContext`` provides it)."""

    model: mujoco.MjModel
    data: mujoco.MjData
    arms: dict[str, Any]
    verifiers: dict[str, Any]
    grasp_manager: Any

    @property
    def physics(self) -> bool:
        """True in physics mode."""
        ...

    @property
    def control_dt(self) -> float:
        """Control period in seconds."""
        ...

    @property
    def can_settle_objects(self) -> bool:
        """True when released objects can be settled by simulated physics."""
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

    def settle_objects(self, seconds: float) -> None:
        """Let released objects settle under physics."""
        ...

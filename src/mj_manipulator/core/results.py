"""The outcome vocabulary of execution, shared by every execution context."""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any


class ExecutionStatus(enum.Enum):
    """How a task ended."""

    SUCCEEDED = "succeeded"
    ABORTED = "aborted"
    PREEMPTED = "preempted"
    ESTOPPED = "estopped"
    FAILED = "failed"
    REFUSED = "refused"
    FAULT = "fault"


@dataclass
class ExecutionResult:
    """Outcome of running a trajectory, plan or gripper action."""

    status: ExecutionStatus
    message: str = ""
    ticks: int = 0
    value: Any = None

    @property
    def success(self) -> bool:
        """True when the task ran to completion."""
        return self.status is ExecutionStatus.SUCCEEDED

    def __bool__(self) -> bool:
        return self.success


class CommandRefusedError(RuntimeError):
    """A motion command was refused because the E-stop is engaged or a fault is latched.

    Direct commands (``set_target``, ``step`` with targets, ``step_cartesian``) raise it;
    task APIs (``execute``, grasp, release) return a ``REFUSED`` result instead. ``status``
    is ``ESTOPPED`` or ``FAULT``.
    """

    def __init__(self, message: str, status: ExecutionStatus = ExecutionStatus.ESTOPPED) -> None:
        super().__init__(message)
        self.status = status

"""Waiting for a submitted task: tick inline or wait on the background loop, with a timeout.

Whoever waits also cleans up: when the waiting caller is interrupted (Ctrl-C, an exception
raised by a tick hook), the task is cancelled and finished before the exception travels on,
so its arm is released and no orphan task resumes later. When the background loop stops
while a caller waits on it, the caller goes on ticking inline.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from mj_manipulator.core import validation as check
from mj_manipulator.core.results import ExecutionResult, ExecutionStatus
from mj_manipulator.execution.loop_thread import LoopThread
from mj_manipulator.execution.scheduler import TaskScheduler
from mj_manipulator.execution.sim_config import SimContextConfig
from mj_manipulator.execution.tasks import TaskHandle

#: Seconds between checks of a task's state while the background loop runs it.
_POLL = 0.02


def wait_for_task(
    handle: TaskHandle,
    *,
    loop: LoopThread,
    scheduler: TaskScheduler,
    tick: Callable[[], None],
    config: SimContextConfig,
    timeout: float | None = None,
) -> ExecutionResult:
    """Run ``handle`` to its end; after ``timeout`` seconds it is cancelled as ``ABORTED``."""
    timeout = check.optional_positive(timeout, "timeout")
    deadline = None if timeout is None else time.perf_counter() + timeout
    next_time = time.perf_counter()
    try:
        while not handle.done:
            if loop.is_remote():
                handle.wait_done(_POLL)
                next_time = time.perf_counter()
            else:
                tick()
                if config.realtime:
                    next_time += config.control_dt
                    delay = next_time - time.perf_counter()
                    if delay > 0:
                        time.sleep(delay)
            if deadline is not None and time.perf_counter() > deadline:
                handle.cancel(ExecutionStatus.ABORTED, f"timed out after {timeout} s")
                deadline = None
    except BaseException as exc:
        abandon(handle, loop, scheduler, f"interrupted by {type(exc).__name__}")
        raise
    return handle.wait(0)


def abandon(handle: TaskHandle, loop: LoopThread, scheduler: TaskScheduler, message: str) -> None:
    """Cancel ``handle``; finish it now (its arms hold, ownership released) unless the
    background loop runs it, which then does so at its next tick."""
    handle.cancel(ExecutionStatus.ABORTED, message)
    if not loop.is_remote() and loop.tick_lock.acquire(timeout=1.0):
        try:
            scheduler.finish(handle, ExecutionResult(ExecutionStatus.ABORTED, message))
        finally:
            loop.tick_lock.release()

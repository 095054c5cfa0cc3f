"""Where batch work runs: the interface every backend offers, plus this process and any Executor.

A backend runs a picklable function over a list of items and yields a :class:`TaskResult`
for each item as it finishes (in finishing order). A task that took its worker down
(``crashed``) or outlived its time (``timeout``) comes back as a failed TaskResult; it
never stops the batch. See :mod:`.process_pool` and :mod:`.ray_backend` for the
backends that run on many processes and machines.
"""

from __future__ import annotations

import concurrent.futures as cf
import logging
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from mj_manipulator.batch.spec import STATUS_CRASHED, STATUS_ERROR

logger = logging.getLogger(__name__)


@dataclass
class TaskResult:
    """One finished task: its item's index and either the function's value or a failure."""

    index: int
    value: Any = None
    failure: str | None = None
    """None when the function returned; else ``crashed``, ``timeout`` or ``error``."""
    message: str = ""
    worker: str | None = None

    @property
    def ok(self) -> bool:
        """True when the function returned a value."""
        return self.failure is None


@runtime_checkable
class Backend(Protocol):
    """Runs ``fn(item)`` for every item, in parallel where it can."""

    workers: int

    def run(
        self, fn: Callable[[Any], Any], items: Sequence[Any], *, timeout: float | None = None
    ) -> Iterator[TaskResult]:
        """Yield a TaskResult per item as each finishes; ``timeout`` bounds one task (s)."""
        ...

    def close(self) -> None:
        """Release the backend's processes or connections."""
        ...


class SerialBackend:
    """Runs every task in this process, one after another (a plain loop; the baseline)."""

    workers = 1

    def run(
        self, fn: Callable[[Any], Any], items: Sequence[Any], *, timeout: float | None = None
    ) -> Iterator[TaskResult]:
        """Call ``fn`` on each item in turn (the timeout is the function's own business)."""
        for i, item in enumerate(items):
            try:
                yield TaskResult(i, value=fn(item))
            except Exception as exc:
                yield TaskResult(i, failure=STATUS_ERROR, message=f"{type(exc).__name__}: {exc}")

    def close(self) -> None:
        """Nothing to release."""


class ExecutorBackend:
    """Any ``concurrent.futures.Executor`` (or an object with the same ``submit``) as a backend.

    Tasks are submitted up front and reported as they complete. An executor that breaks
    (``BrokenExecutor``) fails its unfinished tasks as ``crashed``; recovering from that
    is what :class:`~mj_manipulator.batch.process_pool.ProcessPoolBackend` adds. The
    executor is shut down by :meth:`close` only when ``own=True``.
    """

    def __init__(self, executor: Any, *, workers: int | None = None, own: bool = False) -> None:
        if not callable(getattr(executor, "submit", None)):
            raise TypeError(f"executor must have a submit() method, got {type(executor).__name__}")
        self.executor = executor
        self.workers = int(workers or getattr(executor, "_max_workers", 1) or 1)
        self.own = own

    def run(
        self, fn: Callable[[Any], Any], items: Sequence[Any], *, timeout: float | None = None
    ) -> Iterator[TaskResult]:
        """Submit every item; yield results as futures complete."""
        futures = {self.executor.submit(fn, item): i for i, item in enumerate(items)}
        try:
            for future in cf.as_completed(futures):
                yield _result_of(futures[future], future)
        finally:
            for future in futures:
                future.cancel()

    def close(self) -> None:
        """Shut the executor down when this backend owns it."""
        if self.own:
            self.executor.shutdown(wait=True, cancel_futures=True)


def _result_of(index: int, future: cf.Future) -> TaskResult:
    try:
        return TaskResult(index, value=future.result())
    except cf.BrokenExecutor as exc:
        return TaskResult(index, failure=STATUS_CRASHED, message=f"worker pool broke: {exc}")
    except cf.CancelledError:
        return TaskResult(index, failure=STATUS_ERROR, message="cancelled")
    except Exception as exc:
        return TaskResult(index, failure=STATUS_ERROR, message=f"{type(exc).__name__}: {exc}")

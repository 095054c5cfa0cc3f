"""The one-machine backend: a spawn ``ProcessPoolExecutor`` that survives dead and hung workers.

``concurrent.futures.ProcessPoolExecutor`` marks itself broken when any worker dies
(segfault, ``os._exit``, the OOM killer) and fails every task in flight. This backend
then works out which task killed its worker, reports that one as ``crashed``, recreates
the pool and resubmits the others. To know which task ran where, each task writes a
marker file (its worker's pid and start time) while it runs; the dead worker's exit code
tells the culprit (the pool terminates the innocent ones with SIGTERM). A task whose
culprit cannot be told apart is retried; after ``max_strikes`` breaks it is reported
``crashed`` too, so a batch always ends.

Hung tasks: the worker enforces the timeout itself (see
:func:`mj_manipulator.batch.worker.time_limit`); should that fail (a hang inside C code
that never returns to Python), the parent kills the worker ``grace`` seconds after the
timeout and reports the task as ``timeout``. The timeout counts from the task's start,
or from its :func:`~mj_manipulator.batch.task_clock.restart` (after a robot build).

Workers use the ``spawn`` start method (MuJoCo and threads do not fork safely) and
ignore SIGINT: Ctrl-C is the parent's to handle, which stops the pool and keeps what
finished.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import logging
import multiprocessing
import os
import shutil
import signal
import tempfile
import time
from collections import Counter, deque
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from mj_manipulator.batch.backends import TaskResult
from mj_manipulator.batch.spec import STATUS_CRASHED, STATUS_ERROR, STATUS_TIMEOUT
from mj_manipulator.batch.task_clock import bind as bind_task_marker
from mj_manipulator.core import validation

logger = logging.getLogger(__name__)

_POLL = 0.2
#: Thread-pool sizes pinned to one per worker process (unless already set), as Ray does:
#: one process per core, so BLAS/OpenMP threads would only oversubscribe the cores.
SINGLE_THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def _init_worker(log_level: int) -> None:
    """Pool worker start-up: leave Ctrl-C to the parent; quiet logging."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    logging.basicConfig(level=log_level, format="%(levelname)s %(name)s: %(message)s")


def _tracked_call(fn: Callable[[Any], Any], item: Any, index: int, marker_dir: str) -> Any:
    """Run ``fn(item)`` with a marker file naming this process while it runs."""
    marker = Path(marker_dir) / str(index)
    bind_task_marker(marker)
    try:
        return fn(item)
    finally:
        bind_task_marker(None)
        marker.unlink(missing_ok=True)


def _read_marker(marker_dir: str, index: int) -> tuple[int, float] | None:
    try:
        pid_text, start_text = (Path(marker_dir) / str(index)).read_text().split()
        return int(pid_text), float(start_text)
    except (OSError, ValueError):
        return None


def describe_exit(code: int | None) -> str:
    """``exit code 3`` or ``killed by SIGSEGV`` for a process exit code."""
    if code is None:
        return "exit code unknown"
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


class ProcessPoolBackend:
    """``workers`` spawn processes on this machine, recovering from crashed and hung tasks.

    With ``single_thread`` (default) the workers' BLAS/OpenMP pools get one thread each
    (``OMP_NUM_THREADS`` etc. are set to 1 in this process's environment, where not set,
    before the workers are spawned).
    """

    def __init__(
        self,
        workers: int,
        *,
        grace: float = 30.0,
        max_strikes: int = 3,
        log_level: int = logging.WARNING,
        single_thread: bool = True,
    ) -> None:
        self.workers = validation.integer(workers, "workers", minimum=1)
        self.grace = validation.non_negative(grace, "grace")
        self.max_strikes = validation.integer(max_strikes, "max_strikes", minimum=1)
        self.log_level = log_level
        self.single_thread = single_thread
        self.pools_created = 0
        self._pool: cf.ProcessPoolExecutor | None = None
        self._procs: dict[int, Any] = {}

    # ------------------------------------------------------------------ pool
    def _new_pool(self) -> cf.ProcessPoolExecutor:
        self.pools_created += 1
        self._procs = {}
        if self.single_thread:
            # Spawned workers inherit this process's environment, read before numpy loads.
            for name in SINGLE_THREAD_ENV:
                os.environ.setdefault(name, "1")
        return cf.ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_init_worker,
            initargs=(self.log_level,),
        )

    def _pool_now(self) -> cf.ProcessPoolExecutor:
        if self._pool is None:
            self._pool = self._new_pool()
        return self._pool

    def _note_processes(self) -> None:
        """Keep the pool's Process objects, to read their exit codes after a break."""
        processes = getattr(self._pool, "_processes", None) or {}
        self._procs.update(dict(processes))

    def _exit_code(self, pid: int) -> int | None:
        proc = self._procs.get(pid)
        if proc is None:
            return None
        proc.join(timeout=2.0)
        return proc.exitcode

    def _discard_pool(self) -> None:
        pool, self._pool = self._pool, None
        if pool is None:
            return
        self._note_processes()
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in self._procs.values():
            if proc.is_alive():
                proc.terminate()
        for proc in self._procs.values():
            proc.join(timeout=5.0)
            if proc.is_alive():
                proc.kill()
                proc.join(timeout=5.0)

    def close(self) -> None:
        """Stop every worker process."""
        self._discard_pool()

    # ------------------------------------------------------------------ running
    def run(
        self, fn: Callable[[Any], Any], items: Sequence[Any], *, timeout: float | None = None
    ) -> Iterator[TaskResult]:
        """Yield a TaskResult per item as each finishes (crashed/hung ones as failures)."""
        items = list(items)
        pending = deque(range(len(items)))
        strikes: Counter[int] = Counter()
        marker_dir = tempfile.mkdtemp(prefix="mj-batch-")
        inflight: dict[cf.Future, int] = {}
        killed: dict[int, str] = {}
        try:
            while pending or inflight:
                pool = self._pool_now()
                while pending and len(inflight) < self.workers:
                    i = pending.popleft()
                    inflight[pool.submit(_tracked_call, fn, items[i], i, marker_dir)] = i
                done, _ = cf.wait(inflight, timeout=_POLL, return_when=cf.FIRST_COMPLETED)
                self._note_processes()
                broken = []
                for future in done:
                    i = inflight.pop(future)
                    result = _finished(i, future)
                    if result is None:
                        broken.append(i)
                    else:
                        yield result
                if broken:
                    cf.wait(inflight)  # the rest of the broken pool's futures fail too
                    for future, i in list(inflight.items()):
                        result = _finished(i, future)
                        if result is None:
                            broken.append(i)
                        else:
                            yield result
                    inflight.clear()
                    yield from self._recover(broken, marker_dir, killed, strikes, pending)
                elif timeout is not None:
                    self._kill_overdue(inflight, marker_dir, timeout, killed)
        finally:
            if inflight or pending:
                self._discard_pool()  # interrupted (Ctrl-C) or abandoned: stop the workers
            shutil.rmtree(marker_dir, ignore_errors=True)

    def _kill_overdue(
        self, inflight: dict, marker_dir: str, timeout: float, killed: dict[int, str]
    ) -> None:
        """Kill the worker of every task running longer than ``timeout + grace``."""
        now = time.time()
        for i in inflight.values():
            marker = _read_marker(marker_dir, i)
            if marker is None or i in killed:
                continue
            pid, started = marker
            if now - started > timeout + self.grace:
                logger.warning("task %d hung past its %g s timeout; killing %d", i, timeout, pid)
                killed[i] = f"hung past its {timeout:g} s timeout; worker killed"
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)

    def _recover(
        self,
        broken: list[int],
        marker_dir: str,
        killed: dict[int, str],
        strikes: Counter[int],
        pending: deque,
    ) -> Iterator[TaskResult]:
        """After a pool break: report the culprits, resubmit the others, start a new pool."""
        verdicts: dict[int, tuple[str, str, str | None]] = {}
        suspects = []
        for i in broken:
            marker = _read_marker(marker_dir, i)
            (Path(marker_dir) / str(i)).unlink(missing_ok=True)
            where = None if marker is None else f"pid {marker[0]}"
            if i in killed:
                verdicts[i] = (STATUS_TIMEOUT, killed.pop(i), where)
                continue
            code = None if marker is None else self._exit_code(marker[0])
            if code is not None and code != -signal.SIGTERM:
                verdicts[i] = (STATUS_CRASHED, f"worker died ({describe_exit(code)})", where)
            else:
                suspects.append(i)
        self._discard_pool()
        for i, (status, message, where) in verdicts.items():
            yield TaskResult(i, failure=status, message=message, worker=where)
        for i in suspects:
            if not verdicts:  # no culprit found: every task in flight is suspect
                strikes[i] += 1
            if strikes[i] >= self.max_strikes:
                message = f"worker pool broke {strikes[i]} times while this task ran"
                yield TaskResult(i, failure=STATUS_CRASHED, message=message)
            else:
                pending.appendleft(i)
        logger.warning(
            "worker pool broke (%d tasks in flight, %d culprits); recreated it",
            len(broken),
            len(verdicts),
        )


def _finished(index: int, future: cf.Future) -> TaskResult | None:
    """The TaskResult of a completed future, or None when its pool broke under it."""
    try:
        return TaskResult(index, value=future.result())
    except cf.process.BrokenProcessPool:
        return None
    except cf.CancelledError:
        return TaskResult(index, failure=STATUS_ERROR, message="cancelled")
    except Exception as exc:
        return TaskResult(index, failure=STATUS_ERROR, message=f"{type(exc).__name__}: {exc}")

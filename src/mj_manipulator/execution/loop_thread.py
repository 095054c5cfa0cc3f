"""Thread hand-off for the event loop: the background loop thread, work sent to it, pausing it.

One thread at a time owns the simulation. Without a background loop that is whichever thread
calls ``tick``; with one, it is the loop thread, and other threads either queue work for it
(:meth:`LoopThread.post`, :meth:`LoopThread.call`) or pause it and take over
(:meth:`LoopThread.paused`). The tick lock serialises every tick and every direct call.

Pausing is a handshake under one condition variable: a pauser counts itself in and waits
until the loop thread reports itself parked; the loop thread stays parked while any pause
is requested. Both sides re-check the shared state under the condition after every wake-up,
so back-to-back pauses from any number of threads can never miss each other. An exception
in a tick is logged and reported to ``on_error``; the loop keeps running.
"""

from __future__ import annotations

import contextlib
import logging
import queue
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

logger = logging.getLogger(__name__)

#: Seconds between checks that the loop is still alive while waiting for it.
_POLL = 0.05


class _Call:
    """A function queued for the loop, run at most once (by the loop or, if it stopped, inline)."""

    def __init__(self, fn: Callable[[], Any]) -> None:
        self.fn = fn
        self.done = threading.Event()
        self.value: Any = None
        self.error: BaseException | None = None
        self._claim = threading.Lock()

    def __call__(self) -> None:
        if not self._claim.acquire(blocking=False):
            return  # already run (or being run) by the other side
        try:
            self.value = self.fn()
        except BaseException as exc:  # handed to the waiting caller
            self.error = exc
        finally:
            self.done.set()


class LoopThread:
    """The optional background thread that ticks the loop, and the hand-off of work to it."""

    def __init__(self) -> None:
        self.tick_lock = threading.RLock()
        self._submissions: queue.SimpleQueue[Callable[[], None]] = queue.SimpleQueue()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._cond = threading.Condition()
        self._pause_requests = 0
        self._parked = False
        self._pause_lock = threading.Lock()
        self._owner: int | None = None
        #: True while a tick runs (set by the context that ticks).
        self.ticking = False
        #: Called (on the loop thread) with an exception a tick raised.
        self.on_error: Callable[[Exception], None] | None = None
        self.errors = 0

    @property
    def running(self) -> bool:
        """True while the background thread is ticking the simulation."""
        return self._thread is not None and self._thread.is_alive()

    def on_loop_thread(self) -> bool:
        """True when the calling thread currently owns the loop."""
        return self._owner == threading.get_ident()

    def is_remote(self) -> bool:
        """True when a background loop runs and the caller is not the thread that owns it."""
        return self.running and not self.on_loop_thread()

    def post(self, fn: Callable[[], None]) -> None:
        """Run ``fn`` on the loop: queued for the next tick from another thread, else now."""
        if self.is_remote():
            self._submissions.put(fn)
        else:
            with self.tick_lock:
                fn()

    def call(self, fn: Callable[[], Any]) -> Any:
        """Run ``fn`` on the loop thread and return its value (now, if we are it or none runs).

        If the background loop stops before it ran ``fn``, the caller runs it itself.
        """
        if not self.is_remote():
            with self.tick_lock:
                return fn()
        job = _Call(fn)
        self._submissions.put(job)
        while not job.done.wait(_POLL):
            if not self.is_remote():
                with self.tick_lock:
                    job()
        if job.error is not None:
            raise job.error
        return job.value

    def drain(self) -> None:
        """Run every function queued from other threads (called at the start of each tick)."""
        while True:
            try:
                fn = self._submissions.get_nowait()
            except queue.Empty:
                return
            fn()

    # ------------------------------------------------------------------ the thread
    def start(
        self, tick: Callable[[], None], period: Callable[[], float], realtime: bool = True
    ) -> None:
        """Start a thread that calls ``tick`` in a loop, paced to ``period()`` if ``realtime``."""
        if self.running:
            return
        self._stop.clear()
        self._thread = threading.Thread(
            target=self._run, args=(tick, period, realtime), name="mj-sim-loop", daemon=True
        )
        self._thread.start()

    def _run(self, tick: Callable[[], None], period: Callable[[], float], realtime: bool) -> None:
        self._owner = threading.get_ident()
        next_time = time.perf_counter()
        try:
            while not self._stop.is_set():
                if self._park_while_paused():
                    next_time = time.perf_counter()
                    continue
                try:
                    tick()
                except Exception as exc:
                    self._report(exc)
                    time.sleep(period())  # do not spin on a tick that keeps failing
                if realtime:
                    next_time += period()
                    delay = next_time - time.perf_counter()
                    if delay > 0:
                        time.sleep(delay)
                    else:
                        next_time = time.perf_counter()
        finally:
            self._owner = None
            with self._cond:
                self._parked = False
                self._cond.notify_all()

    def _report(self, exc: Exception) -> None:
        self.errors += 1
        logger.exception("the loop's tick raised; the loop keeps running")
        if self.on_error is not None:
            try:
                self.on_error(exc)
            except Exception:
                logger.exception("the loop's error handler raised")

    def _park_while_paused(self) -> bool:
        """Park while a pause is requested; True when the loop was parked."""
        with self._cond:
            if self._pause_requests == 0:
                return False
            self._parked = True
            self._cond.notify_all()
            while self._pause_requests > 0 and not self._stop.is_set():
                self._cond.wait()
            self._parked = False
            return True

    @contextlib.contextmanager
    def paused(self) -> Iterator[None]:
        """Run a block on the calling thread as if it owned the loop (background thread paused)."""
        if not self.is_remote():
            yield
            return
        with self._pause_lock:
            with self._cond:
                self._pause_requests += 1
                self._cond.notify_all()
                try:
                    while not self._parked and self.running:
                        self._cond.wait(_POLL)
                except BaseException:
                    self._pause_requests -= 1
                    self._cond.notify_all()
                    raise
            owner = self._owner
            self._owner = threading.get_ident()
            try:
                yield
            finally:
                self._owner = owner if self.running else None
                with self._cond:
                    self._pause_requests -= 1
                    self._cond.notify_all()

    def stop(self) -> None:
        """Stop the background thread, if any, and run what was still queued for it."""
        if self._thread is None:
            return
        self._stop.set()
        with self._cond:
            self._cond.notify_all()
        self._thread.join(timeout=5.0)
        if self._thread.is_alive():
            logger.error("the background loop did not stop within 5 s (a tick is blocked)")
        self._thread = None
        if self.tick_lock.acquire(timeout=1.0):
            try:
                self.drain()
            finally:
                self.tick_lock.release()

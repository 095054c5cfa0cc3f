"""Thread hand-off for the event loop: the background loop thread, work sent to it, pausing it.

One thread at a time owns the simulation. Without a background loop that is whichever thread
calls ``tick``; with one, it is the loop thread, and other threads either queue work for it
(:meth:`LoopThread.post`, :meth:`LoopThread.call`) or pause it and take over
(:meth:`LoopThread.paused`). The tick lock serialises every tick and every direct call.
"""

from __future__ import annotations

import contextlib
import queue
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any


class LoopThread:
    """The optional background thread that ticks the loop, and the hand-off of work to it."""

    def __init__(self) -> None:
        self.tick_lock = threading.RLock()
        self._submissions: queue.SimpleQueue[Callable[[], None]] = queue.SimpleQueue()
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._pause_request = threading.Event()
        self._pause_granted = threading.Event()
        self._pause_lock = threading.Lock()
        self._owner: int | None = None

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
        """Run ``fn`` on the loop thread and return its value (now, if we are it or none runs)."""
        if not self.is_remote():
            with self.tick_lock:
                return fn()
        box: dict[str, Any] = {}
        done = threading.Event()

        def _run() -> None:
            try:
                box["value"] = fn()
            except BaseException as exc:
                box["error"] = exc
            finally:
                done.set()

        self._submissions.put(_run)
        done.wait()
        if "error" in box:
            raise box["error"]
        return box.get("value")

    def drain(self) -> None:
        """Run every function queued from other threads (called at the start of each tick)."""
        while True:
            try:
                fn = self._submissions.get_nowait()
            except queue.Empty:
                return
            fn()

    def start(
        self, tick: Callable[[], None], period: Callable[[], float], realtime: bool = True
    ) -> None:
        """Start a thread that calls ``tick`` in a loop, paced to ``period()`` if ``realtime``."""
        if self.running:
            return
        self._stop.clear()

        def _run() -> None:
            self._owner = threading.get_ident()
            next_time = time.perf_counter()
            while not self._stop.is_set():
                if self._pause_request.is_set():
                    self._pause_granted.set()
                    while self._pause_request.is_set() and not self._stop.is_set():
                        time.sleep(0.0005)
                    next_time = time.perf_counter()
                    continue
                tick()
                if realtime:
                    next_time += period()
                    delay = next_time - time.perf_counter()
                    if delay > 0:
                        time.sleep(delay)
                    else:
                        next_time = time.perf_counter()
            self._owner = None

        self._thread = threading.Thread(target=_run, name="mj-sim-loop", daemon=True)
        self._thread.start()

    @contextlib.contextmanager
    def paused(self) -> Iterator[None]:
        """Run a block on the calling thread as if it owned the loop (background thread paused)."""
        if not self.is_remote():
            yield
            return
        with self._pause_lock:
            self._pause_request.set()
            self._pause_granted.wait()
            owner = self._owner
            self._owner = threading.get_ident()
            try:
                yield
            finally:
                self._owner = owner
                self._pause_granted.clear()
                self._pause_request.clear()

    def stop(self) -> None:
        """Stop the background thread, if any."""
        if self._thread is not None:
            self._stop.set()
            self._thread.join(timeout=5.0)
            self._thread = None

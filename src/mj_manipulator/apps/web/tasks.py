"""Task buttons: scenario functions (and any callables) run one at a time on a worker thread.

A click never blocks the browser: :meth:`TaskRunner.run` starts the function on its own
thread and returns at once. The task owns the simulation while it runs (``exclusive``,
``ctx.paused`` in the viewer: the background loop waits, as for a console command, and the
task's motions tick the loop themselves, at wall-clock pace when the context is realtime).
While one runs a second click is refused with a message, and the panel shows which task
runs, for how long, and how the last one ended (its return value, or the exception).
The trajectory each task executes is previewed by :class:`~.trace.TrajectoryPreview`.
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

logger = logging.getLogger(__name__)

#: Characters of a task's return value shown in the panel.
RESULT_CHARS = 240


@dataclass
class TaskRecord:
    """One run of a task: name, timing and outcome."""

    name: str
    started: float
    finished: float | None = None
    result: Any = None
    error: str = ""

    @property
    def running(self) -> bool:
        """True until the function returns or raises."""
        return self.finished is None

    def elapsed(self, now: float | None = None) -> float:
        """Seconds the task ran (so far, while running)."""
        end = self.finished if self.finished is not None else (now or time.perf_counter())
        return end - self.started

    def summary(self) -> str:
        """One line describing the run, e.g. ``sort_one: done in 4.2 s -> True``."""
        if self.running:
            return f"{self.name}: running ({self.elapsed():.1f} s)"
        if self.error:
            return f"{self.name}: failed after {self.elapsed():.1f} s: {self.error}"
        text = repr(self.result)
        if len(text) > RESULT_CHARS:
            text = text[: RESULT_CHARS - 3] + "..."
        return f"{self.name}: done in {self.elapsed():.1f} s -> {text}"


class TaskRunner:
    """Runs at most one task at a time on a worker thread.

    ``busy_reason`` (optional) returns why no task may start now (e.g. teleop is on) or
    None. ``on_change`` is called after a task starts and after it ends. ``exclusive``
    (optional) returns a context manager each task runs inside (e.g. ``ctx.paused``).
    """

    def __init__(
        self,
        *,
        busy_reason: Callable[[], str | None] | None = None,
        on_change: Callable[[], None] | None = None,
        exclusive: Callable[[], contextlib.AbstractContextManager[Any]] | None = None,
    ) -> None:
        self._exclusive = exclusive or contextlib.nullcontext
        self._lock = threading.Lock()
        self._busy_reason = busy_reason
        self._on_change = on_change
        self.current: TaskRecord | None = None
        self.last: TaskRecord | None = None
        self.refusals = 0
        self._thread: threading.Thread | None = None

    @property
    def busy(self) -> bool:
        """True while a task runs."""
        return self.current is not None

    def run(self, name: str, function: Callable[[], Any]) -> str | None:
        """Start ``function`` on a worker thread; returns why it was refused, or None."""
        with self._lock:
            if self.current is not None:
                self.refusals += 1
                return f"{self.current.name!r} is still running; wait for it or press E-STOP"
            reason = self._busy_reason() if self._busy_reason is not None else None
            if reason:
                self.refusals += 1
                return reason
            record = TaskRecord(name, time.perf_counter())
            self.current = record
            self._thread = threading.Thread(
                target=self._work, args=(record, function), name=f"mj-web-task-{name}", daemon=True
            )
        self._changed()
        self._thread.start()
        return None

    def _work(self, record: TaskRecord, function: Callable[[], Any]) -> None:
        try:
            with self._exclusive():
                record.result = function()
        except Exception as exc:
            record.error = f"{type(exc).__name__}: {exc}"
            logger.exception("web task %s raised", record.name)
        finally:
            record.finished = time.perf_counter()
            with self._lock:
                self.current = None
                self.last = record
            logger.info("%s", record.summary())
            self._changed()

    def _changed(self) -> None:
        if self._on_change is not None:
            try:
                self._on_change()
            except Exception:
                logger.exception("task change callback raised")

    def wait(self, timeout: float | None = None) -> TaskRecord | None:
        """Block until the running task ends (or ``timeout``); returns the last record."""
        thread = self._thread
        if thread is not None:
            thread.join(timeout)
        return self.last

    def status(self) -> str:
        """Markdown lines: the running task and the last finished one."""
        lines = []
        current, last = self.current, self.last
        if current is not None:
            lines.append(f"**running** {current.summary()}")
        if last is not None:
            lines.append(f"last: {last.summary()}")
        return "\n\n".join(lines) if lines else "no task run yet"


class TasksPanel:
    """One button per task in a GUI folder; clicks go through a :class:`TaskRunner`."""

    def __init__(self, gui: Any, runner: TaskRunner, tasks: Mapping[str, Callable[[], Any]]):
        self.gui = gui
        self.runner = runner
        self.tasks: dict[str, Callable[[], Any]] = {}
        self.buttons: dict[str, Any] = {}
        self.folder = gui.add_folder("Tasks")
        with self.folder:
            self.status = gui.add_markdown("no task run yet")
        for name, function in tasks.items():
            self.add(name, function)

    def add(self, name: str, function: Callable[[], Any]) -> None:
        """Add a button that runs ``function()`` (a second one with a name replaces it)."""
        if not callable(function):
            raise TypeError(f"task {name!r} must be callable, got {type(function).__name__}")
        self.tasks[name] = function
        if name in self.buttons:
            return
        with self.folder:
            button = self.gui.add_button(name, hint=_first_doc_line(function))
        button.on_click(lambda event, n=name: self.click(n, getattr(event, "client", None)))
        self.buttons[name] = button

    def remove(self, name: str) -> None:
        """Remove the button of ``name`` (an unknown name is ignored)."""
        self.tasks.pop(name, None)
        button = self.buttons.pop(name, None)
        if button is not None:
            button.remove()

    def click(self, name: str, client: Any | None = None) -> str | None:
        """What a click on the button of ``name`` does; returns the refusal, if any."""
        refusal = self.runner.run(name, self.tasks[name])
        if refusal is not None and client is not None:
            client.add_notification(
                f"{name} not started", refusal, color="yellow", auto_close_seconds=5.0
            )
        self.refresh()
        return refusal

    def refresh(self) -> None:
        """Update the status text (any thread)."""
        text = self.runner.status()
        if self.status.content != text:
            self.status.content = text


def _first_doc_line(function: Callable[..., Any]) -> str | None:
    doc = getattr(function, "__doc__", None) or ""
    line = doc.strip().split("\n")[0].strip()
    return line or None

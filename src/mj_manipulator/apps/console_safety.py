"""What keeps the interactive console usable: Ctrl-C E-stops, failures say why, jobs run aside.

* **Ctrl-C during a command** engages the E-stop (every arm holds where it is), prints one
  line instead of a traceback, and returns to a working prompt; ``clear_estop()`` resumes.
* **After every command** that ended in a failed primitive, the console prints why
  (``robot.last_result.reason``), and it says so when the E-stop or a fault is engaged.
* **``bg(fn, *args)``** runs a command in a worker thread so the prompt stays live:
  ``job = bg(sort_all)``, then ``estop()`` at any time; ``job.result()`` waits for it.
"""

from __future__ import annotations

import code
import logging
import threading
from collections.abc import Callable
from typing import Any

logger = logging.getLogger(__name__)

INTERRUPTED = "Interrupted (Ctrl-C): E-stop engaged, every arm holds. clear_estop() to continue."


class ConsoleJob:
    """A console command running in a worker thread (see :func:`background`)."""

    def __init__(self, fn: Callable[..., Any], args: tuple, kwargs: dict) -> None:
        if not callable(fn):
            raise TypeError(f"bg() needs a callable, got {type(fn).__name__}")
        self.name = getattr(fn, "__name__", repr(fn))
        self._value: Any = None
        self._error: BaseException | None = None
        self._thread = threading.Thread(
            target=self._run, args=(fn, args, kwargs), name=f"console-{self.name}", daemon=True
        )
        self._thread.start()

    def _run(self, fn: Callable[..., Any], args: tuple, kwargs: dict) -> None:
        try:
            self._value = fn(*args, **kwargs)
        except BaseException as exc:  # kept for result()
            self._error = exc
            logger.warning("console job %s raised %s: %s", self.name, type(exc).__name__, exc)

    @property
    def done(self) -> bool:
        """True once the command returned or raised."""
        return not self._thread.is_alive()

    def wait(self, timeout: float | None = None) -> bool:
        """Block up to ``timeout`` seconds; True when the command has finished."""
        self._thread.join(timeout)
        return self.done

    def result(self, timeout: float | None = None) -> Any:
        """The command's return value (re-raises its exception); TimeoutError if still running."""
        if not self.wait(timeout):
            raise TimeoutError(f"job {self.name} is still running")
        if self._error is not None:
            raise self._error
        return self._value

    def __repr__(self) -> str:
        if not self.done:
            return f"<job {self.name}: running>"
        if self._error is not None:
            return f"<job {self.name}: raised {type(self._error).__name__}: {self._error}>"
        return f"<job {self.name}: returned {self._value!r}>"


def background(fn: Callable[..., Any], *args: Any, **kwargs: Any) -> ConsoleJob:
    """Run ``fn(*args, **kwargs)`` in a worker thread; the prompt stays live for ``estop()``."""
    return ConsoleJob(fn, args, kwargs)


class CommandReporter:
    """Says after each console command why a primitive failed, and whether motion is stopped."""

    def __init__(self, robot: Any, ctx: Any, out: Callable[[str], None] = print) -> None:
        self.robot = robot
        self.ctx = ctx
        self.out = out
        self._before: Any = None

    def before(self, *_: Any) -> None:
        """Remember the last result before a command runs."""
        self._before = getattr(self.robot, "last_result", None)

    def after(self, *_: Any) -> None:
        """Print the failure reason of a primitive the command ran, and the stop state."""
        result = getattr(self.robot, "last_result", None)
        if result is not None and result is not self._before and not result.success:
            self.out(f"{result.primitive} failed: {result.reason or 'no reason recorded'}")
        fault = getattr(self.ctx, "fault", None)
        if fault is not None:
            self.out(f"FAULT latched: {fault}; fix the robot, then clear_fault()")
        elif getattr(self.ctx, "is_estopped", False):
            self.out("E-stop engaged: motion commands are refused until clear_estop()")


def estop_on_interrupt(ctx: Any, out: Callable[[str], None] = print) -> Callable[..., None]:
    """An IPython custom-exception handler: Ctrl-C during a command E-stops the robot."""

    def handler(shell: Any, etype: Any, value: Any, tb: Any, tb_offset: Any = None) -> None:
        ctx.estop("Ctrl-C at the console")
        out(INTERRUPTED)

    return handler


def install(shell: Any, robot: Any, ctx: Any) -> CommandReporter:
    """Wire Ctrl-C E-stop and failure reporting into an IPython shell."""
    shell.set_custom_exc((KeyboardInterrupt,), estop_on_interrupt(ctx))
    reporter = CommandReporter(robot, ctx)
    shell.events.register("pre_run_cell", reporter.before)
    shell.events.register("post_run_cell", reporter.after)
    return reporter


class SafeConsole(code.InteractiveConsole):
    """The plain-Python fallback console with the same Ctrl-C and reporting behaviour."""

    def __init__(self, namespace: dict[str, Any], robot: Any, ctx: Any) -> None:
        super().__init__(locals=namespace)
        self._ctx = ctx
        self._reporter = CommandReporter(robot, ctx, out=self.write_line)

    def write_line(self, text: str) -> None:
        """Write one line to the console's output."""
        self.write(text + "\n")

    def runcode(self, code_obj: Any) -> None:
        """Run one command; Ctrl-C E-stops instead of printing a traceback."""
        self._reporter.before()
        try:
            exec(code_obj, self.locals)
        except KeyboardInterrupt:
            self._ctx.estop("Ctrl-C at the console")
            self.write_line(INTERRUPTED)
        except SystemExit:
            raise
        except BaseException:
            self.showtraceback()
        self._reporter.after()

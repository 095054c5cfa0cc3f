"""The console stays usable: Ctrl-C E-stops and returns to a live prompt, failures say why,
commands can run in the background while ``estop()`` is typed."""

import signal
import subprocess
import sys
import threading
import time

import pytest

from helpers import default_sigint
from mj_manipulator.apps.console_safety import (
    INTERRUPTED,
    CommandReporter,
    ConsoleJob,
    SafeConsole,
    background,
)

SESSION = """\
print("READY", flush=True)
sort_all()
print("AFTER", ctx.is_estopped, ctx.ownership.owner("franka") is None, flush=True)
print("REFUSED", robot.pickup("can"), flush=True)
clear_estop()
release()
print("HOME", robot.go_home(), flush=True)
job = bg(robot.pickup, "can")
import time; time.sleep(1.5)
estop()
print("JOBDONE", job.wait(120), job.result(), flush=True)
clear_estop()
print("AGAIN", robot.go_home(), flush=True)
exit()
"""


class _Session:
    """A console subprocess fed a script on stdin, its output collected line by line."""

    def __init__(self, argv, script):
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "mj_manipulator", *argv],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            preexec_fn=default_sigint,
        )
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        assert self.proc.stdin is not None
        self.proc.stdin.write(script)
        self.proc.stdin.close()

    def _read(self):
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line)

    def wait_for(self, marker, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if any(marker in line for line in self.lines):
                return True
            if self.proc.poll() is not None:
                break
            time.sleep(0.05)
        return any(marker in line for line in self.lines)

    @property
    def text(self):
        return "".join(self.lines)

    def close(self, timeout):
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            pytest.fail(f"the console hung; output:\n{self.text[-3000:]}")
        finally:
            self._reader.join(2.0)


def test_ctrl_c_during_a_scenario_estops_and_the_prompt_keeps_working():
    argv = ["--scenario", "recycling", "--kinematic", "--seed", "2"]
    session = _Session(argv, SESSION)
    assert session.wait_for("READY", 180), session.text[-3000:]
    time.sleep(3.0)  # sort_all is picking up its first can
    session.proc.send_signal(signal.SIGINT)
    code = session.close(timeout=300)
    out = session.text
    assert code == 0, out[-3000:]
    assert INTERRUPTED in out
    assert "Traceback" not in out and "KeyboardInterrupt" not in out
    assert "AFTER True True" in out  # E-stopped, and nothing left owning the arm
    assert "REFUSED False" in out
    assert "pickup failed: E-stop engaged" in out  # a False says why
    assert "HOME True" in out
    assert "JOBDONE True False" in out  # estop() typed while the job moved stopped it
    assert "AGAIN True" in out


# ---------------------------------------------------------------------------- in-process
class _Robot:
    def __init__(self):
        self.last_result = None


class _Ctx:
    def __init__(self):
        self.is_estopped = False
        self.fault = None
        self.reasons = []

    def estop(self, reason):
        self.is_estopped = True
        self.reasons.append(reason)


def test_the_reporter_prints_why_a_primitive_failed():
    from mj_manipulator.skills.primitive_types import PrimitiveResult

    robot, ctx, said = _Robot(), _Ctx(), []
    reporter = CommandReporter(robot, ctx, out=said.append)
    reporter.before()
    robot.last_result = PrimitiveResult(False, "place", reason="not holding anything")
    reporter.after()
    assert said == ["place failed: not holding anything"]
    reporter.before()
    reporter.after()  # nothing new ran: nothing said
    assert len(said) == 1
    ctx.is_estopped = True
    reporter.before()
    reporter.after()
    assert "E-stop engaged" in said[-1]


def test_background_jobs_report_their_value_or_error():
    release = threading.Event()
    job = background(lambda: release.wait(5) and 42)
    assert not job.done and "running" in repr(job)
    release.set()
    assert job.result(5) == 42 and "returned 42" in repr(job)

    def broken():
        raise RuntimeError("no can")

    failed = ConsoleJob(broken, (), {})
    assert failed.wait(5)
    with pytest.raises(RuntimeError, match="no can"):
        failed.result()
    with pytest.raises(TypeError, match="callable"):
        background(42)


def test_the_plain_console_estops_on_ctrl_c_and_keeps_going():
    robot, ctx = _Robot(), _Ctx()

    def interrupt():
        raise KeyboardInterrupt

    out = []
    console = SafeConsole({"interrupt": interrupt}, robot, ctx)
    console.write = out.append
    console.push("interrupt()")
    console.push("x = 1 + 1")
    assert ctx.reasons == ["Ctrl-C at the console"]
    assert any(INTERRUPTED in line for line in out)
    assert console.locals["x"] == 2

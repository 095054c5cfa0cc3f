"""Task buttons' runner: one task at a time on a worker thread, refusals, errors, timing."""

import contextlib
import threading

from mj_manipulator.apps.web.tasks import TaskRecord, TaskRunner


def test_a_task_runs_on_a_worker_thread_and_reports():
    threads = []
    runner = TaskRunner()
    assert runner.run("t", lambda: threads.append(threading.current_thread()) or 42) is None
    record = runner.wait(5)
    assert record.result == 42 and not record.error and not record.running
    assert threads[0] is not threading.main_thread()
    assert "t: done in" in record.summary() and "-> 42" in runner.status()


def test_a_second_task_is_refused_while_one_runs():
    release = threading.Event()
    changes = []
    runner = TaskRunner(on_change=lambda: changes.append(runner.busy))
    assert runner.run("slow", lambda: release.wait(5)) is None
    refusal = runner.run("other", lambda: None)
    assert refusal is not None and "'slow' is still running" in refusal
    assert runner.refusals == 1 and "running" in runner.status()
    release.set()
    assert runner.wait(5).name == "slow"
    assert changes == [True, False]


def test_busy_reason_refuses_and_errors_are_reported():
    runner = TaskRunner(busy_reason=lambda: "teleop is on; stop it first")
    assert runner.run("t", lambda: 1) == "teleop is on; stop it first"
    runner = TaskRunner()

    def broken():
        raise RuntimeError("no can")

    runner.run("broken", broken)
    record = runner.wait(5)
    assert record.error == "RuntimeError: no can"
    assert "failed after" in record.summary()


def test_tasks_run_inside_the_exclusive_context():
    inside = []

    @contextlib.contextmanager
    def exclusive():
        inside.append("enter")
        yield
        inside.append("exit")

    runner = TaskRunner(exclusive=exclusive)
    runner.run("t", lambda: inside.append("run"))
    runner.wait(5)
    assert inside == ["enter", "run", "exit"]


def test_long_results_are_shortened():
    record = TaskRecord("t", 0.0, 1.0, result="x" * 1000)
    assert len(record.summary()) < 300 and record.summary().endswith("...")

"""LoopThread: race-free pausing under stress, work hand-off, and a loop that survives errors."""

import threading
import time

import numpy as np

from mj_manipulator.execution.loop_thread import LoopThread
from mj_manipulator.execution.sim_context import SimContext


def _run_bounded(target, timeout):
    """Run ``target`` in a daemon thread; True when it finished within ``timeout`` seconds."""
    errors = []

    def wrapped():
        try:
            target()
        except BaseException as exc:  # reported to the test below
            errors.append(exc)

    thread = threading.Thread(target=wrapped, daemon=True)
    thread.start()
    thread.join(timeout)
    assert not errors, errors
    return not thread.is_alive()


def test_thousands_of_back_to_back_pauses_from_several_threads_never_deadlock():
    loop = LoopThread()
    ticks = []
    loop.start(lambda: ticks.append(1), lambda: 0.001, realtime=False)
    inside = []
    overlaps = []

    def pauser():
        for _ in range(1500):
            with loop.paused():
                inside.append(1)
                if len(inside) > 1:
                    overlaps.append(len(inside))
                inside.pop()

    def stress():
        threads = [threading.Thread(target=pauser, daemon=True) for _ in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()

    try:
        assert _run_bounded(stress, timeout=60.0), "paused() deadlocked"
        assert not overlaps  # one pauser at a time owns the loop
        before = len(ticks)
        time.sleep(0.05)
        assert len(ticks) > before  # the loop resumed
    finally:
        loop.stop()


def test_sim_context_paused_twice_in_a_row_with_the_background_loop(franka_can_scene):
    env, arm = franka_can_scene
    with SimContext(env.model, env.data, {"franka": arm}, physics=False) as ctx:
        ctx.start_background(realtime=False)

        def twice_many_times():
            for _ in range(2000):
                with ctx.paused():
                    pass
                with ctx.paused():
                    ctx.tick()

        assert _run_bounded(twice_many_times, timeout=60.0), "ctx.paused() deadlocked"
        t = ctx.time
        time.sleep(0.05)
        assert ctx.time > t
        ctx.stop_background()


def test_a_tick_that_raises_does_not_kill_the_loop():
    loop = LoopThread()
    seen = []
    calls = []

    def tick():
        loop.drain()
        calls.append(1)
        if len(calls) == 3:
            raise RuntimeError("boom")

    loop.on_error = seen.append
    loop.start(tick, lambda: 0.001, realtime=False)
    try:
        deadline = time.perf_counter() + 5.0
        while len(calls) < 10 and time.perf_counter() < deadline:
            time.sleep(0.01)
        assert loop.running and len(calls) >= 10
        assert len(seen) == 1 and str(seen[0]) == "boom"
        assert loop.call(lambda: 42) == 42
    finally:
        loop.stop()


def test_work_queued_for_a_stopping_loop_still_runs():
    loop = LoopThread()
    release = threading.Event()
    loop.start(lambda: release.wait(), lambda: 0.001, realtime=False)
    done = []
    posted = threading.Thread(target=lambda: done.append(loop.call(lambda: "ran")), daemon=True)
    posted.start()
    time.sleep(0.05)
    release.set()
    loop.stop()
    posted.join(5.0)
    assert done == ["ran"]


def test_hold_from_another_thread_while_paused_runs_after_the_pause(franka_can_scene):
    env, arm = franka_can_scene
    with SimContext(env.model, env.data, {"franka": arm}, physics=False) as ctx:
        ctx.start_background(realtime=False)
        q0 = arm.get_joint_positions()
        finished = []
        with ctx.paused():
            worker = threading.Thread(target=lambda: (ctx.hold(), finished.append(1)))
            worker.start()
            ctx.tick()  # an inline tick runs the queued hold
            worker.join(5.0)
            assert finished == [1]
        ctx.stop_background()
        np.testing.assert_allclose(arm.get_joint_positions(), q0)

"""Waiting for a task: interrupts and exceptions leave no orphan task and no owned arm."""

import _thread
import signal
import threading
import time

import numpy as np
import pytest

from mj_manipulator.execution.sim_context import ExecutionStatus, SimContext
from mj_manipulator.trajectory.trajectory import Trajectory


def _line(q0, q1, n):
    dt = 0.008
    s = np.linspace(0.0, 1.0, n)[:, None]
    positions = q0 + s * (q1 - q0)
    velocities = np.gradient(positions, dt, axis=0)
    accelerations = np.gradient(velocities, dt, axis=0)
    return Trajectory(np.arange(n) * dt, positions, velocities, accelerations, entity="franka")


@pytest.fixture
def ctrl_c_raises():
    """Ctrl-C raises KeyboardInterrupt here, even when the suite runs with SIGINT ignored
    (a background job): ``_thread.interrupt_main`` does nothing for an ignored signal."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def _interrupt_main_after(seconds):
    timer = threading.Timer(seconds, _thread.interrupt_main)
    timer.start()
    return timer


@pytest.mark.parametrize("background", [False, True])
def test_ctrl_c_inside_execute_cancels_the_task_and_frees_the_arm(
    franka_can_scene, background, ctrl_c_raises
):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    with SimContext(env.model, env.data, {"franka": arm}, physics=True, realtime=True) as ctx:
        if background:
            ctx.start_background(realtime=True)
        timer = _interrupt_main_after(0.3)
        with pytest.raises(KeyboardInterrupt):
            ctx.execute(_line(q0, q0 + 0.4, n=1000))  # 8 s of wall time
        timer.cancel()
        time.sleep(0.05)
        assert ctx.ownership.owner("franka") is None
        assert not ctx._scheduler.tasks
        ctx.config.realtime = False
        ctx.advance(0.3)
        q_stopped = arm.get_joint_positions()
        ctx.advance(0.5)
        assert np.abs(arm.get_joint_positions() - q_stopped).max() < 1e-3  # no orphan resumes
        assert np.abs(q_stopped - q0).max() < 0.2
        result = ctx.execute(_line(q_stopped, q0, n=100))
        assert result.success, result.message  # not REFUSED by a leftover owner
        ctx.stop_background()


def test_an_exception_in_a_tick_hook_of_an_inline_execute_frees_the_arm(franka_can_scene):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()

    def hook(ctx):
        if ctx.tick_count == 10:
            raise KeyboardInterrupt

    with SimContext(env.model, env.data, {"franka": arm}, physics=False) as ctx:
        ctx.add_tick_hook(hook)
        with pytest.raises(KeyboardInterrupt):
            ctx.execute(_line(q0, q0 + 0.2, n=100))
        ctx.remove_tick_hook(hook)
        assert ctx.ownership.owner("franka") is None
        q_stopped = arm.get_joint_positions()
        ctx.advance(0.2)
        np.testing.assert_array_equal(arm.get_joint_positions(), q_stopped)
        assert ctx.execute(_line(q_stopped, q0, n=100)).success


def test_a_timeout_gives_an_aborted_result_with_or_without_the_background_loop(franka_can_scene):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    with SimContext(env.model, env.data, {"franka": arm}, physics=False, realtime=True) as ctx:
        result = ctx.execute(_line(q0, q0 + 0.2, n=500), timeout=0.1)
        assert result.status is ExecutionStatus.ABORTED and "timed out" in result.message
        ctx.start_background(realtime=True)
        q1 = arm.get_joint_positions()
        done = []
        worker = threading.Thread(
            target=lambda: done.append(ctx.execute(_line(q1, q0, n=500), timeout=0.1))
        )
        worker.start()
        worker.join(10.0)
        assert done and done[0].status is ExecutionStatus.ABORTED
        assert "timed out" in done[0].message
        time.sleep(0.05)
        assert ctx.ownership.owner("franka") is None
        ctx.stop_background()


def test_a_waiter_survives_the_background_loop_stopping(franka_can_scene):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    with SimContext(env.model, env.data, {"franka": arm}, physics=False, realtime=True) as ctx:
        ctx.start_background(realtime=True)
        done = []
        worker = threading.Thread(target=lambda: done.append(ctx.execute(_line(q0, q0 + 0.1, 60))))
        worker.start()
        time.sleep(0.1)
        ctx.stop_background()  # the worker finishes the task by ticking inline
        worker.join(10.0)
        assert done and done[0].success
        np.testing.assert_allclose(arm.get_joint_positions(), q0 + 0.1)


@pytest.mark.parametrize("timeout", [0.0, -1.0, float("nan"), float("inf"), "1"])
def test_bad_timeouts_are_refused(franka_can_scene, timeout):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    with SimContext(env.model, env.data, {"franka": arm}, physics=False) as ctx:
        with pytest.raises((TypeError, ValueError), match="timeout"):
            ctx.execute(_line(q0, q0 + 0.1, n=50), timeout=timeout)
        assert ctx.tick_count == 0

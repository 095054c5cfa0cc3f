"""Hardware faults stop the robot: a LoopbackDriver wrapper injects each fault on cue.

For every fault the running ``execute()`` must return ``FAULT`` naming it, the context must
hold (never sending NaN or a stale target), the loopback robot must come to rest inside its
joint limits, ownership must be released, ``estop()`` must still work, the background loop
must survive, and ``clear_fault()`` must bring the robot back once the driver is healthy.
"""

import threading
import time

import numpy as np
import pytest

from mj_manipulator.execution.hardware import (
    GripperReading,
    HardwareContext,
    HardwareFaultConfig,
    LoopbackDriver,
)
from mj_manipulator.execution.sim_context import ExecutionStatus
from mj_manipulator.trajectory.trajectory import Trajectory

DT = 0.008
FAULTS = {
    # kind: words the fault message must contain
    "raise_read": "read_joint_state('franka'): raised ConnectionError",
    "raise_send": "send_joint_command('franka'): raised ConnectionError",
    "raise_wait": "wait_for_cycle: raised TimeoutError",
    "raise_gripper": "read_gripper('franka'): raised OSError",
    "disconnect": "disconnected",
    "nan": "NaN or inf positions",
    "wrong_shape": "positions of shape (3,), expected (7,)",
    "garbage": "unusable reading",
    "frozen": "readings frozen",
    "overrun": "cycle overrun",
}


class FaultyDriver:
    """A RobotDriver around a LoopbackDriver that misbehaves after ``inject(kind)``."""

    def __init__(self, inner: LoopbackDriver) -> None:
        self.inner = inner
        self.kind: str | None = None
        self.connected = True
        self.frozen: np.ndarray | None = None
        self.sent: list[np.ndarray] = []
        self.sent_after_fault: list[np.ndarray] = []
        self.overran = False

    def inject(self, kind: str) -> None:
        self.kind = kind
        if kind == "disconnect":
            self.connected = False
        if kind == "frozen":
            self.frozen = self.inner.read_joint_state("franka")[0]

    def heal(self) -> None:
        self.kind, self.connected, self.frozen = None, True, None

    def send_joint_command(self, name, q, qd):
        if self.kind == "raise_send":
            raise ConnectionError("link down")
        q = np.array(q, dtype=float)
        (self.sent_after_fault if self.kind else self.sent).append(q)
        self.inner.send_joint_command(name, q, qd)

    def read_joint_state(self, name):
        q, qd = self.inner.read_joint_state(name)
        if self.kind == "raise_read":
            raise ConnectionError("link down")
        if self.kind == "nan":
            q[2] = np.nan
        if self.kind == "wrong_shape":
            return q[:3], qd[:3]
        if self.kind == "garbage":
            return "no data"
        if self.kind == "frozen":
            return self.frozen.copy(), np.zeros_like(qd)
        return q, qd

    def command_gripper(self, name, fraction):
        self.inner.command_gripper(name, fraction)

    def read_gripper(self, name) -> GripperReading:
        if self.kind == "raise_gripper":
            raise OSError("gripper bus error")
        return self.inner.read_gripper(name)

    def read_wrench(self, name):
        return self.inner.read_wrench(name)

    def read_object_poses(self):
        return self.inner.read_object_poses()

    def wait_for_cycle(self, dt):
        if self.kind == "raise_wait":
            raise TimeoutError("no cycle from the controller")
        if self.kind == "overrun" and not self.overran:
            self.overran = True
            time.sleep(0.6)
        self.inner.wait_for_cycle(dt)


def _sweep(arm, n=400):
    """A 3.2 s move of joints 1 and 4 (0.3 rad/s), from where the arm is."""
    q0 = arm.get_joint_positions()
    q1 = q0 + np.array([0.9, 0.0, 0.0, 0.6, 0.0, 0.0, 0.0])
    s = np.linspace(0.0, 1.0, n)[:, None]
    pos = q0 + s * (q1 - q0)
    vel = np.gradient(pos, DT, axis=0)
    return Trajectory(np.arange(n) * DT, pos, vel, np.gradient(vel, DT, axis=0), entity="franka")


def _context(make_franka_can_scene):
    env, arm = make_franka_can_scene()
    loopback = LoopbackDriver(env.model, {"franka": arm}, world_data=env.data)
    driver = FaultyDriver(loopback)
    config = HardwareFaultConfig(cycle_timeout=0.5, frozen_cycles=20)
    ctx = HardwareContext(env.model, env.data, {"franka": arm}, driver, faults=config)
    return env, arm, driver, ctx


def _robot(driver):
    return driver.inner.read_joint_state("franka")


def _check_safe_stop(arm, driver, ctx, kind):
    lower, upper = arm.get_joint_limits()
    true_q_at_fault, _ = _robot(driver)
    ctx.advance(1.0)  # the loop keeps cycling the faulty driver while faulted
    q, qd = _robot(driver)
    assert np.isfinite(q).all()
    assert np.all(q >= lower - 1e-3) and np.all(q <= upper + 1e-3)
    if kind != "raise_wait":  # a robot whose cycle never comes does not move either way
        assert np.abs(qd).max() < 1e-2
    assert np.abs(q - true_q_at_fault).max() < 0.05  # stopped where it was, not sent away
    assert all(np.isfinite(c).all() for c in driver.sent + driver.sent_after_fault)
    assert ctx.ownership.owner("franka") is None


@pytest.mark.parametrize("kind", sorted(FAULTS))
def test_each_driver_fault_stops_the_robot_and_fails_the_running_execute(
    make_franka_can_scene, kind
):
    _, arm, driver, ctx = _context(make_franka_can_scene)
    with ctx:
        ctx.add_tick_hook(lambda c: driver.inject(kind) if c.tick_count == 60 else None)
        start = time.perf_counter()
        result = ctx.execute(_sweep(arm))
        assert time.perf_counter() - start < 30.0
        assert result.status is ExecutionStatus.FAULT, result
        assert FAULTS[kind] in result.message
        assert ctx.fault is not None and FAULTS[kind] in str(ctx.fault)
        assert ctx.is_estopped
        _check_safe_stop(arm, driver, ctx, kind)
        refused = ctx.execute(_sweep(arm))
        assert refused.status is ExecutionStatus.REFUSED and "clear_fault" in refused.message
        with pytest.raises(RuntimeError, match="clear_fault"):
            ctx.clear_estop()
        ctx.estop("operator")  # still works while faulted
        assert ctx.is_estopped
        if kind not in ("overrun", "raise_gripper", "raise_send", "raise_wait", "frozen"):
            with pytest.raises(RuntimeError, match="cannot clear the fault"):
                ctx.clear_fault()  # the driver is still broken
            assert ctx.fault is not None
        driver.heal()
        ctx.clear_fault()
        assert ctx.fault is None and not ctx.is_estopped
        np.testing.assert_allclose(arm.get_joint_positions(), _robot(driver)[0], atol=1e-12)
        assert ctx.execute(_sweep(arm, n=300)).success


def test_frozen_readings_hold_at_the_last_command_not_the_stale_reading(make_franka_can_scene):
    _, arm, driver, ctx = _context(make_franka_can_scene)
    with ctx:
        ctx.add_tick_hook(lambda c: driver.inject("frozen") if c.tick_count == 100 else None)
        result = ctx.execute(_sweep(arm))
        assert result.status is ExecutionStatus.FAULT
        true_q, _ = _robot(driver)
        stale = np.abs(true_q - driver.frozen).max()
        assert stale > 0.03  # the readings went stale while the robot moved on
        held = driver.sent_after_fault[-1]
        assert np.abs(held - true_q).max() < stale / 4  # held where the robot is, not sent back
        ctx.advance(0.5)
        np.testing.assert_allclose(_robot(driver)[0], held, atol=5e-3)


def test_a_fault_in_the_background_loop_leaves_the_loop_running(make_franka_can_scene):
    _, arm, driver, ctx = _context(make_franka_can_scene)
    with ctx:
        ctx.start_background(realtime=True)  # paced, so the 3.2 s sweep is still running
        results = []
        q0 = arm.get_joint_positions()
        worker = threading.Thread(target=lambda: results.append(ctx.execute(_sweep(arm))))
        worker.start()
        deadline = time.monotonic() + 20.0
        while np.abs(arm.get_joint_positions() - q0).max() < 1e-3:  # until the arm moves
            assert time.monotonic() < deadline, "the sweep never started"
            time.sleep(0.01)
        driver.inject("raise_read")
        worker.join(20.0)
        assert results and results[0].status is ExecutionStatus.FAULT
        ticks = ctx.tick_count
        time.sleep(0.2)
        assert ctx.background_running and ctx.tick_count > ticks
        ctx.estop("operator")
        assert ctx.is_estopped
        driver.heal()
        ctx.clear_fault()
        assert not ctx.is_estopped
        ctx.stop_background()


def test_a_loop_tick_that_raises_latches_a_fault_in_simulation(franka_can_scene):
    from mj_manipulator.execution.sim_context import SimContext

    env, arm = franka_can_scene

    def broken_world_step():
        raise RuntimeError("sensor model broke")

    with SimContext(env.model, env.data, {"franka": arm}, physics=True) as ctx:
        ctx.start_background(realtime=False)
        ctx._advance_world = broken_world_step
        deadline = time.perf_counter() + 5.0
        while ctx.fault is None and time.perf_counter() < deadline:
            time.sleep(0.01)
        assert ctx.fault is not None and "sensor model broke" in str(ctx.fault)
        assert ctx.background_running
        ctx.stop_background()


def test_hold_during_a_frozen_reading_fault_keeps_the_last_command(make_franka_can_scene):
    _, arm, driver, ctx = _context(make_franka_can_scene)
    with ctx:
        ctx.add_tick_hook(lambda c: driver.inject("frozen") if c.tick_count == 100 else None)
        assert ctx.execute(_sweep(arm)).status is ExecutionStatus.FAULT
        held = driver.sent_after_fault[-1].copy()
        ctx.hold()  # e.g. a primitive's recovery: must not command the stale reading
        ctx.advance(0.2)
        np.testing.assert_allclose(driver.sent_after_fault[-1], held, atol=1e-12)

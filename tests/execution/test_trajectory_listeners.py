"""SimContext trajectory listeners: told of each trajectory before it starts; a listener
that raises is logged and never stops the motion."""

import numpy as np

from conftest import build_franka_can_scene
from mj_manipulator.execution.sim_context import SimContext
from mj_manipulator.trajectory.trajectory import Trajectory


def ramp(arm, dt, seconds=0.2):
    t = np.arange(0.0, seconds, dt)
    positions = np.tile(arm.get_joint_positions(), (len(t), 1))
    positions[:, 1] += np.linspace(0.0, 0.05, len(t))
    return Trajectory(t, positions, np.zeros_like(positions), np.zeros_like(positions))


def test_listeners_see_each_trajectory_before_it_runs(builtin_panda):
    env, arm = build_franka_can_scene(builtin_panda)
    seen = []

    def listener(name, trajectory):
        seen.append((name, trajectory, arm.get_joint_positions()))

    def broken(name, trajectory):
        raise RuntimeError("listener bug")

    with SimContext(env.model, env.data, {"franka": arm}, physics=False) as ctx:
        ctx.add_trajectory_listener(broken)
        ctx.add_trajectory_listener(listener)
        q0 = arm.get_joint_positions()
        first, second = ramp(arm, ctx.control_dt), None
        assert ctx.execute(first).success
        second = ramp(arm, ctx.control_dt)
        ctx.remove_trajectory_listener(listener)
        ctx.remove_trajectory_listener(listener)  # a second removal is ignored
        assert ctx.execute(second).success
    assert [(n, t) for n, t, _ in seen] == [("franka", first)]
    assert np.allclose(seen[0][2], q0), "the listener ran after the motion started"

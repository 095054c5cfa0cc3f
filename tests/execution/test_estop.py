"""E-stop gates every command path: direct targets, steps, Cartesian executors, teleop, tasks."""

import threading

import numpy as np
import pytest

from mj_manipulator.control.cartesian import CartesianController
from mj_manipulator.control.teleop import TeleopController, TeleopState
from mj_manipulator.core.results import CommandRefusedError
from mj_manipulator.execution.ownership import OwnerLevel
from mj_manipulator.execution.sim_context import ExecutionStatus, SimContext
from mj_manipulator.trajectory.trajectory import Trajectory


def _line(q0, q1, n=150, dt=0.008):
    s = np.linspace(0.0, 1.0, n)[:, None]
    positions = q0 + s * (q1 - q0)
    velocities = np.gradient(positions, dt, axis=0)
    accelerations = np.gradient(velocities, dt, axis=0)
    return Trajectory(np.arange(n) * dt, positions, velocities, accelerations, entity="franka")


def _moved(arm, q_ref):
    return float(np.abs(arm.get_joint_positions() - q_ref).max())


@pytest.mark.parametrize("physics", [True, False])
def test_direct_commands_are_refused_while_estopped(franka_can_scene, physics):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    target = q0 + np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    with SimContext(env.model, env.data, {"franka": arm}, physics=physics) as ctx:
        ctx.estop("test")
        with pytest.raises(CommandRefusedError, match="E-stop engaged"):
            ctx.set_target("franka", target)
        with pytest.raises(CommandRefusedError, match="E-stop"):
            ctx.step({"franka": target})
        with pytest.raises(CommandRefusedError, match="E-stop"):
            ctx.step_cartesian("franka", target, np.full(7, 0.5))
        ctx.step()  # advancing time without a command is allowed
        ctx.advance(0.5)
        assert _moved(arm, q0) < 1e-3
        _, qd_t = ctx.get_target("franka")
        assert not qd_t.any()
        ctx.clear_estop()
        ctx.step({"franka": q0 + 0.01})
        ctx.advance(0.3)
        assert _moved(arm, q0 + 0.01) < 2e-3


def test_a_cartesian_move_through_the_context_is_refused_while_estopped(franka_can_scene):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    with SimContext(env.model, env.data, {"franka": arm}, physics=True) as ctx:
        controller = CartesianController(arm)
        ctx.estop("test")
        with pytest.raises(CommandRefusedError):
            controller.move(
                np.array([0.0, 0.0, -0.1, 0, 0, 0]),
                ctx.control_dt,
                max_distance=0.05,
                executor=lambda q, qd: ctx.step_cartesian("franka", q, qd),
            )
        ctx.advance(0.3)
        assert _moved(arm, q0) < 1e-3


def test_estop_holds_an_arm_left_with_a_velocity_target(franka_can_scene):
    """A controller that commands a velocity and then stops calling must not drift on."""
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    qd = np.zeros(7)
    qd[0] = 0.2
    with SimContext(env.model, env.data, {"franka": arm}, physics=True) as ctx:
        for k in range(20):
            ctx.step_cartesian("franka", q0 + qd * ctx.control_dt * (k + 1), qd)
        ctx.estop("test")
        ctx.step()
        q_stop = arm.get_joint_positions()
        ctx.advance(1.0)
        assert np.abs(arm.get_joint_velocities()).max() < 1e-3
        assert _moved(arm, q_stop) < 5e-3
        _, qd_t = ctx.get_target("franka")
        assert not qd_t.any()


def test_teleop_velocity_targets_stop_at_the_estop(robot_and_arm):
    robot, arm = robot_and_arm
    with robot.session(physics=True) as ctx:
        teleop = TeleopController(arm, ctx)
        teleop.activate()
        for _ in range(40):
            teleop.set_target_twist([0.1, 0.0, 0.0, 0, 0, 0])
            teleop.step()
        ctx.estop("operator")
        ctx.step()
        p_stop = arm.get_ee_pose()[:3, 3]
        ctx.advance(1.0)  # the device thread stopped calling step()
        drift = float(np.linalg.norm(arm.get_ee_pose()[:3, 3] - p_stop))
        assert drift < 2e-3
        assert np.abs(arm.get_joint_velocities()).max() < 1e-3
        assert ctx.ownership.owner("franka") is None  # the E-stop released the arm
        assert teleop.step() is TeleopState.IDLE
        assert not teleop.is_active


def test_tasks_and_gripper_actions_are_refused_while_estopped(franka_can_scene):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    with SimContext(env.model, env.data, {"franka": arm}, physics=True) as ctx:
        ctx.estop("test")
        result = ctx.execute(_line(q0, q0 + 0.1))
        assert result.status is ExecutionStatus.REFUSED and "E-stop" in result.message
        assert ctx.arm("franka").grasp("can") is None
        handle = ctx.submit((None for _ in range(5)), ["franka"], level=OwnerLevel.GRIPPER)
        assert handle.wait(0).status is ExecutionStatus.REFUSED
        assert _moved(arm, q0) < 1e-3


def test_estop_from_another_thread_stops_a_running_trajectory_within_a_tick(franka_can_scene):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    with SimContext(env.model, env.data, {"franka": arm}, physics=False) as ctx:
        seen = []

        def hook(c):
            seen.append(arm.get_joint_positions())
            if len(seen) == 50:
                threading.Thread(target=c.estop, args=("remote",)).start()

        ctx.add_tick_hook(hook)
        result = ctx.execute(_line(q0, q0 + 0.5, n=500))
        assert result.status is ExecutionStatus.ESTOPPED
        stopped = arm.get_joint_positions()
        ctx.advance(0.2)
        np.testing.assert_array_equal(arm.get_joint_positions(), stopped)


@pytest.fixture
def robot_and_arm():
    from mj_manipulator.demos.franka_setup import build_franka_robot

    robot = build_franka_robot({"objects": {"can": 1}}, seed=0, model="builtin")
    return robot, robot.arms["franka"]

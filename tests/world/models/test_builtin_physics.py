"""Built-in robots in physics: they hold home, track retimed motions, grasp and lift a can."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from mj_manipulator.execution.sim_context import SimContext
from mj_manipulator.grippers.robotiq import RobotiqGripper
from mj_manipulator.world.models import BUILTIN_2F85_TRAJECTORY

ROBOTS = ["franka", "iiwa14", "ur5e"]
#: How far the Panda grasps below its home pose, so that lifting 20 cm stays in reach.
GRASP_DROP = {"franka": 0.2, "iiwa14": 0.0, "ur5e": 0.0}


def _context(robot) -> SimContext:
    env = robot.env
    return SimContext(
        env.model, env.data, {robot.arm.name: robot.arm}, physics=True,
        grasp_manager=robot.grasp_manager,
    )  # fmt: skip


@pytest.mark.parametrize("name", ROBOTS)
def test_holds_home_under_gravity_and_tracks_a_retimed_motion(builtin_robot, name):
    robot = builtin_robot(name)
    arm = robot.arm
    q0 = arm.get_joint_positions()
    with _context(robot) as ctx:
        ctx.advance(1.0)
        assert np.abs(arm.get_joint_positions() - q0).max() < 1e-3
        lo, hi = arm.get_joint_limits()
        goal = np.clip(
            q0 + np.random.default_rng(1).uniform(-0.6, 0.6, arm.dof), lo + 0.1, hi - 0.1
        )
        trajectory = arm.retime(np.array([q0, goal, q0]))  # full kinematic limits
        errors: list[np.ndarray] = []
        measured = [arm.get_joint_positions()]

        def log(c: SimContext) -> None:
            target, _ = c.get_target(arm.name)
            errors.append(target - measured[0])  # this tick's command vs the joints it met
            measured[0] = arm.get_joint_positions()

        ctx.add_tick_hook(log)
        assert ctx.execute(trajectory).success
        ctx.remove_tick_hook(log)
    rms = math.degrees(float(np.sqrt(np.mean(np.square(errors)))))
    assert rms < 1.0, rms


@pytest.mark.parametrize(("name", "can_mass"), [("franka", 0.35), ("iiwa14", 0.35), ("ur5e", 0.1)])
def test_grasps_a_can_and_keeps_it_through_a_fast_20_cm_lift(builtin_robot, name, can_mass):
    robot = builtin_robot(name, can_mass=can_mass)
    env, arm = robot.env, robot.arm
    robot.move_to(robot.wrist_down(GRASP_DROP[name]))
    robot.place_can()
    can = env.model.body("can").id
    with _context(robot) as ctx:
        assert ctx.arm(arm.name).grasp("can") == "can"
        z0 = float(env.data.xpos[can][2])
        q = arm.get_joint_positions()
        lifted = arm.forward_kinematics(q)
        lifted[2, 3] += 0.2
        q_up = arm.inverse_kinematics(lifted, q)[0]
        assert ctx.execute(arm.retime(np.array([q, q_up]))).success
        ctx.advance(0.5)
        assert float(env.data.xpos[can][2]) - z0 > 0.19
        assert arm.gripper is not None and arm.gripper.is_holding("can")
        assert ctx.verifiers[arm.name].is_holding


def test_builtin_gripper_kinematic_table_matches_its_physics(builtin_robot):
    robot = builtin_robot("iiwa14")
    env = robot.env
    gripper = robot.arm.gripper
    assert isinstance(gripper, RobotiqGripper)
    for row in BUILTIN_2F85_TRAJECTORY[::2]:
        gripper.set_kinematic_position(row[0])
        assert gripper.get_position() == pytest.approx(row[0], abs=1e-6)
        np.testing.assert_allclose(env.data.qpos[gripper.mechanism_qpos], row[1:])
    # a slow physics close ends where the table ends
    gripper.set_kinematic_position(0.0)
    env.model.opt.gravity[:] = 0.0
    for k in range(1500):
        env.data.ctrl[gripper.actuator_id] = 255.0 * min(1.0, k / 1000)
        mujoco.mj_step(env.model, env.data)
    np.testing.assert_allclose(
        env.data.qpos[gripper.mechanism_qpos], BUILTIN_2F85_TRAJECTORY[-1, 1:], atol=2e-3
    )
    assert gripper.get_position() == pytest.approx(1.0, abs=3e-3)

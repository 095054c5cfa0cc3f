"""HardwareContext over a LoopbackDriver: the same task code as in simulation, on a 'robot'."""

import numpy as np
import pytest

from mj_manipulator.collision.grasp_manager import GraspManager
from mj_manipulator.core.protocols import ExecutionContext
from mj_manipulator.execution.hardware import (
    GripperReading,
    HardwareContext,
    LoopbackDriver,
    RobotDriver,
)
from mj_manipulator.execution.sim_context import SimContext
from mj_manipulator.trajectory.trajectory import Trajectory


def _move_elbow(arm, dq, n=150):
    q0 = arm.get_joint_positions()
    q1 = q0.copy()
    q1[3] += dq
    pos = q0 + np.linspace(0, 1, n)[:, None] * (q1 - q0)
    vel = np.gradient(pos, 0.008, axis=0)
    acc = np.gradient(vel, 0.008, axis=0)
    return Trajectory(np.arange(n) * 0.008, pos, vel, acc, entity="franka")


def pick_lift_release(ctx: ExecutionContext, arm, can_z) -> dict:
    """Task code written once against ExecutionContext: grasp, lift, release, go back."""
    report = {"held": ctx.arm("franka").grasp("can"), "z0": can_z()}
    report["lift"] = bool(ctx.execute(_move_elbow(arm, +0.4)))
    report["z_lifted"] = can_z()
    ctx.arm("franka").release()
    ctx.hold()
    report["back"] = bool(ctx.execute(_move_elbow(arm, -0.4)))
    return report


def test_loopback_driver_implements_the_protocol(franka_can_scene):
    env, arm = franka_can_scene
    driver = LoopbackDriver(env.model, {"franka": arm}, world_data=env.data)
    assert isinstance(driver, RobotDriver)
    q, _ = driver.read_joint_state("franka")
    np.testing.assert_allclose(q, arm.get_joint_positions())
    assert isinstance(driver.read_gripper("franka"), GripperReading)
    assert driver.read_wrench("franka") is None
    with pytest.raises(ValueError, match="unknown arm 'left'"):
        driver.read_joint_state("left")
    with pytest.raises(TypeError, match="RobotDriver"):
        HardwareContext(env.model, env.data, {"franka": arm}, driver=object())


def test_same_task_code_in_sim_and_on_loopback_hardware(make_franka_can_scene):
    # Simulation.
    env, arm = make_franka_can_scene()
    gm = GraspManager(env.model, env.data)
    can = env.model.body("can").id
    with SimContext(env.model, env.data, {"franka": arm}, grasp_manager=gm) as ctx:
        sim = pick_lift_release(ctx, arm, lambda: float(env.data.xpos[can][2]))

    # "Hardware": the local model is only a mirror; the loopback world is the robot.
    env, arm = make_franka_can_scene()
    gm = GraspManager(env.model, env.data)
    driver = LoopbackDriver(env.model, {"franka": arm}, world_data=env.data)
    with HardwareContext(env.model, env.data, {"franka": arm}, driver, grasp_manager=gm) as ctx:
        hw = pick_lift_release(ctx, arm, lambda: float(driver.data.xpos[can][2]))
        mirrored = arm.get_joint_positions()
        measured, _ = driver.read_joint_state("franka")
        np.testing.assert_allclose(mirrored, measured)
        # The grasp manager and verifier followed the real grasp lifecycle.
        assert not gm.is_grasped("can")

    for report in (sim, hw):
        assert report["held"] == "can"
        assert report["lift"] and report["back"]
        assert report["z_lifted"] - report["z0"] > 0.1
    assert abs(sim["z_lifted"] - hw["z_lifted"]) < 0.01


def test_hardware_grasp_of_nothing_returns_none(make_franka_can_scene):
    env, arm = make_franka_can_scene()
    adr = env.model.jnt_qposadr[env.model.joint("can_free").id]
    env.data.qpos[adr : adr + 3] = [1.5, 1.5, 0.033]
    driver = LoopbackDriver(env.model, {"franka": arm}, world_data=env.data)
    with HardwareContext(env.model, env.data, {"franka": arm}, driver) as ctx:
        assert ctx.arm("franka").grasp() is None
        # Perception mirrored the can's true pose into the local model.
        np.testing.assert_allclose(
            env.data.qpos[adr : adr + 3], driver.data.qpos[adr : adr + 3], atol=1e-12
        )

"""Grasp and release through ctx.arm(name): success only with contact on both fingers."""

import mujoco
import numpy as np
import pytest

from mj_manipulator.collision.grasp_manager import GraspManager
from mj_manipulator.execution.sim_context import SimContext


def _can_z(env):
    return float(env.data.xpos[env.model.body("can").id][2])


def _lift(ctx, arm, dq4=0.4, n=150):
    from mj_manipulator.trajectory.trajectory import Trajectory

    q0 = arm.get_joint_positions()
    q1 = q0.copy()
    q1[3] += dq4
    s = np.linspace(0, 1, n)[:, None]
    pos = q0 + s * (q1 - q0)
    vel = np.gradient(pos, 0.008, axis=0)
    acc = np.gradient(vel, 0.008, axis=0)
    traj = Trajectory(np.arange(n) * 0.008, pos, vel, acc, entity="franka")
    return ctx.execute(traj)


@pytest.mark.parametrize("physics", [True, False])
def test_named_grasp_lifts_the_can(franka_can_scene, physics):
    env, arm = franka_can_scene
    gm = GraspManager(env.model, env.data)
    with SimContext(env.model, env.data, {"franka": arm}, physics=physics, grasp_manager=gm) as ctx:
        assert ctx.arm("franka").grasp("can") == "can"
        assert gm.get_holder("can") == "franka"
        assert gm.is_attached("can")
        z0 = _can_z(env)
        assert _lift(ctx, arm).success
        ctx.advance(0.3)
        assert _can_z(env) - z0 > 0.1
        assert arm.gripper.is_holding("can")
        assert ctx.arm("franka").holding() == "can"


@pytest.mark.parametrize("physics", [True, False])
def test_nameless_grasp_returns_what_is_between_the_fingers(franka_can_scene, physics):
    env, arm = franka_can_scene
    with SimContext(env.model, env.data, {"franka": arm}, physics=physics) as ctx:
        assert ctx.arm("franka").grasp() == "can"


@pytest.mark.parametrize("physics", [True, False])
def test_empty_close_returns_none(franka_can_scene, physics):
    env, arm = franka_can_scene
    adr = env.model.jnt_qposadr[env.model.joint("can_free").id]
    env.data.qpos[adr : adr + 3] = [1.5, 1.5, 0.033]  # far away, on the floor
    mujoco.mj_forward(env.model, env.data)
    gm = GraspManager(env.model, env.data)
    with SimContext(env.model, env.data, {"franka": arm}, physics=physics, grasp_manager=gm) as ctx:
        assert ctx.arm("franka").grasp() is None
        assert ctx.arm("franka").grasp("can") is None
        assert not gm.is_grasped("can")
        assert arm.gripper.get_position() > 0.9


def test_grasp_of_a_named_object_elsewhere_fails(franka_can_scene):
    env, arm = franka_can_scene
    with SimContext(env.model, env.data, {"franka": arm}, physics=True) as ctx:
        assert ctx.arm("franka").grasp("pedestal") is None
        with pytest.raises(ValueError, match="no body named 'ghost'"):
            ctx.arm("franka").grasp("ghost")


@pytest.mark.parametrize("physics", [True, False])
def test_release_drops_the_object(franka_can_scene, physics):
    env, arm = franka_can_scene
    gm = GraspManager(env.model, env.data)
    with SimContext(env.model, env.data, {"franka": arm}, physics=physics, grasp_manager=gm) as ctx:
        ctx.arm("franka").grasp("can")
        _lift(ctx, arm)
        lifted = _can_z(env)
        ctx.arm("franka").release()
        ctx.advance(1.0)
        assert not gm.is_grasped("can")
        assert not gm.is_attached("can")
        assert arm.gripper.get_position() < 0.05
        assert _can_z(env) < lifted - 0.1  # it fell (kinematic mode settles it by physics)


def test_releasing_an_unknown_or_unheld_object_is_an_error(franka_can_scene):
    env, arm = franka_can_scene
    gm = GraspManager(env.model, env.data)
    with SimContext(env.model, env.data, {"franka": arm}, physics=False, grasp_manager=gm) as ctx:
        with pytest.raises(ValueError, match="object_name: no body named 'ghost'"):
            ctx.arm("franka").release("ghost")
        with pytest.raises(ValueError, match="does not hold 'can'"):
            ctx.arm("franka").release("can")
        with pytest.raises(TypeError, match="object_name"):
            ctx.arm("franka").release(3)
        assert ctx.arm("franka").grasp("can") == "can"
        ctx.arm("franka").release("can")
        assert not gm.is_grasped("can")

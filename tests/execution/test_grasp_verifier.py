"""GraspVerifier: IDLE -> HOLDING -> LOST from load signals, and aborting on loss."""

import mujoco
import numpy as np
import pytest

from mj_manipulator.execution.grasp_verifier import GraspState, GraspVerifier, GraspVerifierConfig
from mj_manipulator.execution.sim_context import ExecutionStatus, SimContext
from mj_manipulator.trajectory.trajectory import Trajectory


def _teleport_can_away(env):
    adr = env.model.jnt_qposadr[env.model.joint("can_free").id]
    env.data.qpos[adr : adr + 3] = [1.5, 1.5, 0.5]
    env.data.qvel[env.model.jnt_dofadr[env.model.joint("can_free").id] :][:6] = 0.0


def _slow_lift(arm, n=400):
    q0 = arm.get_joint_positions()
    q1 = q0.copy()
    q1[3] += 0.5
    pos = q0 + np.linspace(0, 1, n)[:, None] * (q1 - q0)
    vel = np.gradient(pos, 0.008, axis=0)
    return Trajectory(
        np.arange(n) * 0.008, pos, vel, np.gradient(vel, 0.008, axis=0), entity="franka"
    )


def test_transitions_idle_holding_lost(franka_can_scene):
    env, arm = franka_can_scene
    with SimContext(env.model, env.data, {"franka": arm}, physics=True) as ctx:
        verifier = ctx.verifiers["franka"]
        assert verifier.state is GraspState.IDLE
        ctx.arm("franka").grasp("can")
        assert verifier.state is GraspState.HOLDING
        ctx.advance(0.5)
        assert verifier.state is GraspState.HOLDING
        _teleport_can_away(env)
        ctx.advance(0.2)
        assert verifier.state is GraspState.LOST
        assert "can lost" in verifier.lost_reason
        assert ctx.events and ctx.events[-1]["event"] == "grasp_lost"
        ctx.arm("franka").release()
        assert verifier.state is GraspState.IDLE


def test_losing_the_object_aborts_the_trajectory(franka_can_scene):
    env, arm = franka_can_scene
    with SimContext(env.model, env.data, {"franka": arm}, physics=True) as ctx:
        ctx.arm("franka").grasp("can")
        lost_at = []

        def drop_midway(c):
            if c.tick_count == 100 and not lost_at:
                lost_at.append(c.tick_count)
                _teleport_can_away(env)

        ctx.add_tick_hook(drop_midway)
        result = ctx.execute(_slow_lift(arm))
        assert result.status is ExecutionStatus.ABORTED
        assert "grasp lost" in result.message
        assert result.ticks < 400


def test_single_tick_glitch_is_debounced(franka_can_scene):
    env, arm = franka_can_scene
    with SimContext(env.model, env.data, {"franka": arm}, physics=True) as ctx:
        ctx.arm("franka").grasp("can")
        verifier = GraspVerifier(arm.gripper, arm=arm, config=GraspVerifierConfig(lost_ticks=3))
        verifier.mark_grasped("can")
        adr = env.model.jnt_qposadr[env.model.joint("can_free").id]
        saved = env.data.qpos[adr : adr + 7].copy()
        _teleport_can_away(env)
        mujoco.mj_forward(env.model, env.data)
        assert verifier.tick() is GraspState.HOLDING  # one bad tick only
        env.data.qpos[adr : adr + 7] = saved
        mujoco.mj_forward(env.model, env.data)
        assert verifier.tick() is GraspState.HOLDING
        _teleport_can_away(env)
        mujoco.mj_forward(env.model, env.data)
        states = [verifier.tick() for _ in range(3)]
        assert states[-1] is GraspState.LOST


def test_kinematic_mode_verifies_from_contacts(franka_can_scene):
    env, arm = franka_can_scene
    with SimContext(env.model, env.data, {"franka": arm}, physics=False) as ctx:
        ctx.arm("franka").grasp("can")
        verifier = ctx.verifiers["franka"]
        assert not verifier.ft_available
        ctx.advance(0.2)
        assert verifier.state is GraspState.HOLDING
        _teleport_can_away(env)
        ctx.advance(0.2)
        assert verifier.state is GraspState.LOST


def test_config_and_name_validation(franka_can_scene):
    _, arm = franka_can_scene
    with pytest.raises(ValueError, match="lost_ticks"):
        GraspVerifierConfig(lost_ticks=0)
    with pytest.raises(ValueError, match="no body named 'ghost'"):
        GraspVerifier(arm.gripper).mark_grasped("ghost")

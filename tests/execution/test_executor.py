"""Executors: kinematic writes and physics servo commands with velocity feed-forward."""

import numpy as np
import pytest

from mj_manipulator.execution.executor import KinematicExecutor, PhysicsExecutor


def test_physics_executor_adds_velocity_feedforward(franka_can_scene):
    env, arm = franka_can_scene
    ex = PhysicsExecutor(
        env.model, env.data, arm.joint_qpos_indices, arm.joint_qvel_indices, arm.actuator_ids
    )
    kp = env.model.actuator_gainprm[arm.actuator_ids, 0]
    kd = -env.model.actuator_biasprm[arm.actuator_ids, 2]
    q = np.array([0.1, 0.2, 0.0, -1.5, 0.0, 1.6, 0.7])
    qd = np.full(7, 0.3)
    ex.apply(q, qd)
    np.testing.assert_allclose(env.data.ctrl[arm.actuator_ids], q + kd / kp * qd)
    ex.apply(q)
    np.testing.assert_allclose(env.data.ctrl[arm.actuator_ids], q)


def test_physics_executor_clips_to_ctrlrange(franka_can_scene):
    env, arm = franka_can_scene
    ex = PhysicsExecutor(
        env.model, env.data, arm.joint_qpos_indices, arm.joint_qvel_indices, arm.actuator_ids
    )
    ex.apply(np.full(7, 10.0))
    hi = env.model.actuator_ctrlrange[arm.actuator_ids, 1]
    np.testing.assert_allclose(env.data.ctrl[arm.actuator_ids], hi)


def test_physics_executor_needs_one_servo_per_joint(franka_can_scene):
    env, arm = franka_can_scene
    with pytest.raises(ValueError, match="one actuator per joint"):
        PhysicsExecutor(env.model, env.data, arm.joint_qpos_indices, arm.joint_qvel_indices, [])


def test_kinematic_executor_writes_state_and_mirrors_ctrl(franka_can_scene):
    env, arm = franka_can_scene
    ex = KinematicExecutor(
        env.model, env.data, arm.joint_qpos_indices, arm.joint_qvel_indices, arm.actuator_ids
    )
    q = np.array([0.1, 0.2, 0.0, -1.5, 0.0, 1.6, 0.7])
    ex.apply(q, np.ones(7))
    np.testing.assert_array_equal(arm.get_joint_positions(), q)
    np.testing.assert_array_equal(arm.get_joint_velocities(), np.ones(7))
    np.testing.assert_array_equal(env.data.ctrl[arm.actuator_ids], q)

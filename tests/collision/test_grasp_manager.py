"""GraspManager: grasp bookkeeping and kinematic attachment on the Menagerie Panda scene."""

from __future__ import annotations

import pickle

import mujoco
import numpy as np
import pytest

from helpers import env_at_home, panda_tabletop
from mj_manipulator.collision.grasp_manager import GraspManager


@pytest.fixture(scope="module")
def panda_model(panda):
    """Panda scene with a table, two free cans and a grasp site on the hand."""
    return panda_tabletop(panda.spec(), {"can_0": (0.5, -0.15), "can_1": (0.5, 0.15)})


@pytest.fixture
def env(panda_model):
    """A fresh Environment (own MjData) at the home keyframe."""
    return env_at_home(panda_model)


def body_pose(model, data, name):
    T = np.eye(4)
    bid = model.body(name).id
    T[:3, :3] = data.xmat[bid].reshape(3, 3)
    T[:3, 3] = data.xpos[bid]
    return T


def test_grasp_bookkeeping(env):
    gm = GraspManager(env.model, env.data)
    assert not gm.is_grasped("can_0")
    gm.mark_grasped("can_0", "left")
    gm.mark_grasped("can_1", "right")
    assert gm.is_grasped("can_0") and gm.get_holder("can_0") == "left"
    assert gm.get_grasped_by("right") == ["can_1"]
    assert gm.grasped_objects == {"can_0": "left", "can_1": "right"}
    gm.grasped_objects["can_0"] = "tampered"  # a copy: the manager is unaffected
    assert gm.get_holder("can_0") == "left"
    gm.mark_grasped("can_1", "left")  # handover
    assert gm.get_grasped_by("left") == ["can_0", "can_1"]
    gm.mark_released("can_0")
    assert gm.get_holder("can_0") is None and gm.get_grasped_by("left") == ["can_1"]
    gm.mark_released("can_0")  # releasing twice is harmless


def test_unknown_names_raise_with_candidates(env):
    gm = GraspManager(env.model, env.data)
    with pytest.raises(ValueError, match="can_0"):
        gm.mark_grasped("no_such_can", "left")
    with pytest.raises(ValueError, match="free joint"):
        gm.is_grasped("table")
    with pytest.raises(ValueError, match="body 'nowhere' not found"):
        gm.attach_object("can_0", "nowhere")
    with pytest.raises(ValueError, match="object itself"):
        gm.attach_object("can_0", "can_0")
    with pytest.raises(TypeError):
        gm.mark_grasped("can_0", 3)


def test_attached_object_follows_the_hand(env):
    model, data = env.model, env.data
    gm = GraspManager(model, data)
    att = gm.attach_object("can_0", "hand")
    T_hand_can = np.linalg.inv(body_pose(model, data, "hand")) @ body_pose(model, data, "can_0")
    np.testing.assert_allclose(att.T_body_object, T_hand_can, atol=1e-12)
    assert gm.attachments["can_0"].body_name == "hand" and gm.is_attached("can_0")

    can_start = data.xpos[model.body("can_0").id].copy()
    data.qpos[:7] += np.array([0.4, -0.3, 0.2, 0.3, -0.5, 0.4, 1.0])
    gm.update_attached_poses()
    moved = np.linalg.inv(body_pose(model, data, "hand")) @ body_pose(model, data, "can_0")
    np.testing.assert_allclose(moved, T_hand_can, atol=1e-9)
    assert np.linalg.norm(data.xpos[model.body("can_0").id] - can_start) > 0.1

    gm.detach_object("can_0")
    before = data.qpos.copy()
    data.qpos[:7] -= 0.2
    gm.update_attached_poses()
    np.testing.assert_array_equal(data.qpos[9:], before[9:])  # no attachment: nothing moves


def test_update_attached_poses_into_a_fork(env):
    model, data = env.model, env.data
    gm = GraspManager(model, data)
    gm.attach_object("can_1", "link7")
    fork = mujoco.MjData(model)
    fork.qpos[:] = data.qpos
    fork.qpos[:7] = [0.5, 0.2, -0.3, -1.2, 0.1, 1.9, 0.0]
    live_before = data.qpos.copy()
    gm.update_attached_poses(fork)
    np.testing.assert_array_equal(data.qpos, live_before)
    T_rel = np.linalg.inv(body_pose(model, fork, "link7")) @ body_pose(model, fork, "can_1")
    np.testing.assert_allclose(T_rel, gm.attachments["can_1"].T_body_object, atol=1e-9)


def test_snapshot_is_frozen_and_independent(env):
    gm = GraspManager(env.model, env.data)
    gm.mark_grasped("can_0", "left")
    gm.attach_object("can_0", "hand")
    snap = gm.snapshot()
    copy = gm.copy()
    gm.mark_released("can_0")
    gm.detach_object("can_0")
    assert snap.get_holder("can_0") == "left" and snap.is_attached("can_0")
    assert copy.get_holder("can_0") == "left"
    with pytest.raises(RuntimeError, match="frozen"):
        snap.mark_grasped("can_1", "left")
    copy.mark_grasped("can_1", "right")  # copies stay modifiable
    assert not gm.is_grasped("can_1") and snap.frozen and not copy.frozen


def test_version_counts_changes(env):
    gm = GraspManager(env.model, env.data)
    v0 = gm.version
    gm.mark_grasped("can_0", "left")
    gm.attach_object("can_0", "hand")
    assert gm.version == v0 + 2


def test_frozen_snapshot_pickles_without_live_data(env):
    gm = GraspManager(env.model, env.data)
    gm.mark_grasped("can_0", "left")
    gm.attach_object("can_0", "hand")
    restored = pickle.loads(pickle.dumps(gm.snapshot()))
    assert restored.get_holder("can_0") == "left" and restored.data is None
    np.testing.assert_allclose(
        restored.attachments["can_0"].T_body_object, gm.attachments["can_0"].T_body_object
    )
    with pytest.raises(ValueError, match="data must be given"):
        restored.update_attached_poses()


def test_registered_arms_are_the_only_holders(env):
    gm = GraspManager(env.model, env.data, arms=["left"])
    gm.mark_grasped("can_0", "left")
    with pytest.raises(ValueError, match=r"arm: unknown arm 'right'; arms: \['left'\]"):
        gm.mark_grasped("can_1", "right")
    gm.register_arm("right")
    gm.mark_grasped("can_1", "right")
    assert gm.copy().arm_names == ["left", "right"]
    with pytest.raises(TypeError, match="arm"):
        gm.register_arm("")


def test_an_arm_built_with_a_grasp_manager_registers_itself(builtin_panda):
    from conftest import build_franka_can_scene

    env, arm = build_franka_can_scene(builtin_panda)
    gm = GraspManager(env.model, env.data)
    from mj_manipulator.model.arm import Arm

    Arm(env, arm.config, grasp_manager=gm)
    assert gm.arm_names == ["franka"]
    with pytest.raises(ValueError, match="unknown arm 'franka_typo'"):
        gm.mark_grasped("can", "franka_typo")


@pytest.mark.parametrize("body", ["world", "table", "can_1"])
def test_objects_attach_only_to_robot_bodies(env, body):
    gm = GraspManager(env.model, env.data)
    with pytest.raises(ValueError, match="not a robot body"):
        gm.attach_object("can_0", body)
    assert not gm.is_attached("can_0")

"""RobotiqGripper on the iiwa 14 (Menagerie and built-in 2F-85): attachment, grip force, grasps."""

import mujoco
import numpy as np
import pytest

from mj_manipulator.collision.grasp_manager import GraspManager
from mj_manipulator.execution.sim_context import SimContext
from mj_manipulator.grippers.robotiq import (
    ROBOTIQ_2F85_TRAJECTORY,
    RobotiqGripper,
    fix_robotiq_grip_force,
    robotiq_2f85_linkage,
)
from mj_manipulator.trajectory.trajectory import Trajectory
from mj_manipulator.world.models import BUILTIN_2F85_TRAJECTORY


def _raise_shoulder(arm, dq=-0.4, n=100):
    q0 = arm.get_joint_positions()
    q1 = q0.copy()
    q1[1] += dq
    pos = q0 + np.linspace(0, 1, n)[:, None] * (q1 - q0)
    vel = np.gradient(pos, 0.008, axis=0)
    return Trajectory(
        np.arange(n) * 0.008, pos, vel, np.gradient(vel, 0.008, axis=0), entity="iiwa"
    )


def test_attached_gripper_frames(iiwa_robotiq_can_scene):
    env, arm = iiwa_robotiq_can_scene
    model = env.model
    assert model.site(arm.ee_site_id).name == "gripper/grasp_site"
    assert model.body(model.site_bodyid[arm.ee_site_id]).name == "gripper/base_mount"
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC  # copied from the gripper's <option>
    T = arm.get_ee_pose()
    # The wrist points down and the pads straddle the can along the palm frame's y axis.
    assert T[2, 2] < -0.99
    left = env.data.xpos[model.body("gripper/left_pad").id]
    right = env.data.xpos[model.body("gripper/right_pad").id]
    opening = (left - right) / np.linalg.norm(left - right)
    assert abs(opening @ T[:3, 1]) > 0.99


def test_the_kinematic_table_is_the_one_of_the_attached_model(iiwa14, iiwa_robotiq_can_scene):
    env, arm = iiwa_robotiq_can_scene
    table, joints = robotiq_2f85_linkage(env.model)
    expected = BUILTIN_2F85_TRAJECTORY if iiwa14.is_builtin else ROBOTIQ_2F85_TRAJECTORY
    assert table is expected and arm.gripper.kinematic_table.shape == expected.shape
    names = [env.model.joint(int(j)).name for j in arm.gripper.mechanism_joint_ids]
    assert names == [f"gripper/{j}" for j in joints]
    # a model without any 2F-85 joints gets the Menagerie table (and its missing names reported)
    assert robotiq_2f85_linkage(env.model, "other/")[0] is ROBOTIQ_2F85_TRAJECTORY


def test_kinematic_table_matches_physics_positions(iiwa_robotiq_can_scene):
    env, arm = iiwa_robotiq_can_scene
    g = arm.gripper
    for row in g.kinematic_table[::5]:
        g.set_kinematic_position(row[0])
        assert g.get_position() == pytest.approx(row[0], abs=1e-6)
        np.testing.assert_allclose(env.data.qpos[g.mechanism_qpos], row[1:])


def test_fix_grip_force_gives_constant_tendon_force(iiwa_robotiq_can_scene):
    env, _ = iiwa_robotiq_can_scene
    model = env.model
    aid = model.actuator("gripper/fingers_actuator").id
    fix_robotiq_grip_force(model, target_tendon_force=12.0)
    data = mujoco.MjData(model)
    for length in (0.1, 0.5, 0.78):
        data.ctrl[aid] = 255.0
        data.actuator_length[aid] = length
        force = model.actuator_gainprm[aid, 0] * 255.0 + model.actuator_biasprm[aid, 0]
        assert force == pytest.approx(12.0)
    assert model.actuator_gainprm[aid, 0] * 0.0 + model.actuator_biasprm[aid, 0] == -12.0
    with pytest.raises(ValueError, match="target_tendon_force"):
        fix_robotiq_grip_force(model, target_tendon_force=0.0)
    with pytest.raises(ValueError, match="prefix"):
        fix_robotiq_grip_force(model, prefix="nope/")


@pytest.mark.parametrize("physics", [True, False])
def test_grasp_lift_release(iiwa_robotiq_can_scene, physics):
    env, arm = iiwa_robotiq_can_scene
    gm = GraspManager(env.model, env.data)
    can = env.model.body("can").id
    with SimContext(env.model, env.data, {"iiwa": arm}, physics=physics, grasp_manager=gm) as ctx:
        assert ctx.arm("iiwa").grasp() == "can"
        z0 = env.data.xpos[can][2]
        assert ctx.execute(_raise_shoulder(arm)).success
        ctx.advance(0.5)
        lifted = env.data.xpos[can][2]
        assert lifted - z0 > 0.2
        assert ctx.verifiers["iiwa"].is_holding
        ctx.arm("iiwa").release()
        ctx.advance(0.5)
        assert not gm.is_grasped("can")
        assert env.data.xpos[can][2] < lifted - 0.15  # it fell


def test_empty_close_returns_none(iiwa_robotiq_can_scene):
    env, arm = iiwa_robotiq_can_scene
    adr = env.model.jnt_qposadr[env.model.joint("can_free").id]
    env.data.qpos[adr : adr + 3] = [1.5, 1.5, 0.0615]
    mujoco.mj_forward(env.model, env.data)
    with SimContext(env.model, env.data, {"iiwa": arm}, physics=True) as ctx:
        assert ctx.arm("iiwa").grasp() is None
        assert arm.gripper.get_position() > 0.9


def test_prefix_errors(iiwa_robotiq_can_scene):
    env, _ = iiwa_robotiq_can_scene
    with pytest.raises(ValueError, match="actuator"):
        RobotiqGripper(env.model, env.data, prefix="left_gripper/")

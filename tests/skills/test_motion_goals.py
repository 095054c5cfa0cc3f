"""Goals shared by the primitives and the behaviour-tree nodes, on the bundled Franka."""

import numpy as np
import pytest

from mj_manipulator.core.transforms import make_pose
from mj_manipulator.skills import motion_goals

SCENE = {"objects": {"can": 1}, "fixtures": {"yellow_tote": [[0.0, 0.45, 0.0]]}}


@pytest.fixture(scope="module")
def franka(model_source):
    from mj_manipulator.demos.franka_setup import build_franka_robot

    return build_franka_robot(SCENE, seed=0, model=model_source)


@pytest.fixture
def robot(franka):
    franka.reset(SCENE, seed=0)
    return franka


def test_speed_scaled_limits(robot):
    arm = robot.arms["franka"]
    full = arm.config.kinematic_limits
    assert motion_goals.speed_scaled_limits(arm, 1.0) is full
    half = motion_goals.speed_scaled_limits(arm, 0.5)
    np.testing.assert_allclose(half.velocity, 0.5 * np.asarray(full.velocity))
    np.testing.assert_allclose(half.acceleration, 0.5 * np.asarray(full.acceleration))


def test_first_valid_ik_respects_the_check(robot):
    arm = robot.arms["franka"]
    q_home = robot.home_configuration("franka")
    pose = arm.forward_kinematics(q_home)
    q = motion_goals.first_valid_ik(arm, lambda q: True, pose, q_home)
    assert q is not None
    np.testing.assert_allclose(arm.forward_kinematics(q), pose, atol=1e-6)
    assert motion_goals.first_valid_ik(arm, lambda q: False, pose, q_home) is None


def test_straight_line_path_moves_up(robot):
    arm = robot.arms["franka"]
    checker = robot.collision_checker("franka")
    result = motion_goals.straight_line_path(arm, checker.is_valid, [0, 0, 1], 0.05)
    assert result.success and result.path is not None
    start, end = (arm.forward_kinematics(q)[:3, 3] for q in result.path[[0, -1]])
    np.testing.assert_allclose(end - start, [0.0, 0.0, 0.05], atol=1e-4)


def test_verified_grasp_goals_are_reachable_and_sorted(robot):
    arm = robot.arms["franka"]
    checker = robot.collision_checker("franka")
    (can,) = robot.find_objects("can")
    candidates = robot.grasp_source.get_grasps(can, arm.gripper.hand_type)
    goals, reachable = motion_goals.verified_grasp_goals(
        arm,
        checker.is_valid,
        lambda k: (candidates[k % len(candidates)].tsr, candidates[k % len(candidates)].template),
        samples=16,
        max_goals=3,
        pregrasp_distance=0.08,
        rng=np.random.default_rng(0),
    )
    assert 1 <= len(goals) <= 3 and reachable >= len(goals)
    q_now = arm.get_joint_positions()
    costs = [np.linalg.norm(g.q_pregrasp - q_now) for g in goals]
    assert costs == sorted(costs)
    for goal in goals:
        np.testing.assert_allclose(
            goal.T_pregrasp, goal.T_grasp @ make_pose(translation=[0, 0, -0.08]), atol=1e-12
        )
        reached = arm.forward_kinematics(goal.approach[-1])
        np.testing.assert_allclose(reached, goal.T_grasp, atol=1e-4)
        assert goal.label


def test_placement_hand_tsrs_follow_the_object_in_hand(robot):
    arm = robot.arms["franka"]
    (can,) = robot.find_objects("can")
    T_object_ee = motion_goals.object_in_hand(robot.env, arm, can)
    np.testing.assert_allclose(
        robot.env.get_object_pose(can) @ T_object_ee, arm.get_ee_pose(), atol=1e-9
    )
    placements = robot.grasp_source.get_placements("yellow_tote_0", can)
    tsrs = motion_goals.placement_hand_tsrs(placements, T_object_ee)
    assert len(tsrs) == len(placements)
    T_hand = tsrs[0].sample(np.random.default_rng(1))
    assert placements[0].tsr.contains(T_hand @ np.linalg.inv(T_object_ee))

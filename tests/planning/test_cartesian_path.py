"""Straight-line EE paths through IK on the bundled Franka: accuracy, branch continuity, stops."""

import itertools

import numpy as np
import pytest

from mj_manipulator.collision.checker import CollisionChecker
from mj_manipulator.core.transforms import make_pose, pose_error, rotation_about, rotation_log
from mj_manipulator.planning.cartesian_path import (
    interpolate_poses,
    local_ik,
    plan_cartesian_path,
    translational_waypoints,
)

SCENE = {"objects": {"can": 1}}


@pytest.fixture(scope="module")
def franka(model_source):
    from mj_manipulator.demos.franka_setup import build_franka_robot

    return build_franka_robot(SCENE, seed=0, model=model_source)


@pytest.fixture
def arm(franka):
    franka.reset(SCENE, seed=0)
    return franka.arms["franka"]


def _distance_to_line(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of each point to the segment a-b (brute force projection)."""
    d = b - a
    t = np.clip((points - a) @ d / (d @ d), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * d), axis=1)


def test_every_sample_lies_on_the_straight_line(arm):
    start = arm.get_ee_pose()
    waypoints = translational_waypoints(start, [1.0, -0.5, 0.3], 0.12)
    result = plan_cartesian_path(arm, waypoints, step=0.004)
    assert result.success and result.fraction == 1.0
    poses = np.array([arm.forward_kinematics(q) for q in result.path])
    dist = _distance_to_line(poses[:, :3, 3], waypoints[0][:3, 3], waypoints[1][:3, 3])
    assert dist.max() < 1e-5
    # Orientation is held along a purely translational line.
    for T in poses:
        assert np.linalg.norm(rotation_log(T[:3, :3] @ start[:3, :3].T)) < 1e-4
    # Progress is monotonic, spaced by at most one step, and ends at the goal.
    direction = (waypoints[1][:3, 3] - waypoints[0][:3, 3]) / 0.12
    progress = (poses[:, :3, 3] - start[:3, 3]) @ direction
    assert np.all(np.diff(progress) > 0)
    assert np.diff(progress).max() <= 0.004 + 1e-6
    assert pose_error(poses[-1], waypoints[1])[0] < 1e-5


def test_samples_follow_a_rotating_line_with_slerp(arm):
    start = arm.get_ee_pose()
    end = make_pose(rotation_about([0, 0, 1], 0.4) @ start[:3, :3], start[:3, 3] + [0, 0.08, 0])
    result = plan_cartesian_path(arm, [start, end], step=0.005, angle_step=0.02)
    assert result.success
    poses = np.array([arm.forward_kinematics(q) for q in result.path])
    dist = _distance_to_line(poses[:, :3, 3], start[:3, 3], end[:3, 3])
    assert dist.max() < 1e-5
    # Each sample matches the interpolated pose it was solved for.
    for T, T_ref in zip(poses, result.poses, strict=True):
        dp, dr = pose_error(T, T_ref)
        assert dp < 1e-5 and dr < 1e-4
    angles = [np.linalg.norm(rotation_log(T[:3, :3] @ start[:3, :3].T)) for T in poses]
    assert np.all(np.diff(angles) > 0) and abs(angles[-1] - 0.4) < 1e-4


def test_no_ik_branch_switch_between_neighbours(arm):
    start = arm.get_ee_pose()
    waypoints = translational_waypoints(start, [0, 0, 1], 0.08)
    waypoints.append(make_pose(start[:3, :3], waypoints[-1][:3, 3] + [-0.1, 0.12, -0.1]))
    result = plan_cartesian_path(arm, waypoints, step=0.005)
    assert result.success
    jumps = np.abs(np.diff(result.path, axis=0)).max(axis=1)
    # 5 mm Cartesian steps map to small joint steps on one branch: far below max_joint_step.
    assert jumps.max() < 0.05
    lower, upper = arm.get_joint_limits()
    assert np.all(result.path >= lower) and np.all(result.path <= upper)


def test_branch_switch_guard_stops_the_path(arm, monkeypatch):
    start = arm.get_ee_pose()
    waypoints = translational_waypoints(start, [1, 0, 0], 0.05)
    import mj_manipulator.planning.cartesian_path as cp

    real = cp.local_ik
    calls = {"n": 0}

    def flipping(arm_, target, q_seed, **kw):
        calls["n"] += 1
        q = real(arm_, target, q_seed, **kw)
        if calls["n"] == 4 and q is not None:  # pretend the 4th solve lands on another branch
            q = q.copy()
            q[0] += 0.5
        return q

    monkeypatch.setattr(cp, "local_ik", flipping)
    result = plan_cartesian_path(arm, waypoints, step=0.005)
    assert not result.success and result.path is None
    assert "branch switch" in result.reason and "4/" in result.reason
    calls["n"] = 0
    partial = plan_cartesian_path(arm, waypoints, step=0.005, allow_partial=True)
    assert not partial.success
    n_segments = len(interpolate_poses(waypoints, 0.005, 0.02)) - 1
    assert len(partial.path) == 4 and partial.fraction == pytest.approx(3 / n_segments)


def test_collision_stops_the_line_and_partial_keeps_the_valid_prefix(franka, arm):
    checker = CollisionChecker.for_arm(arm, franka.grasp_manager)
    start = arm.get_ee_pose()
    waypoints = translational_waypoints(start, [0, 0, -1], 0.6)  # through the worktop
    full = plan_cartesian_path(arm, waypoints, is_valid=checker.is_valid)
    assert not full.success and full.path is None
    assert "collision" in full.reason
    partial = plan_cartesian_path(arm, waypoints, is_valid=checker.is_valid, allow_partial=True)
    assert not partial.success
    assert 0.0 < partial.fraction < 1.0
    assert all(checker.is_valid(q) for q in partial.path)
    n_dense = len(interpolate_poses(waypoints, 0.005, 0.02))
    assert partial.fraction == pytest.approx((len(partial.path) - 1) / (n_dense - 1))
    # The first pose beyond the prefix really collides.
    next_pose = interpolate_poses(waypoints, 0.005, 0.02)[len(partial.path)]
    q_next = local_ik(arm, next_pose, partial.path[-1])
    assert q_next is not None and not checker.is_valid(q_next)
    assert len(partial.poses) == len(partial.path)


def test_unreachable_line_reports_no_ik(arm):
    start = arm.get_ee_pose()
    waypoints = translational_waypoints(start, [1, 0, 0], 1.5)  # far outside the reach
    result = plan_cartesian_path(arm, waypoints, step=0.01)
    assert not result.success
    assert "no IK solution" in result.reason or "branch switch" in result.reason
    partial = plan_cartesian_path(arm, waypoints, step=0.01, allow_partial=True)
    assert partial.path is not None and 0.0 < partial.fraction < 1.0


def test_local_ik_stays_near_its_seed_and_fails_cleanly(arm):
    q0 = arm.get_joint_positions()
    T = arm.forward_kinematics(q0)
    T_near = make_pose(T[:3, :3], T[:3, 3] + [0.01, 0.0, -0.01])
    q = local_ik(arm, T_near, q0)
    assert q is not None
    assert pose_error(arm.forward_kinematics(q), T_near)[0] < 1e-6
    assert np.abs(q - q0).max() < 0.1
    far = make_pose(T[:3, :3], [3.0, 0.0, 0.5])
    assert local_ik(arm, far, q0) is None


def test_interpolation_spacing_and_endpoints():
    A = make_pose(np.eye(3), [0.0, 0.0, 0.0])
    B = make_pose(rotation_about([1, 0, 0], 0.3), [0.1, 0.0, 0.0])
    poses = interpolate_poses([A, B], step=0.01, angle_step=0.05)
    # The larger of ceil(0.1 / 0.01) = 10 and ceil(0.3 / 0.05) = 6 segments.
    assert len(poses) == 11
    np.testing.assert_allclose(poses[0], A)
    np.testing.assert_allclose(poses[-1], B, atol=1e-12)
    steps = [pose_error(a, b) for a, b in itertools.pairwise(poses)]
    assert max(dp for dp, _ in steps) <= 0.01 + 1e-12
    assert max(dr for _, dr in steps) <= 0.05 + 1e-9


def test_translational_waypoints_in_the_hand_frame():
    T = make_pose(rotation_about([1, 0, 0], np.pi), [0.5, 0.0, 0.4])  # z axis points down
    start, end = translational_waypoints(T, [0, 0, 2.0], 0.1, frame="hand")
    np.testing.assert_allclose(end[:3, 3], [0.5, 0.0, 0.3], atol=1e-12)
    np.testing.assert_allclose(end[:3, :3], T[:3, :3])
    np.testing.assert_allclose(start, T)


@pytest.mark.parametrize(
    ("direction", "distance", "frame", "match"),
    [
        ([0, 0, 0], 0.1, "world", "non-zero 3-vector"),
        ([1, 0], 0.1, "world", "non-zero 3-vector"),
        ([1, 0, np.nan], 0.1, "world", "non-zero 3-vector"),
        ([1, 0, 0], -0.1, "world", "distance"),
        ([1, 0, 0], 0.1, "tool", "frame"),
    ],
)
def test_translational_waypoints_rejects_bad_input(direction, distance, frame, match):
    with pytest.raises(ValueError, match=match):
        translational_waypoints(np.eye(4), direction, distance, frame=frame)


def test_plan_rejects_bad_input(arm):
    T = arm.get_ee_pose()
    with pytest.raises(ValueError, match="at least two"):
        plan_cartesian_path(arm, [T])
    with pytest.raises(ValueError, match=r"waypoints\[1\]"):
        plan_cartesian_path(arm, [T, np.eye(3)])
    with pytest.raises(ValueError, match="must be > 0"):
        plan_cartesian_path(arm, [T, T], step=0.0)
    with pytest.raises(ValueError, match="q"):
        plan_cartesian_path(arm, [T, T], q_start=np.zeros(3))

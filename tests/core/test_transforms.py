"""Rigid-transform helpers: validation, conversions, errors."""

import numpy as np
import pytest

from mj_manipulator.core.transforms import (
    make_pose,
    matrix_to_quat,
    pose_error,
    pose_from_pos_quat,
    pose_inverse,
    pose_to_pos_quat,
    quat_to_matrix,
    rotation_about,
    rotation_log,
    validate_pose,
    validate_rotation,
)


def _random_pose(rng):
    axis = rng.normal(size=3)
    return make_pose(rotation_about(axis, rng.uniform(-np.pi, np.pi)), rng.normal(size=3))


def test_validate_pose_accepts_rigid_and_rejects_others():
    T = validate_pose(np.eye(4).tolist())
    assert T.shape == (4, 4)
    with pytest.raises(ValueError, match="target must be a 4x4"):
        validate_pose(np.eye(3), "target")
    with pytest.raises(ValueError, match="NaN"):
        validate_pose(np.full((4, 4), np.nan))
    bad = np.eye(4)
    bad[0, 0] = 2.0
    with pytest.raises(ValueError, match="rotation"):
        validate_pose(bad)
    mirror = np.diag([1.0, 1.0, -1.0, 1.0])
    with pytest.raises(ValueError, match="rotation"):
        validate_pose(mirror)
    with pytest.raises(TypeError):
        validate_pose("pose")


def test_validate_rotation_accepts_proper_rotations_only():
    R = rotation_about([1.0, 2.0, 3.0], 0.7)
    np.testing.assert_array_equal(validate_rotation(R.tolist()), R)
    with pytest.raises(ValueError, match="object_rotation must be a proper rotation"):
        validate_rotation(np.diag([1.0, 1.0, -1.0]), "object_rotation")  # a mirror
    with pytest.raises(ValueError, match="rotation must be a proper rotation"):
        validate_rotation(2.0 * np.eye(3))
    with pytest.raises(ValueError, match=r"rotation must have shape \(3, 3\)"):
        validate_rotation(np.eye(4))


def test_inverse_and_quaternion_round_trips():
    rng = np.random.default_rng(0)
    for _ in range(50):
        T = _random_pose(rng)
        np.testing.assert_allclose(T @ pose_inverse(T), np.eye(4), atol=1e-12)
        pos, quat = pose_to_pos_quat(T)
        assert quat[0] >= 0
        np.testing.assert_allclose(pose_from_pos_quat(pos, quat), T, atol=1e-12)
        np.testing.assert_allclose(quat_to_matrix(matrix_to_quat(T[:3, :3])), T[:3, :3], atol=1e-12)


def test_rotation_log_matches_axis_angle():
    axis = np.array([0.0, 0.6, 0.8])
    v = rotation_log(rotation_about(axis, 0.7))
    np.testing.assert_allclose(v, 0.7 * axis, atol=1e-12)


def test_pose_error():
    A = make_pose(rotation_about([0, 0, 1], 0.3), [0, 0, 0])
    B = make_pose(rotation_about([0, 0, 1], 0.5), [0.3, 0.4, 0])
    dp, dr = pose_error(A, B)
    assert dp == pytest.approx(0.5)
    assert dr == pytest.approx(0.2)

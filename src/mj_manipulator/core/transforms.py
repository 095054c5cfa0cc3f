"""Rigid-transform helpers on 4x4 numpy arrays (MuJoCo quaternion order w, x, y, z)."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from mj_manipulator.core.validation import is_complex, real_array

_ROTATION_TOL = 1e-6
_INF = math.inf
_FLOAT64 = np.dtype(np.float64)


def _proper_rotation(
    a: float, b: float, c: float, d: float, e: float, f: float, g: float, h: float, i: float
) -> bool:
    """True when rows (a b c), (d e f) are orthonormal and (g h i) is their cross product."""
    tol = _ROTATION_TOL
    return (
        -tol <= a * a + b * b + c * c - 1.0 <= tol
        and -tol <= d * d + e * e + f * f - 1.0 <= tol
        and -tol <= a * d + b * e + c * f <= tol
        and -tol <= b * f - c * e - g <= tol
        and -tol <= c * d - a * f - h <= tol
        and -tol <= a * e - b * d - i <= tol
    )


def validate_pose(pose, name: str = "pose") -> np.ndarray:
    """Return ``pose`` as a float 4x4 rigid transform or raise naming ``name``.

    Checks shape, finiteness, the last row and a proper rotation (rows 0 and 1
    orthonormal and row 2 their cross product, to 1e-6), with scalar arithmetic so it
    costs about 2 µs: it sits at the entry of IK and planning calls that take tens of
    microseconds.
    """
    if type(pose) is np.ndarray and pose.dtype == _FLOAT64:
        T = pose
    else:
        if pose is None or isinstance(pose, (str, bytes)):
            raise TypeError(f"{name} must be a 4x4 array, got {type(pose).__name__}")
        if is_complex(pose, name):
            raise TypeError(f"{name} must be real, got a complex array")
        try:
            T = np.asarray(pose, dtype=float)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"{name} must be a 4x4 numeric array: {exc}") from exc
    if T.shape != (4, 4):
        raise ValueError(f"{name} must be a 4x4 homogeneous transform, got shape {T.shape}")
    (a, b, c, x), (d, e, f, y), (g, h, i, z), last = T.tolist()
    total = a + b + c + x + d + e + f + y + g + h + i + z + sum(last)
    if total != total or total in (_INF, -_INF):
        raise ValueError(f"{name} contains NaN or inf")
    if last != [0.0, 0.0, 0.0, 1.0]:
        raise ValueError(f"{name} last row must be [0, 0, 0, 1], got {last}")
    if not _proper_rotation(a, b, c, d, e, f, g, h, i):
        raise ValueError(f"{name} rotation block is not a proper rotation matrix")
    return T


def validate_rotation(rotation, name: str = "rotation") -> np.ndarray:
    """Return ``rotation`` as a float 3x3 proper rotation (to 1e-6) or raise naming ``name``."""
    R = real_array(rotation, name, shape=(3, 3))
    if not _proper_rotation(*R.ravel().tolist()):
        raise ValueError(f"{name} must be a proper rotation matrix (orthonormal, det +1)")
    return R


def make_pose(rotation=None, translation=None) -> np.ndarray:
    """Build a 4x4 transform from a 3x3 rotation (default identity) and a 3-vector."""
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = np.asarray(rotation, dtype=float).reshape(3, 3)
    if translation is not None:
        T[:3, 3] = np.asarray(translation, dtype=float).reshape(3)
    return T


def pose_inverse(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid transform, using the transpose of the rotation."""
    Ti = np.eye(4)
    R = T[:3, :3]
    Ti[:3, :3] = R.T
    Ti[:3, 3] = -R.T @ T[:3, 3]
    return Ti


def quat_to_matrix(quat) -> np.ndarray:
    """3x3 rotation matrix from a (w, x, y, z) quaternion (normalised first)."""
    q = np.asarray(quat, dtype=float).reshape(4)
    q = q / np.linalg.norm(q)
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, q)
    return m.reshape(3, 3)


def matrix_to_quat(R) -> np.ndarray:
    """(w, x, y, z) quaternion with w >= 0 from a 3x3 rotation matrix."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).reshape(9))
    if q[0] < 0:
        q = -q
    return q


def pose_from_pos_quat(pos, quat) -> np.ndarray:
    """4x4 transform from a position and a (w, x, y, z) quaternion."""
    return make_pose(quat_to_matrix(quat), pos)


def pose_to_pos_quat(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split a 4x4 transform into position and (w, x, y, z) quaternion."""
    return T[:3, 3].copy(), matrix_to_quat(T[:3, :3])


def skew(v: np.ndarray) -> np.ndarray:
    """3x3 cross-product matrix of a 3-vector: ``skew(a) @ b == cross(a, b)``."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rotation_about(axis, angle: float) -> np.ndarray:
    """3x3 rotation of ``angle`` radians about ``axis`` (normalised first)."""
    a = np.asarray(axis, dtype=float).reshape(3)
    quat = np.empty(4)
    mujoco.mju_axisAngle2Quat(quat, a / np.linalg.norm(a), float(angle))
    return quat_to_matrix(quat)


def rotation_from_vector(rotvec) -> np.ndarray:
    """3x3 rotation of a rotation vector (axis times angle in radians); inverse of rotation_log."""
    w = np.asarray(rotvec, dtype=float).reshape(3)
    angle = float(np.linalg.norm(w))
    return np.eye(3) if angle < 1e-12 else rotation_about(w / angle, angle)


def rotation_log(R: np.ndarray) -> np.ndarray:
    """Axis-angle vector (rotation vector) of a 3x3 rotation matrix."""
    q = matrix_to_quat(R)
    v = np.zeros(3)
    mujoco.mju_quat2Vel(v, q, 1.0)
    return v


def pose_error(T_current: np.ndarray, T_target: np.ndarray) -> tuple[float, float]:
    """Translation distance (m) and rotation angle (rad) between two poses."""
    dp = float(np.linalg.norm(T_target[:3, 3] - T_current[:3, 3]))
    R = T_current[:3, :3].T @ T_target[:3, :3]
    c = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    return dp, float(np.arccos(c))

"""Roll-pitch-yaw angles used by TSR bounds, and the closest rotation inside an angle box.

Convention: fixed-axis XYZ. A vector is rotated first by ``roll`` about the x axis,
then by ``pitch`` about the (fixed) y axis, then by ``yaw`` about the (fixed) z axis::

    R(roll, pitch, yaw) = Rz(yaw) @ Ry(pitch) @ Rx(roll)

Boxes with a free yaw (a yaw span of 2π, as for carrying something upright) have a
closed form (:func:`closest_rpy_free_yaw`); other boxes use coordinate ascent.
"""

from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * np.pi
_FULL_CIRCLE_TOL = 1e-9
# Trace gain below which the coordinate ascent counts as converged.
_ASCENT_TOL = 1e-14
_MAX_SWEEPS = 100
# A branch start this close to the query means the query's rotation is inside the box.
_INSIDE_ANGLE = 1e-12


def wrap_angle(angle):
    """Wrap an angle (or array of angles) into [-pi, pi)."""
    return (np.asarray(angle, dtype=float) + np.pi) % TWO_PI - np.pi


def rpy_to_matrix(rpy) -> np.ndarray:
    """Rotation matrix Rz(yaw) Ry(pitch) Rx(roll) for rpy of shape (..., 3) → (..., 3, 3)."""
    a = np.asarray(rpy, dtype=float)
    if a.shape[-1] != 3:
        raise ValueError(f"rpy must have a trailing dimension of 3, got shape {a.shape}")
    cr, sr = np.cos(a[..., 0]), np.sin(a[..., 0])
    cp, sp = np.cos(a[..., 1]), np.sin(a[..., 1])
    cy, sy = np.cos(a[..., 2]), np.sin(a[..., 2])
    R = np.empty((*a.shape[:-1], 3, 3))
    R[..., 0, 0] = cy * cp
    R[..., 0, 1] = cy * sp * sr - sy * cr
    R[..., 0, 2] = cy * sp * cr + sy * sr
    R[..., 1, 0] = sy * cp
    R[..., 1, 1] = sy * sp * sr + cy * cr
    R[..., 1, 2] = sy * sp * cr - cy * sr
    R[..., 2, 0] = -sp
    R[..., 2, 1] = cp * sr
    R[..., 2, 2] = cp * cr
    return R


def rpy_matrix(roll: float, pitch: float, yaw: float) -> list[list[float]]:
    """:func:`rpy_to_matrix` of one (roll, pitch, yaw), as nested lists (scalar arithmetic)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]


def matrix_to_rpy(R) -> np.ndarray:
    """One (roll, pitch, yaw) with pitch in [-pi/2, pi/2] and roll, yaw in [-pi, pi]."""
    return _rpy_branches(np.asarray(R, dtype=float))[0]


def _rpy_branches(R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Both RPY solutions of a rotation (they coincide up to a roll/yaw trade at gimbal lock)."""
    sp = -float(np.clip(R[2, 0], -1.0, 1.0))
    pitch = float(np.arcsin(sp))
    if np.hypot(R[2, 1], R[2, 2]) < 1e-12:
        # Gimbal lock: only roll - yaw (pitch = +pi/2) or roll + yaw (pitch = -pi/2) is defined.
        roll = 0.0
        yaw = float(np.arctan2(-R[0, 1], R[1, 1]))
    else:
        roll = float(np.arctan2(R[2, 1], R[2, 2]))
        yaw = float(np.arctan2(R[1, 0], R[0, 0]))
    first = np.array([roll, pitch, yaw])
    second = wrap_angle(np.array([roll + np.pi, np.pi - pitch, yaw + np.pi]))
    return first, second


def rotation_angle(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Geodesic angle (rad, in [0, pi]) between two rotation matrices.

    Uses atan2(sin, cos) of the relative rotation, accurate also for tiny angles (arccos of the
    trace loses half the digits there).
    """
    M = np.asarray(R_a, dtype=float).T @ np.asarray(R_b, dtype=float)
    s = 0.5 * np.sqrt(
        (M[2, 1] - M[1, 2]) ** 2 + (M[0, 2] - M[2, 0]) ** 2 + (M[1, 0] - M[0, 1]) ** 2
    )
    c = 0.5 * (M[0, 0] + M[1, 1] + M[2, 2] - 1.0)
    return float(np.arctan2(s, c))


def angle_in_interval(theta, lo: float, hi: float):
    """The angle of [lo, hi] closest on the circle to ``theta`` (scalar or array).

    Inside the interval (up to 2π shifts) ``theta`` itself is returned, shifted into [lo, hi];
    outside, the nearer end on the circle.
    """
    theta = np.asarray(theta, dtype=float)
    width = hi - lo
    delta = (theta - lo) % TWO_PI
    if width >= TWO_PI - _FULL_CIRCLE_TOL:
        out = lo + np.minimum(delta, width)
    else:
        nearer_hi = (delta - width) <= (TWO_PI - delta)
        out = np.where(delta <= width, lo + delta, np.where(nearer_hi, hi, lo))
    return float(out) if out.ndim == 0 else out


def _elementary(axis: int, angles: np.ndarray) -> np.ndarray:
    """Batch of elementary rotations about one coordinate axis, shape (n, 3, 3)."""
    c, s = np.cos(angles), np.sin(angles)
    R = np.zeros((angles.shape[0], 3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R[:, axis, axis] = 1.0
    R[:, i, i] = c
    R[:, j, j] = c
    R[:, i, j] = -s
    R[:, j, i] = s
    return R


def _best_single_angle(R_query: np.ndarray, rpy: np.ndarray, axis: int) -> np.ndarray:
    """Per row of ``rpy`` (n, 3): the angle for ``axis`` maximising trace(R_queryᵀ R(rpy)).

    With the other two angles held, trace(R_axis(θ) M) = kᵀMk + A cos θ + B sin θ where
    A = tr M − kᵀMk and B = tr([k]× M), so the optimum is θ* = atan2(B, A). Rows where the
    trace does not depend on θ keep their current angle.
    """
    Rx = _elementary(0, rpy[:, 0])
    Ry = _elementary(1, rpy[:, 1])
    Rz = _elementary(2, rpy[:, 2])
    if axis == 0:
        M = R_query.T @ Rz @ Ry
    elif axis == 1:
        M = Rx @ R_query.T @ Rz
    else:
        M = Ry @ Rx @ R_query.T
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    A = M[:, 0, 0] + M[:, 1, 1] + M[:, 2, 2] - M[:, axis, axis]
    B = M[:, i, j] - M[:, j, i]
    flat = np.hypot(A, B) < 1e-15
    return np.where(flat, rpy[:, axis], np.arctan2(B, A))


def _traces(R_query: np.ndarray, rpy: np.ndarray) -> np.ndarray:
    return np.einsum("ij,nij->n", R_query, rpy_to_matrix(rpy))


def _ascend(R_query: np.ndarray, rpy: np.ndarray, lo, hi, free) -> tuple[np.ndarray, np.ndarray]:
    """Batched coordinate ascent on trace(R_queryᵀ R(rpy)) over the free angles.

    Each step solves one angle exactly, so the trace never decreases. Rows stop once a sweep
    gains less than the tolerance (or after a fixed number of sweeps).
    """
    best = _traces(R_query, rpy)
    active = np.ones(rpy.shape[0], dtype=bool)
    for _ in range(_MAX_SWEEPS):
        sub = rpy[active]
        for axis in free:
            theta = _best_single_angle(R_query, sub, axis)
            sub[:, axis] = angle_in_interval(theta, lo[axis], hi[axis])
        trace = _traces(R_query, sub)
        gain = trace - best[active]
        rpy[active] = sub
        best[active] = np.maximum(best[active], trace)
        still = (gain >= _ASCENT_TOL) & (trace < 3.0 - 1e-15)
        idx = np.flatnonzero(active)
        active[idx[~still]] = False
        if not active.any():
            break
    return rpy, best


def closest_rpy_in_box(R_query, lo, hi) -> tuple[np.ndarray, float]:
    """RPY inside [lo, hi] whose rotation is closest (geodesic angle) to ``R_query``.

    Returns ``(rpy, angle)``. Exact in closed form when at most one angle is free or the yaw
    is free (:func:`closest_rpy_free_yaw`). Otherwise, with two or three free angles:
    coordinate ascent (each step exact) from both RPY readings of the query;
    if that does not reach the query itself, also from a 3-per-axis grid of the box, keeping the
    best local optimum (measured to match dense sampling; not a proof of global optimality).
    """
    R_query = np.asarray(R_query, dtype=float)
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    if hi[2] - lo[2] >= TWO_PI - _FULL_CIRCLE_TOL:
        return closest_rpy_free_yaw(R_query, lo, hi)
    free = [axis for axis in range(3) if hi[axis] > lo[axis]]
    if len(free) <= 1:
        rpy = lo.reshape(1, 3).copy()
        for axis in free:
            theta = _best_single_angle(R_query, rpy, axis)
            rpy[:, axis] = angle_in_interval(theta, lo[axis], hi[axis])
        return rpy[0], rotation_angle(R_query, rpy_to_matrix(rpy[0]))
    return closest_rpy_by_ascent(R_query, lo, hi, free)


def closest_rpy_by_ascent(R_query, lo, hi, free: list[int]) -> tuple[np.ndarray, float]:
    """:func:`closest_rpy_in_box` by coordinate ascent over the ``free`` axes (any box)."""
    branches = _branch_starts(R_query, lo, hi)
    angles = _angles(R_query, branches)
    if angles.min() <= _INSIDE_ANGLE:
        k = int(np.argmin(angles))
        return branches[k], float(angles[k])
    rpy, _ = _ascend(R_query, branches, lo, hi, free)
    grid_rpy, _ = _ascend(R_query, _grid_starts(lo, hi, free), lo, hi, free)
    rpy = np.vstack([rpy, grid_rpy])
    angles = _angles(R_query, rpy)
    k = int(np.argmin(angles))
    return rpy[k].copy(), float(angles[k])


def _angles(R_query: np.ndarray, rpy: np.ndarray) -> np.ndarray:
    """Geodesic angles between R_query and R(rpy) for each row, via atan2 (accurate near 0)."""
    M = np.einsum("ji,njk->nik", R_query, rpy_to_matrix(rpy))
    s = 0.5 * np.sqrt(
        (M[:, 2, 1] - M[:, 1, 2]) ** 2
        + (M[:, 0, 2] - M[:, 2, 0]) ** 2
        + (M[:, 1, 0] - M[:, 0, 1]) ** 2
    )
    c = 0.5 * (M[:, 0, 0] + M[:, 1, 1] + M[:, 2, 2] - 1.0)
    return np.arctan2(s, c)


def _branch_starts(R_query, lo, hi) -> np.ndarray:
    """Both RPY readings of the query, each angle pulled into its interval."""
    return np.array(
        [
            [angle_in_interval(branch[k], lo[k], hi[k]) for k in range(3)]
            for branch in _rpy_branches(R_query)
        ]
    )


def _grid_starts(lo, hi, free) -> np.ndarray:
    """A 3-per-free-axis grid inside the box (15 %, 50 %, 85 % of each interval)."""
    fractions = np.array([0.15, 0.5, 0.85])
    mesh = np.meshgrid(*[fractions] * len(free), indexing="ij")
    grid = np.stack([m.ravel() for m in mesh], axis=1)
    starts = np.tile(lo, (grid.shape[0], 1))
    for col, axis in enumerate(free):
        starts[:, axis] = lo[axis] + grid[:, col] * (hi[axis] - lo[axis])
    return starts


# ---------------------------------------------------------------------- free yaw
def _interval_angle(theta: float, lo: float, hi: float) -> float:
    """Scalar :func:`angle_in_interval` (the nearest angle of [lo, hi] on the circle)."""
    width = hi - lo
    delta = (theta - lo) % TWO_PI
    if width >= TWO_PI - _FULL_CIRCLE_TOL:
        return lo + min(delta, width)
    if delta <= width:
        return lo + delta
    return hi if delta - width <= TWO_PI - delta else lo


def closest_rpy_free_yaw(R_query, lo, hi) -> tuple[np.ndarray, float]:
    """:func:`closest_rpy_in_box` for a box whose yaw span is a full circle, in closed form.

    With the query's unit quaternion ``(w, x, y, z)`` and half angles of roll and pitch,
    the best yaw for given roll ``r`` and pitch ``p`` leaves a squared quaternion product

        F(r, p) = 1/2 + cos p · (a/2 · cos r + b sin r) + c sin p,
        a = w² + z² - x² - y²,  b = wx + yz,  c = wy - xz,

    and the geodesic angle is ``2 acos(sqrt(F))`` (computed from the two quaternions). For
    a fixed roll the best pitch in its interval, and for a fixed pitch the best roll, are
    the interval angles nearest (on the circle) to ``atan2(c, g(r))`` and to
    ``atan2(b, a/2)`` (or that plus π when ``cos p < 0``), where ``g(r) = a/2 · cos r +
    b sin r``. The maximum over the box is at an interior critical point or on an edge, so
    it is among: each roll bound and the two roll critical angles with their best pitch,
    and each pitch bound (and ±π/2 inside the interval) with its best roll. The yaw is
    then ``2 atan2(β, α)`` with α, β the two components of that product. All of it is
    scalar arithmetic: about 20 µs, against 2 ms for the coordinate ascent it replaces.
    """
    rows = np.asarray(R_query, dtype=float).tolist()
    lo_, hi_ = np.asarray(lo, dtype=float).tolist(), np.asarray(hi, dtype=float).tolist()
    roll, pitch, yaw, angle = free_yaw_rpy(rows, lo_[0], hi_[0], lo_[1], hi_[1], lo_[2], hi_[2])
    return np.array([roll, pitch, yaw]), angle


def free_yaw_rpy(
    rows: list[list[float]],
    r_lo: float,
    r_hi: float,
    p_lo: float,
    p_hi: float,
    y_lo: float,
    y_hi: float,
) -> tuple[float, float, float, float]:
    """:func:`closest_rpy_free_yaw` on floats: ``(roll, pitch, yaw, angle)`` for a rotation
    given as three rows, roll in [r_lo, r_hi], pitch in [p_lo, p_hi], yaw from y_lo (a
    full circle)."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rows
    w, x, y, z = _quaternion(r00, r01, r02, r10, r11, r12, r20, r21, r22)
    a2 = 0.5 * (w * w + z * z - x * x - y * y)
    b = w * x + y * z
    c = w * y - x * z
    r0 = math.atan2(b, a2)
    cos, sin, atan2 = math.cos, math.sin, math.atan2
    candidates = []
    for r in (
        r_lo,
        r_hi,
        _interval_angle(r0, r_lo, r_hi),
        _interval_angle(r0 + math.pi, r_lo, r_hi),
    ):
        candidates.append((r, _interval_angle(atan2(c, a2 * cos(r) + b * sin(r)), p_lo, p_hi)))
    for p in (p_lo, p_hi, 0.5 * math.pi, -0.5 * math.pi):
        if p in (p_lo, p_hi) or p_lo < p < p_hi:
            candidates.append(
                (_interval_angle(r0 if cos(p) >= 0.0 else r0 + math.pi, r_lo, r_hi), p)
            )
    best, roll, pitch = -1.0, r_lo, p_lo
    for r, p in candidates:
        f = cos(p) * (a2 * cos(r) + b * sin(r)) + c * sin(p)
        if f > best:
            best, roll, pitch = f, r, p
    cr, sr = cos(0.5 * roll), sin(0.5 * roll)
    cp, sp = cos(0.5 * pitch), sin(0.5 * pitch)
    sw, sx, sy, sz = cp * cr, cp * sr, sp * cr, -sp * sr
    alpha = w * sw + x * sx + y * sy + z * sz
    beta = z * sw + y * sx - x * sy - w * sz
    yaw = _interval_angle(2.0 * atan2(beta, alpha), y_lo, y_hi)
    cz, sz_ = cos(0.5 * yaw), sin(0.5 * yaw)  # R(rpy) = Rz(yaw) S: qz(yaw) ⊗ s
    best_q = (cz * sw - sz_ * sz, cz * sx - sz_ * sy, cz * sy + sz_ * sx, cz * sz + sz_ * sw)
    return roll, pitch, yaw, _angle_between((w, x, y, z), best_q)


def _quaternion(r00, r01, r02, r10, r11, r12, r20, r21, r22) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method)."""
    trace = r00 + r11 + r22
    if trace > 0.0:
        s = 2.0 * math.sqrt(trace + 1.0)
        return 0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s
    if r00 > r11 and r00 > r22:
        s = 2.0 * math.sqrt(1.0 + r00 - r11 - r22)
        return (r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s
    if r11 > r22:
        s = 2.0 * math.sqrt(1.0 + r11 - r00 - r22)
        return (r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s
    s = 2.0 * math.sqrt(1.0 + r22 - r00 - r11)
    return (r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s


def _angle_between(q: tuple[float, ...], r: tuple[float, ...]) -> float:
    """Geodesic angle between the rotations of unit quaternions ``q`` and ``r``.

    ``4 atan2(|q - r|, |q + r|)`` with ``r`` turned to the hemisphere of ``q``: the
    chord form stays accurate for tiny angles.
    """
    if sum(u * v for u, v in zip(q, r, strict=True)) < 0.0:
        r = tuple(-v for v in r)
    minus = math.sqrt(sum((u - v) ** 2 for u, v in zip(q, r, strict=True)))
    plus = math.sqrt(sum((u + v) ** 2 for u, v in zip(q, r, strict=True)))
    return 4.0 * math.atan2(minus, plus)

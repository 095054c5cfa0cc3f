"""Task Space Regions (Berenson, Srinivasa, Kuffner 2011): sets of end-effector poses.

A TSR is three things:

* ``T0_w``: pose of the TSR frame ``w`` in the world,
* ``Tw_e``: pose of the end effector in ``w`` when the displacement is zero,
* ``Bw``: a 6x2 array of [lower, upper] bounds on a displacement
  ``(x, y, z, roll, pitch, yaw)`` of ``w``, expressed in ``w``.

A displacement ``d`` gives the end-effector pose ``T0_w @ D(d) @ Tw_e`` with
``D(d) = [[R(roll, pitch, yaw), (x, y, z)], [0, 1]]`` and ``R = Rz(yaw) Ry(pitch) Rx(roll)``
(fixed-axis XYZ, see :mod:`mj_manipulator.tsr.rpy`). The TSR is the set of these poses for every
``d`` inside ``Bw``. Angle bounds may exceed [-π, π]; a span of 2π or more is a full circle.

Distance metric. An end-effector pose ``T`` carries the TSR frame along rigidly: its
displacement is ``D_T = T0_w⁻¹ @ T @ Tw_e⁻¹``. The distance between two poses is::

    ‖t(D_a) − t(D_b)‖ + rotation_weight · ∠(R_a, R_b)

(translation in metres of the carried TSR-frame origin, plus the geodesic angle between the
rotations, in radians; the angle is the same for end-effector and displaced frames). When
``Tw_e`` has no translation the first term is simply the end-effector position error. Because
the set is a product of a translation box and an angle box, the closest pose splits into a
clamp of the translation and a closest rotation in the angle box, and the closest pose does not
depend on ``rotation_weight``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from mj_manipulator.core.transforms import pose_inverse, validate_pose
from mj_manipulator.core.validation import integer, non_negative, real_array
from mj_manipulator.core.validation import seed as check_seed
from mj_manipulator.tsr.rpy import closest_rpy_in_box, free_yaw_rpy, rpy_matrix, rpy_to_matrix

__all__ = ["TSR", "as_generator", "validate_bounds"]


def as_generator(rng: np.random.Generator | int | None) -> np.random.Generator:
    """A numpy Generator from a Generator (returned as is), an integer seed, or None (fresh)."""
    if isinstance(rng, np.random.Generator):
        return rng
    return np.random.default_rng(check_seed(rng, "rng"))


def validate_bounds(Bw, name: str = "Bw") -> np.ndarray:
    """Return ``Bw`` as a float 6x2 array of [lower, upper] rows or raise ValueError."""
    try:
        B = real_array(Bw, name, shape=(6, 2)).copy()
    except ValueError as exc:
        raise ValueError(f"{exc} (rows [x, y, z, roll, pitch, yaw] of [lower, upper])") from None
    bad = np.flatnonzero(B[:, 0] > B[:, 1])
    if bad.size:
        raise ValueError(f"{name} rows {bad.tolist()} have lower bound > upper bound")
    return B


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _as_pose_array(T, name: str) -> np.ndarray:
    """Cheap shape check for hot paths (full rigid-transform validation happens at construction)."""
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4):
        raise ValueError(f"{name} must be a 4x4 homogeneous transform, got shape {T.shape}")
    return T


class TSR:
    """A Task Space Region: the end-effector poses ``T0_w @ D(d) @ Tw_e`` for ``d`` in ``Bw``."""

    __slots__ = ("_Bw", "_T0_w", "_T0_w_inv", "_Tw_e", "_Tw_e_inv", "_bounds")

    def __init__(self, T0_w=None, Tw_e=None, Bw=None):
        self._T0_w = _readonly(validate_pose(np.eye(4) if T0_w is None else T0_w, "T0_w"))
        self._Tw_e = _readonly(validate_pose(np.eye(4) if Tw_e is None else Tw_e, "Tw_e"))
        self._Bw = _readonly(validate_bounds(np.zeros((6, 2)) if Bw is None else Bw))
        self._T0_w_inv = _readonly(pose_inverse(self._T0_w))
        self._Tw_e_inv = _readonly(pose_inverse(self._Tw_e))
        # the bounds as floats for nearest(): translation lower/upper, angle lower/upper
        B = self._Bw
        free_yaw = B[5, 1] - B[5, 0] >= 2.0 * math.pi - 1e-9
        self._bounds = (B[:3, 0].tolist(), B[:3, 1].tolist(), B[3:, 0].copy(), B[3:, 1].copy(),
                        B[3:].ravel().tolist() if free_yaw else None)  # fmt: skip

    # ------------------------------------------------------------------ construction helpers
    @classmethod
    def from_pose(cls, pose_world) -> TSR:
        """A point TSR holding exactly one end-effector pose."""
        return cls(T0_w=pose_world, Tw_e=np.eye(4), Bw=np.zeros((6, 2)))

    @property
    def T0_w(self) -> np.ndarray:
        """Pose of the TSR frame in the world (read-only 4x4)."""
        return self._T0_w

    @property
    def Tw_e(self) -> np.ndarray:
        """End-effector pose in the TSR frame at zero displacement (read-only 4x4)."""
        return self._Tw_e

    @property
    def Bw(self) -> np.ndarray:
        """Displacement bounds, rows [x, y, z, roll, pitch, yaw], columns [lower, upper]."""
        return self._Bw

    @property
    def free_dimensions(self) -> np.ndarray:
        """Boolean mask of the six displacement coordinates that have a non-zero range."""
        return self._Bw[:, 1] > self._Bw[:, 0]

    def __repr__(self) -> str:
        free = "".join(c if f else "-" for c, f in zip("xyzRPY", self.free_dimensions, strict=True))
        return f"TSR(origin={np.round(self._T0_w[:3, 3], 4).tolist()}, free={free})"

    # ------------------------------------------------------------------ poses from displacements
    def pose_at(self, bw_point) -> np.ndarray:
        """End-effector pose in the world for one displacement ``(x, y, z, roll, pitch, yaw)``."""
        d = np.asarray(bw_point, dtype=float)
        if d.shape != (6,):
            raise ValueError(f"bw_point must have shape (6,), got {d.shape}")
        D = np.eye(4)
        D[:3, :3] = rpy_to_matrix(d[3:])
        D[:3, 3] = d[:3]
        return self._T0_w @ D @ self._Tw_e

    def poses_at(self, bw_points) -> np.ndarray:
        """End-effector poses (n, 4, 4) for displacements of shape (n, 6)."""
        d = np.asarray(bw_points, dtype=float)
        if d.ndim != 2 or d.shape[1] != 6:
            raise ValueError(f"bw_points must have shape (n, 6), got {d.shape}")
        D = np.zeros((d.shape[0], 4, 4))
        D[:, :3, :3] = rpy_to_matrix(d[:, 3:])
        D[:, :3, 3] = d[:, :3]
        D[:, 3, 3] = 1.0
        return self._T0_w @ D @ self._Tw_e

    # ------------------------------------------------------------------ sampling
    def sample_bw(self, rng: np.random.Generator | int | None = None) -> np.ndarray:
        """One displacement drawn uniformly from the bounds box."""
        rng = as_generator(rng)
        lo, hi = self._Bw[:, 0], self._Bw[:, 1]
        return lo + (hi - lo) * rng.random(6)

    def sample(self, rng: np.random.Generator | int | None = None) -> np.ndarray:
        """One end-effector pose (4x4, world) with a displacement uniform in ``Bw``.

        ``rng`` is a seeded ``numpy.random.Generator`` (or an int seed); the same seed gives the
        same samples. None draws from fresh OS entropy.
        """
        return self.pose_at(self.sample_bw(rng))

    def sample_batch(self, rng: np.random.Generator | int | None, n: int) -> np.ndarray:
        """``n`` end-effector poses, shape (n, 4, 4), displacements uniform in ``Bw``."""
        n = integer(n, "n", minimum=0)
        rng = as_generator(rng)
        lo, hi = self._Bw[:, 0], self._Bw[:, 1]
        return self.poses_at(lo + (hi - lo) * rng.random((n, 6)))

    # ------------------------------------------------------------------ distance and projection
    def displacement(self, pose_world) -> np.ndarray:
        """The TSR-frame displacement ``T0_w⁻¹ @ pose @ Tw_e⁻¹`` (4x4) carried by a pose."""
        T = _as_pose_array(pose_world, "pose_world")
        return self._T0_w_inv @ T @ self._Tw_e_inv

    def closest_bw(self, pose_world) -> tuple[np.ndarray, float, float]:
        """Closest displacement in ``Bw`` to a pose: ``(bw_point, translation_m, angle_rad)``.

        ``translation_m`` and ``angle_rad`` are the two terms of the distance metric.
        """
        D = self.displacement(pose_world)
        lo, hi = self._Bw[:, 0], self._Bw[:, 1]
        t = np.clip(D[:3, 3], lo[:3], hi[:3])
        translation = float(np.linalg.norm(D[:3, 3] - t))
        rpy, angle = closest_rpy_in_box(D[:3, :3], lo[3:], hi[3:])
        return np.concatenate([t, rpy]), translation, angle

    def distance(self, pose_world, rotation_weight: float = 1.0) -> tuple[float, np.ndarray]:
        """Distance from an end-effector pose to the set, and the closest displacement.

        Returns ``(distance, bw_point)``: ``distance = translation + rotation_weight · angle``
        (see the module docstring for the metric) and ``bw_point`` the 6-vector in ``Bw`` of the
        closest pose (``pose_at(bw_point)`` is that pose).
        """
        rotation_weight = non_negative(rotation_weight, "rotation_weight (m/rad)")
        bw, translation, angle = self.closest_bw(pose_world)
        return translation + rotation_weight * angle, bw

    def contains(self, pose_world, tol: float = 1e-6, rotation_weight: float = 1.0) -> bool:
        """True when the pose's distance to the set is at most ``tol``."""
        return self.distance(pose_world, rotation_weight)[0] <= tol

    def nearest(self, pose_world: np.ndarray) -> tuple[float, np.ndarray]:
        """``(distance, closest pose)`` with rotation weight 1, for hot loops (projection).

        The same as :meth:`distance` and :meth:`closest_pose` together, with scalar
        arithmetic where numpy's per-call cost would dominate; ``pose_world`` must be a
        float 4x4 array (not validated).
        """
        D = self._T0_w_inv @ pose_world @ self._Tw_e_inv
        t_lo, t_hi, a_lo, a_hi, free_yaw = self._bounds
        (a, b, c, x), (d, e, f, y), (g, h, i, z), _ = D.tolist()
        cx = min(max(x, t_lo[0]), t_hi[0])
        cy = min(max(y, t_lo[1]), t_hi[1])
        cz = min(max(z, t_lo[2]), t_hi[2])
        translation = math.sqrt((x - cx) ** 2 + (y - cy) ** 2 + (z - cz) ** 2)
        if free_yaw is not None:
            r_lo, r_hi, p_lo, p_hi, y_lo, y_hi = free_yaw
            rows = [[a, b, c], [d, e, f], [g, h, i]]
            roll, pitch, yaw, angle = free_yaw_rpy(rows, r_lo, r_hi, p_lo, p_hi, y_lo, y_hi)
        else:
            rpy, angle = closest_rpy_in_box(D[:3, :3], a_lo, a_hi)
            roll, pitch, yaw = rpy.tolist()
        closest = np.empty((4, 4))
        closest[:3, :3] = rpy_matrix(roll, pitch, yaw)
        closest[:3, 3] = (cx, cy, cz)
        closest[3] = (0.0, 0.0, 0.0, 1.0)
        return translation + angle, self._T0_w @ closest @ self._Tw_e

    def closest_pose(self, pose_world) -> np.ndarray:
        """The pose inside the TSR closest to ``pose_world`` under the TSR metric."""
        return self.pose_at(self.closest_bw(pose_world)[0])

    project = closest_pose

    # ------------------------------------------------------------------ transforms
    def transformed(self, T_new_old) -> TSR:
        """The same region seen after applying ``T_new_old`` on the left (e.g. moving its frame)."""
        return TSR(validate_pose(T_new_old, "T_new_old") @ self._T0_w, self._Tw_e, self._Bw)

    def with_end_effector_offset(self, T_e_f) -> TSR:
        """The region of frame ``f`` rigidly attached to the end effector at ``T_e_f``."""
        return TSR(self._T0_w, self._Tw_e @ validate_pose(T_e_f, "T_e_f"), self._Bw)

    # ------------------------------------------------------------------ serialisation
    def to_dict(self) -> dict[str, Any]:
        """Plain-list dictionary (JSON/YAML friendly)."""
        return {"T0_w": self._T0_w.tolist(), "Tw_e": self._Tw_e.tolist(), "Bw": self._Bw.tolist()}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> TSR:
        """Inverse of :meth:`to_dict`."""
        if not isinstance(data, Mapping):
            raise TypeError(f"data must be a mapping (T0_w, Tw_e, Bw), got {type(data).__name__}")
        missing = [k for k in ("T0_w", "Tw_e", "Bw") if k not in data]
        if missing:
            raise ValueError(f"data is missing keys {missing}")
        return cls(data["T0_w"], data["Tw_e"], data["Bw"])

"""Joint-space geometry: limits, sampling, and shortest-angle arithmetic for continuous joints."""

from __future__ import annotations

import numpy as np

_TWO_PI = 2.0 * np.pi


class JointSpace:
    """Box-bounded joint space where joints flagged ``continuous`` wrap around at ±π.

    Differences, distances and interpolation take the shortest angular route on continuous
    joints; sampling draws continuous joints uniformly in [-π, π).
    """

    def __init__(self, lower, upper, continuous=None) -> None:
        lower = np.asarray(lower, dtype=float)
        upper = np.asarray(upper, dtype=float)
        if lower.ndim != 1 or lower.shape != upper.shape:
            raise ValueError(
                f"lower and upper must be 1-D arrays of equal length, got {lower.shape} and "
                f"{upper.shape}"
            )
        if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
            raise ValueError("lower and upper must be finite")
        if np.any(upper < lower):
            raise ValueError(f"upper must be >= lower, got lower={lower}, upper={upper}")
        if continuous is None:
            continuous = np.zeros(lower.shape[0], dtype=bool)
        continuous = np.asarray(continuous, dtype=bool)
        if continuous.shape != lower.shape:
            raise ValueError(f"continuous must have shape {lower.shape}, got {continuous.shape}")
        self.lower = lower
        self.upper = upper
        self.continuous = continuous
        self.any_continuous = bool(np.any(continuous))
        self._sample_low = np.where(continuous, -np.pi, lower)
        self._sample_span = np.where(continuous, _TWO_PI, upper - lower)

    @classmethod
    def for_arm(cls, arm) -> JointSpace:
        """The joint space of an :class:`~mj_manipulator.model.arm.Arm` (limits and continuity)."""
        lower, upper = arm.get_joint_limits()
        return cls(lower, upper, np.asarray(arm.is_continuous, dtype=bool))

    @property
    def dof(self) -> int:
        """Number of joints."""
        return int(self.lower.shape[0])

    def difference(self, q_from: np.ndarray, q_to: np.ndarray) -> np.ndarray:
        """``q_to - q_from`` with continuous joints wrapped into [-π, π); broadcasts over rows."""
        d = np.subtract(q_to, q_from)
        if self.any_continuous:
            wrapped = np.mod(d + np.pi, _TWO_PI) - np.pi
            d = np.where(self.continuous, wrapped, d)
        return d

    def distance(self, q_a: np.ndarray, q_b: np.ndarray) -> float:
        """Euclidean joint-space distance along the shortest route."""
        d = self.difference(q_a, q_b)
        return float(np.sqrt(d @ d))

    def distances(self, qs: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Distances from every row of ``qs`` to ``q``."""
        d = self.difference(qs, q)
        return np.sqrt(np.einsum("ij,ij->i", d, d))

    def interpolate(self, q_from: np.ndarray, q_to: np.ndarray, t) -> np.ndarray:
        """Points on the shortest segment; ``t`` may be a scalar or a 1-D array (one row each)."""
        d = self.difference(q_from, q_to)
        t = np.asarray(t, dtype=float)
        if t.ndim == 0:
            return q_from + t * d
        return q_from[None, :] + t[:, None] * d[None, :]

    def steer(
        self, q_from: np.ndarray, q_to: np.ndarray, max_step: float
    ) -> tuple[np.ndarray, bool]:
        """Move from ``q_from`` toward ``q_to`` by at most ``max_step``; True when it got there."""
        d = self.difference(q_from, q_to)
        n = float(np.sqrt(d @ d))
        if n <= max_step:
            return q_from + d, True
        return q_from + d * (max_step / n), False

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """Uniform random configuration inside the limits."""
        return self._sample_low + rng.random(self.dof) * self._sample_span

    def within_limits(self, q: np.ndarray, tol: float = 1e-9) -> bool:
        """True when the non-continuous joints of ``q`` lie inside the limits (widened by tol)."""
        inside = (q >= self.lower - tol) & (q <= self.upper + tol)
        return bool(np.all(inside | self.continuous))

    def wrap(self, q: np.ndarray) -> np.ndarray:
        """``q`` with continuous joints mapped into [-π, π)."""
        if not self.any_continuous:
            return np.array(q, dtype=float)
        wrapped = np.mod(np.asarray(q, dtype=float) + np.pi, _TWO_PI) - np.pi
        return np.where(self.continuous, wrapped, q)

    def unwrap_path(self, path: np.ndarray) -> np.ndarray:
        """Rewrite a path so each waypoint follows the previous by the shortest difference."""
        path = np.array(path, dtype=float)
        if not self.any_continuous or len(path) < 2:
            return path
        steps = self.difference(path[:-1], path[1:])
        out = np.empty_like(path)
        out[0] = path[0]
        out[1:] = path[0] + np.cumsum(steps, axis=0)
        return out

    def path_length(self, path: np.ndarray) -> float:
        """Sum of joint-space segment lengths of an (N, dof) path."""
        if len(path) < 2:
            return 0.0
        d = self.difference(path[:-1], path[1:])
        return float(np.sum(np.sqrt(np.einsum("ij,ij->i", d, d))))

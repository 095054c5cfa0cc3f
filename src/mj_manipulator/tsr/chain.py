"""TSR chains: regions built from several TSRs, each one relative to the end of the previous one.

For links ``L1 … Ln`` with displacements ``d1 … dn`` the end-effector pose is::

    T = (T0_w¹ D(d1) Tw_e¹) @ (T0_w² D(d2) Tw_e²) @ … @ (T0_wⁿ D(dn) Tw_eⁿ)

so the first link's ``T0_w`` is in the world and every later ``T0_w`` is expressed in the
previous link's end frame. Example: a door handle (link 1: rotation about the hinge, link 2:
grasp freedoms around the handle).

Distance uses the metric of :mod:`mj_manipulator.tsr.core` with the last link's TSR frame as
the carried frame. For a fixed prefix the last link is solved in closed form; the free
coordinates of the earlier links are searched numerically (one free coordinate: grid plus
golden section; more: multi-start compass search), so a chain's distance is a local optimum,
not a certified global one.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from mj_manipulator.core.transforms import pose_inverse
from mj_manipulator.core.validation import integer, non_negative
from mj_manipulator.tsr.core import TSR, _as_pose_array, as_generator
from mj_manipulator.tsr.rpy import closest_rpy_in_box

__all__ = ["TSRChain"]

_SEARCH_SEED = 20110101  # fixed: chain distances must not depend on global random state
_N_RANDOM_STARTS = 24
_N_REFINED = 3
_MIN_STEP = 1e-9
_MAX_EVALUATIONS = 3000


class TSRChain:
    """A sequence of TSRs composed left to right; each link is relative to the previous end."""

    __slots__ = ("_links",)

    def __init__(self, tsrs: Sequence[TSR]):
        if isinstance(tsrs, TSR):
            tsrs = [tsrs]
        links = list(tsrs)
        if not links:
            raise ValueError("tsrs must hold at least one TSR")
        for i, link in enumerate(links):
            if not isinstance(link, TSR):
                raise TypeError(f"tsrs[{i}] must be a TSR, got {type(link).__name__}")
        self._links = tuple(links)

    @property
    def tsrs(self) -> tuple[TSR, ...]:
        """The links, first (world-relative) to last."""
        return self._links

    def __len__(self) -> int:
        return len(self._links)

    def __repr__(self) -> str:
        return f"TSRChain({list(self._links)!r})"

    # ------------------------------------------------------------------ poses
    def pose_at(self, bw_points) -> np.ndarray:
        """End-effector pose for one displacement per link, ``bw_points`` of shape (n_links, 6)."""
        d = np.asarray(bw_points, dtype=float)
        if d.shape != (len(self._links), 6):
            raise ValueError(f"bw_points must have shape ({len(self._links)}, 6), got {d.shape}")
        T = np.eye(4)
        for link, row in zip(self._links, d, strict=True):
            T = T @ link.pose_at(row)
        return T

    def sample_bw(self, rng: np.random.Generator | int | None = None) -> np.ndarray:
        """One displacement per link, each uniform in its bounds, shape (n_links, 6)."""
        rng = as_generator(rng)
        return np.array([link.sample_bw(rng) for link in self._links])

    def sample(self, rng: np.random.Generator | int | None = None) -> np.ndarray:
        """One end-effector pose (4x4, world); same seed, same samples."""
        return self.pose_at(self.sample_bw(rng))

    def sample_batch(self, rng: np.random.Generator | int | None, n: int) -> np.ndarray:
        """``n`` end-effector poses, shape (n, 4, 4)."""
        n = integer(n, "n", minimum=0)
        rng = as_generator(rng)
        T = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
        for link in self._links:
            T = T @ link.sample_batch(rng, n)
        return T

    # ------------------------------------------------------------------ distance
    def _prefix_free(self) -> list[tuple[int, int]]:
        return [
            (i, k)
            for i, link in enumerate(self._links[:-1])
            for k in range(6)
            if link.Bw[k, 1] > link.Bw[k, 0]
        ]

    def _prefix_points(self, free: list[tuple[int, int]], u: np.ndarray) -> np.ndarray:
        d = np.array([link.Bw[:, 0] for link in self._links[:-1]]).reshape(-1, 6)
        for (i, k), frac in zip(free, u, strict=True):
            lo, hi = self._links[i].Bw[k]
            d[i, k] = lo + frac * (hi - lo)
        return d

    def _solve_last(self, T: np.ndarray, prefix: np.ndarray, w: float):
        """Closed-form closest displacement of the last link for a fixed prefix."""
        P = np.eye(4)
        for link, row in zip(self._links[:-1], prefix, strict=True):
            P = P @ link.pose_at(row)
        last = self._links[-1]
        D = pose_inverse(P @ last.T0_w) @ T @ pose_inverse(last.Tw_e)
        lo, hi = last.Bw[:, 0], last.Bw[:, 1]
        t = np.clip(D[:3, 3], lo[:3], hi[:3])
        rpy, angle = closest_rpy_in_box(D[:3, :3], lo[3:], hi[3:])
        value = float(np.linalg.norm(D[:3, 3] - t)) + w * angle
        return value, np.concatenate([t, rpy])

    def distance(self, pose_world, rotation_weight: float = 1.0) -> tuple[float, np.ndarray]:
        """Distance from a pose to the chain's set and the closest displacements (n_links, 6).

        The metric is translation of the last link's carried TSR frame plus
        ``rotation_weight`` times the geodesic angle.
        """
        w = non_negative(rotation_weight, "rotation_weight (m/rad)")
        T = _as_pose_array(pose_world, "pose_world")
        free = self._prefix_free()

        def evaluate(u: np.ndarray):
            prefix = self._prefix_points(free, u)
            value, last = self._solve_last(T, prefix, w)
            return value, np.vstack([prefix, last[None, :]])

        if not free:
            value, points = evaluate(np.zeros(0))
            return value, points

        if len(free) == 1:
            return _golden_search(evaluate)
        rng = np.random.default_rng(_SEARCH_SEED)
        starts = [np.full(len(free), 0.5), *rng.random((_N_RANDOM_STARTS, len(free)))]
        scored = sorted(((evaluate(u)[0], i) for i, u in enumerate(starts)))
        best_value, best_points = _compass_search(evaluate, starts[scored[0][1]])
        for _, i in scored[1:_N_REFINED]:
            if best_value <= 1e-12:
                break
            value, points = _compass_search(evaluate, starts[i])
            if value < best_value:
                best_value, best_points = value, points
        return best_value, best_points

    def contains(self, pose_world, tol: float = 1e-6, rotation_weight: float = 1.0) -> bool:
        """True when the pose's distance to the chain's set is at most ``tol``."""
        return self.distance(pose_world, rotation_weight)[0] <= tol

    def closest_pose(self, pose_world) -> np.ndarray:
        """The pose of the chain's set closest to ``pose_world`` (as found by :meth:`distance`)."""
        return self.pose_at(self.distance(pose_world)[1])

    project = closest_pose

    # ------------------------------------------------------------------ serialisation
    def to_dict(self) -> dict[str, Any]:
        """Plain-list dictionary (JSON/YAML friendly)."""
        return {"tsrs": [link.to_dict() for link in self._links]}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> TSRChain:
        """Inverse of :meth:`to_dict`."""
        if not isinstance(data, Mapping) or "tsrs" not in data:
            raise ValueError("data must be a mapping with a 'tsrs' list")
        return cls([TSR.from_dict(item) for item in data["tsrs"]])


def _golden_search(evaluate, n_grid: int = 17, tol: float = 1e-10):
    """One free prefix coordinate: best point of a grid, then golden-section between its
    neighbours (assumes one minimum per grid cell)."""
    grid = np.linspace(0.0, 1.0, n_grid)
    results = [evaluate(np.array([u])) for u in grid]
    k = int(np.argmin([r[0] for r in results]))
    best_value, best_points = results[k]
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, n_grid - 1)]
    ratio = (np.sqrt(5.0) - 1.0) / 2.0
    a, b = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
    fa, fb = evaluate(np.array([a])), evaluate(np.array([b]))
    while hi - lo > tol and min(fa[0], fb[0]) > 1e-12:
        if fa[0] <= fb[0]:
            hi, b, fb = b, a, fa
            a = hi - ratio * (hi - lo)
            fa = evaluate(np.array([a]))
        else:
            lo, a, fa = a, b, fb
            b = lo + ratio * (hi - lo)
            fb = evaluate(np.array([b]))
    for value, points in (fa, fb):
        if value < best_value:
            best_value, best_points = value, points
    return best_value, best_points


def _compass_search(evaluate, u0: np.ndarray):
    """Derivative-free descent on the unit box: try ±step on each coordinate, halve on failure."""
    u = np.array(u0, dtype=float)
    value, points = evaluate(u)
    step = 0.25
    evaluations = 1
    while step > _MIN_STEP and evaluations < _MAX_EVALUATIONS and value > 1e-12:
        improved = False
        for k in range(u.size):
            for sign in (1.0, -1.0):
                trial = u.copy()
                trial[k] = min(1.0, max(0.0, trial[k] + sign * step))
                if trial[k] == u[k]:
                    continue
                trial_value, trial_points = evaluate(trial)
                evaluations += 1
                if trial_value < value:
                    u, value, points = trial, trial_value, trial_points
                    improved = True
                    break
        if not improved:
            step *= 0.5
    return value, points

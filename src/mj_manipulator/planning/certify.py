"""Continuous collision certificates for joint-space polylines, from clearance samples.

Let D bound the path length any robot point travels along a straight segment q_a → q_b
(:meth:`EdgeResolution.displacement_bound`: D = Σ r_i |Δq_i|), and let c_a, c_b be the
clearances at its ends (smallest distance, over every geom pair that may not touch,
between the robot with its held objects and what it may not touch, including its other
links). Take any such pair at an intermediate configuration whose sub-segments from q_a
and to q_b have bounds s and D - s. The pair's distance changes no faster than the
relative motion of its two geoms, and that relative motion is bounded by the same lever
arms (seen from the upstream link of a self pair, only the joints between the two links
move the other one, each point at most r_i per radian). So the pair is at least c_a - s
and at least c_b - (D - s) apart, hence at least (c_a + c_b - D) / 2:

    c_a + c_b + 2·tol >= f·D   ⇒   clearance >= -tol along the whole segment   (f = 1).

With sub-segments D <= δ and clearance >= δ/2 at every sample this is the classic "half
the step" rule. Segments that fail the test are split inside the stretch the two end
clearances leave uncovered (one clearance query) until every piece passes; a sample
below -tol, or pieces shorter than ``min_displacement``, reject the segment.
``moving_factor`` f > 1 makes the test more conservative (f = 2 also covers clearance
functions that bound each body's motion separately).

``tol`` is extra penetration the certificate may accept. Clearance functions that already
fold a pair's allowed penetration in (e.g. a held object resting on the table at the start
of a lift, see :meth:`~mj_manipulator.collision.checker.CollisionChecker.clearance`) need tol = 0:
clearance >= 0 then means "no disallowed penetration", along the segment too.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Protocol

import numpy as np

from mj_manipulator.planning.lever_arms import EdgeResolution

Clearance = Callable[[np.ndarray, float], float]


class SegmentCertifier(Protocol):
    """What the planner needs of a certificate (``reset()`` and ``queries`` are optional)."""

    def certify_segment(
        self,
        q_a: np.ndarray,
        q_b: np.ndarray,
        deadline: float | None = None,
        max_samples: int | None = None,
    ) -> tuple[bool, str]:
        """(certified, reason) for the straight segment q_a → q_b."""
        ...


class ClearanceCertifier:
    """Certifies straight joint-space segments from a scalar clearance function.

    ``clearance(q, max_distance) -> float`` must be a lower bound on the smallest distance
    (plus allowance) over every pair that may not touch, capped at ``max_distance``.
    Clearances of configurations already seen are reused.
    """

    def __init__(
        self,
        resolution: EdgeResolution,
        clearance: Clearance,
        *,
        tolerance: float = 0.0,
        moving_factor: float = 1.0,
        min_displacement: float = 1e-5,
        max_distance: float = 0.2,
    ) -> None:
        if not callable(clearance):
            raise TypeError("clearance must be callable: clearance(q, max_distance) -> float")
        if tolerance < 0:
            raise ValueError(f"tolerance must be >= 0, got {tolerance}")
        if moving_factor < 1:
            raise ValueError(f"moving_factor must be >= 1, got {moving_factor}")
        if not max_distance > 0:
            raise ValueError(f"max_distance must be > 0, got {max_distance}")
        self.resolution = resolution
        self.clearance = clearance
        self.tolerance = float(tolerance)
        self.moving_factor = float(moving_factor)
        self.min_displacement = float(min_displacement)
        self.max_distance = float(max_distance)
        self.queries = 0
        self._cache: dict[bytes, float] = {}

    def reset(self) -> None:
        """Forget cached clearances (call when the world may have changed)."""
        self._cache.clear()

    def query(self, q: np.ndarray) -> float:
        """Clearance at ``q`` capped at ``max_distance`` (cached, counted when computed)."""
        key = np.asarray(q, dtype=float).tobytes()
        c = self._cache.get(key)
        if c is None:
            if len(self._cache) > 4096:
                self._cache.clear()
            self.queries += 1
            c = float(self.clearance(q, self.max_distance))
            self._cache[key] = c
        return c

    def certify_segment(
        self,
        q_a: np.ndarray,
        q_b: np.ndarray,
        deadline: float | None = None,
        max_samples: int | None = None,
    ) -> tuple[bool, str]:
        """(certified, reason) for the straight segment q_a → q_b.

        ``max_samples`` bounds the new clearance queries (reason ``"budget"`` when exceeded).
        """
        start_queries = self.queries
        space, res = self.resolution.space, self.resolution
        f, tol = self.moving_factor, self.tolerance
        q_a = np.asarray(q_a, dtype=float)
        q_b = np.asarray(q_b, dtype=float)
        c_a, c_b = self.query(q_a), self.query(q_b)
        if min(c_a, c_b) < -tol:
            return False, f"clearance {min(c_a, c_b):.2e} m below -tolerance at an end"
        stack = [(q_a, q_b, c_a, c_b)]
        while stack:
            qa, qb, ca, cb = stack.pop()
            D = res.displacement_bound(qa, qb)
            if ca + cb + 2.0 * tol >= f * D:
                continue
            if self.min_displacement > D:
                return False, f"could not separate within {self.min_displacement:g} m"
            if deadline is not None and time.perf_counter() > deadline:
                return False, "timeout"
            if max_samples is not None and self.queries - start_queries > max_samples:
                return False, "budget"
            # query in the middle of the stretch the two end clearances leave uncovered
            lo = (ca + tol) / (f * D)
            hi = 1.0 - (cb + tol) / (f * D)
            t = float(np.clip(0.5 * (lo + hi), 0.05, 0.95))
            qm = qa + t * space.difference(qa, qb)
            cm = self.query(qm)
            if cm < -tol:
                return False, f"clearance {cm:.2e} m below -tolerance inside the segment"
            stack.append((qm, qb, cm, cb))
            stack.append((qa, qm, ca, cm))
        return True, ""

    def certify_path(
        self, path: np.ndarray, deadline: float | None = None
    ) -> tuple[bool, int | None, str]:
        """(certified, first failing segment, reason) for an (N, dof) polyline."""
        path = np.asarray(path, dtype=float)
        if len(path) == 1:
            ok = self.query(path[0]) >= -self.tolerance
            return ok, None if ok else 0, "" if ok else "the single waypoint is in collision"
        for k in range(len(path) - 1):
            ok, why = self.certify_segment(path[k], path[k + 1], deadline)
            if not ok:
                return False, k, why
        return True, None, ""

"""Raw analytic IK rows to ``solve_valid`` answers in as few numpy calls as possible.

Both EAIK fast paths (6-DOF and the 7-DOF locked-joint sweep) end the same way: move every
joint of every row to its in-limit 2π alias nearest the reference ``q_ref``, drop rows
that have none, and list the rest nearest first. These paths are bound by numpy's cost
per call (about 0.3-1 µs on small arrays), not by the arithmetic, so:

* each joint maps into a 2π window ``[a, a + 2π)`` inside its limits centred on ``q_ref``
  where the limits allow (:meth:`JointRanges.nearest_in_limits`); ``a`` and ``q_ref - a``
  are cached per reference, tiled per row count in the memory order of the rows;
* joints narrower than 2π (their window starts at the lower limit) are fitted to their
  limits with a loop over those joints when there are one or two of them, else with
  whole-array comparisons;
* duplicates (rows equal to ``DUPLICATE_TOL``) have squared distances to ``q_ref`` within
  a small bound of each other, so one look at the gaps between the sorted distances
  shows whether there can be any; only then are rows compared
  (:func:`~mj_manipulator.arms.joint_ranges.drop_duplicate_rows`, which keeps the row
  EAIK listed first).
"""

from __future__ import annotations

import math

import numpy as np

from mj_manipulator.arms.joint_ranges import (
    DUPLICATE_TOL,
    TWO_PI,
    JointRanges,
    drop_duplicate_rows,
    order_by_distance,
)

#: Narrow joints up to this count are fitted joint by joint (cheaper than array calls).
_LOOP_NARROW = 2


class ReferenceWindows:
    """The 2π windows of one reference configuration, and the mapping of raw rows into them.

    Keyed by the reference's bytes; one tuple is swapped in per new reference, so a solver
    shared between threads never sees a half-built cache.
    """

    def __init__(self, ranges: JointRanges) -> None:
        if not ranges._all_revolute:
            raise ValueError("ReferenceWindows needs an all-revolute arm")
        self.ranges = ranges
        self.dof = ranges.dof
        self._ones = np.ones(ranges.dof)
        self._state: tuple = (b"", None, None, {})
        narrow = ranges._narrow
        self._loop_narrow = len(narrow) <= _LOOP_NARROW
        self._hi_slack = np.where(np.isin(np.arange(ranges.dof), narrow), ranges._hi_slack, np.inf)

    def _tiles(
        self, key: bytes, n: int, fortran: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(window start a tiled, q_ref - a tiled, q_ref - a) for ``n`` rows."""
        state = self._state
        if key != state[0]:
            q_ref = np.frombuffer(key, dtype=float)
            r = self.ranges
            a = np.minimum(np.maximum(q_ref - math.pi, r._win_lo), r._win_hi)
            state = self._state = (key, a, q_ref - a, {})
        tiles = state[3].get((n, fortran))
        if tiles is None:
            order = "F" if fortran else "C"
            tiles = state[3][(n, fortran)] = (
                np.array(np.tile(state[1], (n, 1)), order=order),
                np.array(np.tile(state[2], (n, 1)), order=order),
                state[2],
            )
        return tiles

    def _fit(self, out: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """Rows fitted to the limits of the narrow joints: (rows, kept indices or None)."""
        if self._loop_narrow:
            return self.ranges.fit_narrow(out)
        over = out > self._hi_slack
        kept = None
        if np.count_nonzero(over):
            kept = np.flatnonzero(~over.any(axis=1))
            out = out[kept]
        np.minimum(out, self.ranges.upper, out=out)
        np.maximum(out, self.ranges.lower, out=out)
        return out, kept

    def nearest(
        self, Q: np.ndarray, key: bytes, max_solutions: int | None, unique: bool
    ) -> list[np.ndarray]:
        """Rows of raw angles ``Q`` at their nearest in-limit aliases, nearest ``q_ref`` first.

        ``key`` is ``q_ref.tobytes()``. Rows without an in-limit alias are dropped; with
        ``unique``, rows that repeat an earlier one to ``DUPLICATE_TOL`` are dropped too.
        """
        n = Q.shape[0]
        if n == 0:
            return []
        start, offset, offset_row = self._tiles(key, n, bool(Q.flags.f_contiguous))
        r = Q - start
        np.mod(r, TWO_PI, out=r)  # r - (q_ref - a) is the offset from q_ref
        out = r + start
        out, kept = self._fit(out)
        if kept is not None:
            r, offset = r[kept], offset_row
        if out.shape[0] <= 1:
            return list(out)
        r -= offset
        r *= r
        dist = np.dot(r, self._ones)
        if max_solutions == 1:
            return [out[int(np.argmin(dist))]]
        order = np.argsort(dist, kind="stable")
        if unique:
            ranked = dist[order]
            # rows within DUPLICATE_TOL (max norm) have squared distances within this bound
            width = math.sqrt(self.dof) * DUPLICATE_TOL
            far = float(ranked[-1])
            bound = 2.0 * width * (math.sqrt(far) + width) + 1e-12 * (1.0 + far)
            if np.count_nonzero(np.diff(ranked) <= bound):
                return _unique_nearest(out, np.frombuffer(key, dtype=float), max_solutions)
        if max_solutions is not None:
            order = order[:max_solutions]
        return list(out[order])


def _unique_nearest(
    out: np.ndarray, q_ref: np.ndarray, max_solutions: int | None
) -> list[np.ndarray]:
    """Rows nearest ``q_ref`` first, duplicates dropped (the row listed first is kept)."""
    return order_by_distance(drop_duplicate_rows(out), q_ref, max_solutions)

"""Geom pairs of an arm that are near each other: signed distances, witness points, normals.

:class:`ProximityQuery` answers, for one arm configuration, which of the checker's
clearance pairs (:meth:`CollisionChecker.distance_pairs`: the arm, gripper and held objects
against the environment, the robot against itself, held objects against the arm; the
grasp-aware rules decide) are closer than a margin, and by how much:

1. broad phase (:mod:`~mj_manipulator.collision.proximity_bounds`): bounding spheres for
   every pair (a plane: the other geom's sphere height above it), tightened by
   world-aligned bounding boxes when many pairs are left. Its candidate list is computed
   for ``margin + skin`` and reused while no point of any geom has moved more than
   ``skin / 2`` since (then no pair outside it can have come within the margin);
2. the candidates' sphere bounds at the current pose, against the margin;
3. ``mujoco.mj_geomDistance`` with ``distmax = margin`` for the pairs still left, closest
   bound first, which gives the signed distance and the witness points on both surfaces.

Every bound is at most the true signed distance, so no pair within the margin is missed.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from mj_manipulator.collision import proximity_bounds as bounds
from mj_manipulator.collision.checker import CollisionChecker
from mj_manipulator.collision.proximity_bounds import PairTable
from mj_manipulator.core import validation as check

logger = logging.getLogger(__name__)

#: Witness points closer than this (m) do not define a direction; see :class:`NearPairs`.
_TINY = 1e-9
#: Default extra reach (m) of the broad phase's reusable candidate list.
DEFAULT_SKIN = 0.02
#: Allowance (m) for the convex solver's tolerance when a measured distance is reused.
_HISTORY_SLACK = 1e-5


@dataclass(frozen=True)
class NearPairs:
    """Pairs within the margin, closest first; every array has one row per pair.

    ``normal`` is the unit vector along which moving geom2 away from geom1 increases the
    signed distance: ``(point2 - point1) / distance`` when the two are apart, the opposite
    when they penetrate; when the witness points coincide (touching) it is the direction
    between the geom centres. ``body1``/``body2`` are the bodies whose motion moves each
    geom (a held object's carrier), or -1 for a geom the arm cannot move.
    """

    geom1: np.ndarray
    geom2: np.ndarray
    distance: np.ndarray
    point1: np.ndarray
    point2: np.ndarray
    normal: np.ndarray
    body1: np.ndarray
    body2: np.ndarray
    allowance: np.ndarray

    def __len__(self) -> int:
        return int(self.geom1.size)


def _empty_pairs() -> NearPairs:
    ints, floats, points = np.zeros(0, np.intp), np.zeros(0), np.zeros((0, 3))
    return NearPairs(ints, ints, floats, points, points, points, ints, ints, floats)


class ProximityQuery:
    """Near geom pairs of one arm (see the module docstring), on the checker's private data.

    One query object serves one control loop; like the checker it is not thread-safe.
    ``skin`` (m) is how much farther than the margin the reusable broad-phase list
    reaches (0: recompute it every call).
    """

    def __init__(self, checker: CollisionChecker, *, skin: float = DEFAULT_SKIN) -> None:
        if not isinstance(checker, CollisionChecker):
            raise TypeError(f"checker must be a CollisionChecker, got {type(checker).__name__}")
        self.checker = checker
        self.model = checker.model
        self.skin = check.non_negative(skin, "skin")
        self._table: PairTable | None = None
        self._fromto = np.zeros((16, 6))
        # Broad-phase list: its margin, rows, and the travel bound since it was built.
        self._list: tuple[float, np.ndarray] | None = None
        self._travel = 0.0
        # The previous call: geom poses, and a lower bound on every pair's distance then
        # (the distance of the pairs it measured, -inf for the others).
        self._last_pose: tuple[np.ndarray, np.ndarray] | None = None
        self._last_distance = np.zeros(0)
        self._measured = np.zeros(0, dtype=np.intp)
        #: Broad-phase list builds and reuses so far.
        self.builds = 0
        self.reuses = 0

    def _current_table(self) -> PairTable:
        pairs = self.checker.distance_pairs()
        table = self._table
        if table is None or table.source is not pairs[0]:
            table = PairTable(self.checker, pairs)
            self._table = table
            self._list = None
            self._last_pose = None
            self._last_distance = np.full(table.g1.size, -np.inf)
            self._measured = np.zeros(0, dtype=np.intp)
            logger.debug("proximity: %d candidate pairs", table.g1.size)
        return table

    def _candidate_rows(
        self, t: PairTable, data: mujoco.MjData, margin: float, step: float
    ) -> np.ndarray:
        """Rows that may be within ``margin``: the reusable list, rebuilt when stale.

        ``step`` bounds how far any geom point moved since the previous call; the list
        stays valid while the sum of those bounds since it was built is at most skin / 2.
        """
        self._travel += step
        last = self._list
        if last is not None and last[0] == margin and self._travel <= 0.5 * self.skin:
            self.reuses += 1
            return last[1]
        rows, _ = bounds.candidates(t, data, margin + self.skin)
        self._list = (margin, rows)
        self._travel = 0.0
        self.builds += 1
        return rows

    def lower_bounds(self, data: mujoco.MjData) -> np.ndarray:
        """Per distance pair, a value <= its signed distance in ``data`` (posed, kinematics done).

        The larger of the bounding-sphere and bounding-box bounds; planes use the other
        geom's sphere. Pairs of other geom types get ``-inf``.
        """
        t = self._current_table()
        lower = np.full(t.g1.size, -np.inf)
        rows, bound = bounds.candidates(t, data, np.inf)
        lower[rows] = bound
        return lower

    def near_pairs(
        self,
        q,
        margin: float,
        *,
        max_pairs: int | None = None,
        hand_contact: bool = False,
    ) -> NearPairs:
        """Pairs closer than ``margin`` (m) at arm configuration ``q``: the closest ``max_pairs``.

        With ``hand_contact`` the gripper's and held objects' pairs with the environment are
        left out (a guarded approach that is meant to touch).
        """
        margin = check.positive(margin, "margin")
        if max_pairs is not None:
            max_pairs = check.integer(max_pairs, "max_pairs", minimum=1)
        data = self.checker.forward(q)
        return self.near_pairs_in(data, margin, max_pairs=max_pairs, hand_contact=hand_contact)

    def near_pairs_in(
        self,
        data: mujoco.MjData,
        margin: float,
        *,
        max_pairs: int | None = None,
        hand_contact: bool = False,
    ) -> NearPairs:
        """:meth:`near_pairs` on an already posed ``data`` (the checker's ``forward(q)``)."""
        t = self._current_table()
        if t.g1.size == 0:
            return _empty_pairs()
        pos, rot = bounds.poses(t, data)
        last = self._last_pose
        shift = None if last is None else bounds.shifts(t, pos, rot, last)
        self._last_pose = (pos, rot)
        rows = self._candidate_rows(t, data, margin, np.inf if shift is None else shift.max())
        if hand_contact and rows.size:
            rows = rows.take(np.flatnonzero(~t.hand_environment.take(rows)))
        lower = bounds.row_bounds(t, data, rows) - bounds.SLACK
        if shift is not None:  # a pair is at most as much closer as its two geoms moved
            moved = shift.take(t.i1.take(rows)) + shift.take(t.i2.take(rows))
            np.maximum(lower, self._last_distance.take(rows) - moved - _HISTORY_SLACK, out=lower)
        # Forget the previous call's measurements; this call's are recorded below.
        self._last_distance[self._measured] = -np.inf
        self._measured = np.zeros(0, dtype=np.intp)
        near = np.flatnonzero(lower < margin)
        if near.size == 0:
            return _empty_pairs()
        rows, lower = rows.take(near), lower.take(near)
        by_bound = np.argsort(lower, kind="stable")
        order = rows.take(by_bound)
        bound = lower.take(by_bound).tolist()
        ids = t.ids.take(order, axis=0).tolist()
        segments = self._segments(order.size)
        model = self.model
        hits: list[tuple[float, int]] = []
        measured: list[float] = []
        cutoff = margin
        for i, (a, b, _, _) in enumerate(ids):
            if bound[i] >= cutoff:
                break
            dist = mujoco.mj_geomDistance(model, data, a, b, margin, segments[i])
            measured.append(dist)  # distmax (= margin) when farther: still a lower bound
            if dist < margin:
                hits.append((dist, i))
                if max_pairs is not None and len(hits) >= max_pairs:
                    hits.sort()
                    del hits[max_pairs:]
                    cutoff = hits[-1][0]
        self._measured = order[: len(measured)]
        self._last_distance[self._measured] = measured
        if not hits:
            return _empty_pairs()
        hits.sort()
        if max_pairs is not None:
            del hits[max_pairs:]
        picked = [i for _, i in hits]
        return self._assemble(
            t, data, order.take(picked), np.array([d for d, _ in hits]), segments[picked]
        )

    def _segments(self, count: int) -> np.ndarray:
        """A (count, 6) scratch array for witness segments (grown on demand)."""
        if self._fromto.shape[0] < count:
            self._fromto = np.zeros((max(count, 2 * self._fromto.shape[0]), 6))
        return self._fromto

    def _assemble(
        self,
        t: PairTable,
        data: mujoco.MjData,
        rows: np.ndarray,
        distance: np.ndarray,
        segments: np.ndarray,
    ) -> NearPairs:
        ids = t.ids.take(rows, axis=0)
        normals = []
        for (x1, y1, z1, x2, y2, z2), dist, (a, b, _, _) in zip(
            segments.tolist(), distance.tolist(), ids.tolist(), strict=True
        ):
            dx, dy, dz = x2 - x1, y2 - y1, z2 - z1
            length = math.sqrt(dx * dx + dy * dy + dz * dz)
            # Apart: p1 -> p2 points along the normal; penetrating: against it.
            scale = (-1.0 if dist < 0.0 else 1.0) / length if length > _TINY else 0.0
            if scale == 0.0:  # no witness direction: use the direction between the centres
                dx, dy, dz = (data.geom_xpos[b] - data.geom_xpos[a]).tolist()
                scale = 1.0 / max(math.sqrt(dx * dx + dy * dy + dz * dz), _TINY)
            normals.append((dx * scale, dy * scale, dz * scale))
        return NearPairs(
            geom1=ids[:, 0],
            geom2=ids[:, 1],
            distance=distance,
            point1=segments[:, :3],
            point2=segments[:, 3:],
            normal=np.array(normals),
            body1=ids[:, 2],
            body2=ids[:, 3],
            allowance=t.allowance.take(rows),
        )

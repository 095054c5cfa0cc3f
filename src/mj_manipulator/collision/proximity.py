"""Geom pairs of an arm that are near each other: signed distances, witness points, normals.

:class:`ProximityQuery` answers, for one arm configuration, which of the checker's
clearance pairs (:meth:`CollisionChecker.distance_pairs`: the arm, gripper and held objects
against the environment, the robot against itself, held objects against the arm; the
grasp-aware rules decide) are closer than a margin, and by how much. It runs in three
stages, each cheaper than the next is precise:

1. bounding spheres: ``|c1 - c2| - r1 - r2`` for every pair (a plane: the other geom's
   centre height minus its radius), one vectorised pass;
2. world-aligned bounding boxes, only for the pairs the spheres left under the margin;
3. ``mujoco.mj_geomDistance`` with ``distmax = margin`` for the pairs still left, which
   gives the signed distance and the witness points on both surfaces.

Both bounds never exceed the true signed distance, so no pair within the margin is missed.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from mj_manipulator.collision.checker import CollisionChecker
from mj_manipulator.collision.contact_kinds import ENVIRONMENT, GRIPPER, HELD
from mj_manipulator.core import validation as check

logger = logging.getLogger(__name__)

_PLANE = int(mujoco.mjtGeom.mjGEOM_PLANE)
#: Geom types whose bounding sphere and box (``geom_rbound``, ``geom_aabb``) are finite.
_BOUNDED_TYPES = [
    int(mujoco.mjtGeom.mjGEOM_SPHERE),
    int(mujoco.mjtGeom.mjGEOM_CAPSULE),
    int(mujoco.mjtGeom.mjGEOM_ELLIPSOID),
    int(mujoco.mjtGeom.mjGEOM_CYLINDER),
    int(mujoco.mjtGeom.mjGEOM_BOX),
    int(mujoco.mjtGeom.mjGEOM_MESH),
]
#: Slack (m) subtracted from the bounds to absorb rounding.
_SLACK = 1e-6
#: The box stage runs when the spheres leave more candidates than this.
_BOX_STAGE_MIN = 24
#: Witness points closer than this (m) do not define a direction; see :class:`NearPairs`.
_TINY = 1e-9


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


class _PairTable:
    """Per-pair constants of one set of distance pairs (rebuilt when the checker's changes)."""

    def __init__(self, checker: CollisionChecker, pairs: tuple[np.ndarray, ...]) -> None:
        model = checker.model
        g1, g2, allowance = pairs
        self.source = g1  # identity of the checker's cached arrays
        self.g1, self.g2, self.allowance = g1, g2, allowance
        types = model.geom_type
        plane1, plane2 = types[g1] == _PLANE, types[g2] == _PLANE
        bounded = np.isin(types, _BOUNDED_TYPES)
        self.sphere_rows = np.flatnonzero(bounded[g1] & bounded[g2])
        self.sphere_a, self.sphere_b = g1[self.sphere_rows], g2[self.sphere_rows]
        self.sphere_ab = np.concatenate([self.sphere_a, self.sphere_b])
        self.rsum = model.geom_rbound[self.sphere_a] + model.geom_rbound[self.sphere_b]
        # A plane pair is written (plane, other) so the height is measured along the plane's z.
        plane_rows = np.flatnonzero((plane1 & bounded[g2]) | (plane2 & bounded[g1]))
        flip = plane2[plane_rows]
        self.plane_rows = plane_rows
        self.plane_geom = np.where(flip, g2[plane_rows], g1[plane_rows])
        self.plane_other = np.where(flip, g1[plane_rows], g2[plane_rows])
        self.plane_radius = model.geom_rbound[self.plane_other]
        # Pairs of other types (height fields, SDFs) always go to the narrow phase.
        self.unbounded_rows = np.setdiff1d(
            np.arange(g1.size), np.concatenate([self.sphere_rows, plane_rows])
        )
        self.aabb_center = np.ascontiguousarray(model.geom_aabb[:, :3])
        self.aabb_half = np.ascontiguousarray(model.geom_aabb[:, 3:])
        carrier = checker.geom_carrier_bodies()
        robot = np.zeros(model.nbody, dtype=bool)
        robot[checker.robot_body_ids] = True
        moved_by = np.where(robot[carrier], carrier, -1)
        #: Per pair: geom1, geom2 and the bodies moving them (-1: not the arm).
        self.ids = np.column_stack([g1, g2, moved_by[g1], moved_by[g2]]).astype(np.intp)
        group = np.array([_GROUP_INDEX[checker.geom_group(int(g))] for g in range(model.ngeom)])
        hand = (group == GRIPPER) | (group == HELD)
        env = group == ENVIRONMENT
        self.hand_environment = (hand[g1] & env[g2]) | (hand[g2] & env[g1])
        self._margin: float | None = None
        self.sphere_limit = np.zeros(0)

    def sphere_limit_for(self, margin: float) -> np.ndarray:
        """Per sphere row, ``(margin + r1 + r2)²``: centres closer than this are candidates."""
        if margin != self._margin:
            self.sphere_limit = (margin + self.rsum) ** 2
            self._margin = margin
        return self.sphere_limit


_GROUP_INDEX = {"environment": ENVIRONMENT, "arm": 1, "gripper": GRIPPER, "held": HELD}


def _box_gap(
    data: mujoco.MjData, centre: np.ndarray, half: np.ndarray, a: np.ndarray, b: np.ndarray
) -> np.ndarray:
    """Distance bound of world-aligned boxes around geoms ``a[i]`` and ``b[i]``.

    ``centre`` and ``half`` are every geom's local bounding box (``model.geom_aabb``).
    Separated boxes give their Euclidean gap; overlapping ones bound the depth by the
    smallest overlap (the contents can be pulled apart along that axis).
    """
    geoms = np.concatenate((a, b))
    R = data.geom_xmat.take(geoms, axis=0).reshape(-1, 3, 3)
    c = data.geom_xpos.take(geoms, axis=0) + (R * centre.take(geoms, axis=0)[:, None, :]).sum(2)
    h = (np.abs(R) * half.take(geoms, axis=0)[:, None, :]).sum(axis=2)
    k = a.size
    gap = np.abs(c[:k] - c[k:]) - h[:k] - h[k:]
    worst = gap.max(axis=1)
    np.maximum(gap, 0.0, out=gap)
    return np.where(worst > 0.0, np.sqrt(np.einsum("ij,ij->i", gap, gap)), worst)


class ProximityQuery:
    """Near geom pairs of one arm (see the module docstring), on the checker's private data.

    One query object serves one control loop; like the checker it is not thread-safe.
    """

    def __init__(self, checker: CollisionChecker) -> None:
        if not isinstance(checker, CollisionChecker):
            raise TypeError(f"checker must be a CollisionChecker, got {type(checker).__name__}")
        self.checker = checker
        self.model = checker.model
        self._table: _PairTable | None = None
        self._fromto = np.zeros((16, 6))

    def _current_table(self) -> _PairTable:
        pairs = self.checker.distance_pairs()
        table = self._table
        if table is None or table.source is not pairs[0]:
            table = _PairTable(self.checker, pairs)
            self._table = table
            logger.debug("proximity: %d candidate pairs", table.g1.size)
        return table

    def lower_bounds(self, data: mujoco.MjData) -> np.ndarray:
        """Per distance pair, a value <= its signed distance in ``data`` (posed, kinematics done).

        The larger of the bounding-sphere and bounding-box bounds; planes use the other
        geom's sphere. Pairs of other geom types get ``-inf``.
        """
        t = self._current_table()
        lower = np.full(t.g1.size, -np.inf)
        rows, bound = self._candidates(t, data, np.inf)
        lower[rows] = bound
        return lower

    def _candidates(
        self, t: _PairTable, data: mujoco.MjData, margin: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """(rows, lower bounds) of the pairs whose bound is below ``margin``."""
        pos = data.geom_xpos
        parts_rows, parts_bound = [], []
        n = t.sphere_a.size
        if n:
            centres = pos.take(t.sphere_ab, axis=0)
            diff = centres[:n] - centres[n:]
            square = np.einsum("ij,ij->i", diff, diff)
            near = np.flatnonzero(square < t.sphere_limit_for(margin))
            bound = np.sqrt(square.take(near)) - t.rsum.take(near)
            if near.size > _BOX_STAGE_MIN:
                box = _box_gap(
                    data, t.aabb_center, t.aabb_half, t.sphere_a.take(near), t.sphere_b.take(near)
                )
                np.maximum(bound, box, out=bound)
                keep = np.flatnonzero(bound < margin)
                near, bound = near.take(keep), bound.take(keep)
            parts_rows.append(t.sphere_rows.take(near))
            parts_bound.append(bound)
        if t.plane_rows.size:
            normal = data.geom_xmat.take(t.plane_geom, axis=0)[:, 6:9]  # the planes' z axes
            offset = pos.take(t.plane_other, axis=0) - pos.take(t.plane_geom, axis=0)
            bound = np.einsum("ij,ij->i", offset, normal) - t.plane_radius
            near = np.flatnonzero(bound < margin)
            parts_rows.append(t.plane_rows.take(near))
            parts_bound.append(bound.take(near))
        if t.unbounded_rows.size:
            parts_rows.append(t.unbounded_rows)
            parts_bound.append(np.full(t.unbounded_rows.size, -np.inf))
        if len(parts_rows) == 1:
            return parts_rows[0], parts_bound[0] - _SLACK
        return np.concatenate(parts_rows), np.concatenate(parts_bound) - _SLACK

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
        rows, lower = self._candidates(t, data, margin)
        if hand_contact and rows.size:
            keep = np.flatnonzero(~t.hand_environment.take(rows))
            rows, lower = rows.take(keep), lower.take(keep)
        if rows.size == 0:
            return _empty_pairs()
        by_bound = np.argsort(lower, kind="stable")
        order = rows.take(by_bound)
        bound = lower.take(by_bound).tolist()
        ids = t.ids.take(order, axis=0).tolist()
        segments = self._segments(order.size)
        model = self.model
        hits: list[tuple[float, int]] = []
        cutoff = margin
        for i, (a, b, _, _) in enumerate(ids):
            if bound[i] >= cutoff:
                break
            dist = mujoco.mj_geomDistance(model, data, a, b, margin, segments[i])
            if dist < margin:
                hits.append((dist, i))
                if max_pairs is not None and len(hits) >= max_pairs:
                    hits.sort()
                    del hits[max_pairs:]
                    cutoff = hits[-1][0]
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
        t: _PairTable,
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

"""Vectorised bounds on geom-pair signed distances from bounding volumes.

:class:`PairBounds` bounds the signed distance of many geom pairs at once, for one or many
poses, from bounding spheres, world-aligned boxes and plane heights. The collision checker
uses the lower bounds to skip exact ``mj_geomDistance`` calls in its clearance query; the
planner's pairwise certificate uses both bounds on every sample it takes.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np

#: Slack (m) subtracted from bounding-volume distance bounds to absorb rounding.
_BOUND_SLACK = 1e-6
_PLANE = int(mujoco.mjtGeom.mjGEOM_PLANE)
_BOUNDED_TYPES = {
    int(mujoco.mjtGeom.mjGEOM_SPHERE),
    int(mujoco.mjtGeom.mjGEOM_CAPSULE),
    int(mujoco.mjtGeom.mjGEOM_ELLIPSOID),
    int(mujoco.mjtGeom.mjGEOM_CYLINDER),
    int(mujoco.mjtGeom.mjGEOM_BOX),
    int(mujoco.mjtGeom.mjGEOM_MESH),
}


class BoundRows(NamedTuple):
    """Which pairs :meth:`PairBounds.bounds` fills, as index arrays (from ``select``)."""

    box_rows: np.ndarray  # pairs of bounded geoms: bounding spheres and world boxes
    box_a: np.ndarray  # their geoms, as indices into PairBounds.geoms
    box_b: np.ndarray
    box_rsum: np.ndarray  # sums of their bounding-sphere radii
    planes: list  # (rows, plane geom, other geom, other's radius) per plane side


class PairBounds:
    """Vectorised bounds on geom-pair signed distances: bounding spheres, world AABBs, planes.

    Lower bounds never exceed what ``mj_geomDistance`` reports; upper bounds come from the
    geoms' centres lying inside them (primitives; mesh geoms are centred on their convex
    hull's centre of mass), so the signed distance is at most the centre distance (for a
    plane, the centre's height above it). Pairs of other types get (-inf, +inf).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        g1: np.ndarray,
        g2: np.ndarray,
        allowance: np.ndarray | None = None,
    ) -> None:
        self.geom1, self.geom2, self.allowance = g1, g2, allowance
        self.geoms, inverse = np.unique(np.concatenate([g1, g2]), return_inverse=True)
        self.i1, self.i2 = inverse[: g1.size], inverse[g1.size :]
        types = model.geom_type[self.geoms]
        self.rbound = model.geom_rbound[self.geoms].astype(float)
        self.aabb_center = np.ascontiguousarray(model.geom_aabb[self.geoms, :3])
        self.aabb_half = np.ascontiguousarray(model.geom_aabb[self.geoms, 3:])
        self._plane = types == _PLANE
        self._bounded = np.isin(types, list(_BOUNDED_TYPES))
        self.every_pair = self.select(np.arange(g1.size))

    def select(self, rows: np.ndarray) -> BoundRows:
        """Index arrays for bounding only the pairs ``rows``."""
        i1, i2 = self.i1[rows], self.i2[rows]
        bounded1, bounded2 = self._bounded[i1], self._bounded[i2]
        box = bounded1 & bounded2
        a, b = i1[box], i2[box]
        planes = []
        for sel, plane, other in (
            (self._plane[i1] & bounded2, i1, i2),
            (self._plane[i2] & bounded1, i2, i1),
        ):
            if sel.any():
                planes.append((rows[sel], plane[sel], other[sel], self.rbound[other[sel]]))
        return BoundRows(rows[box], a, b, self.rbound[a] + self.rbound[b], planes)

    def bounds(
        self, pos: np.ndarray, rot: np.ndarray, rows: BoundRows | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper), each (K, pairs), for K poses of :attr:`geoms`.

        ``pos`` (K, G, 3) and ``rot`` (K, G, 3, 3) are the geoms' world positions and
        rotations in the order of :attr:`geoms`; pairs outside ``rows`` (default: all) get
        (-inf, +inf).
        """
        sel = self.every_pair if rows is None else rows
        K = pos.shape[0]
        lower = np.full((K, self.i1.size), -np.inf)
        upper = np.full((K, self.i1.size), np.inf)
        if sel.box_rows.size:
            # world-aligned boxes once per geom (far fewer geoms than pairs), then per pair
            C = pos + (rot @ self.aabb_center[:, :, None])[..., 0]
            H = (np.abs(rot) @ self.aabb_half[:, :, None])[..., 0]
            a, b = sel.box_a, sel.box_b
            gap = np.abs(C[:, a] - C[:, b]) - H[:, a] - H[:, b]
            # Separated boxes: Euclidean gap. Overlapping boxes: the contents can be pulled
            # apart along the axis of least overlap, so depth <= that overlap.
            worst = gap.max(axis=2)
            np.maximum(gap, 0.0, out=gap)
            boxed = np.where(worst > 0, np.sqrt((gap * gap).sum(axis=2)), worst)
            diff = pos[:, a] - pos[:, b]
            centre = np.sqrt((diff * diff).sum(axis=2))
            lower[:, sel.box_rows] = np.maximum(boxed, centre - sel.box_rsum)
            upper[:, sel.box_rows] = centre
        for rows_, plane, other, r_other in sel.planes:
            normal = rot[:, plane][..., 2]  # the planes' z axes (K, rows, 3)
            height = ((pos[:, other] - pos[:, plane]) * normal).sum(axis=2)
            lower[:, rows_] = height - r_other
            upper[:, rows_] = height
        return lower, upper

    def lower_bounds(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        """Per pair, a value <= the signed distance MuJoCo's mj_geomDistance reports."""
        pos = data.geom_xpos[self.geoms][None]
        rot = data.geom_xmat[self.geoms].reshape(1, -1, 3, 3)
        return self.bounds(pos, rot)[0][0] - _BOUND_SLACK

    def smallest_distance(
        self, model: mujoco.MjModel, data: mujoco.MjData, max_distance: float
    ) -> float:
        """Smallest ``signed distance + allowance`` over the pairs, capped at ``max_distance``.

        ``data`` must be posed (kinematics done). Pairs are examined in the order of their
        lower bounds, and ``mj_geomDistance`` runs only while a bound is below the best
        distance found so far.
        """
        g1, g2 = self.geom1, self.geom2
        if g1.size == 0:
            return float(max_distance)
        allowance = np.zeros(g1.size) if self.allowance is None else self.allowance
        lower = self.lower_bounds(model, data) + allowance
        order = np.argsort(lower)
        best = float(max_distance)
        for k in order:
            if lower[k] >= best:
                break
            tol = allowance[k]
            dist = mujoco.mj_geomDistance(model, data, int(g1[k]), int(g2[k]), best - tol, None)
            dist += tol
            if dist < best:
                best = dist
        return float(best)

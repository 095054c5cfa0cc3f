"""Cheap lower bounds on the signed distances of many geom pairs, for the proximity query.

:class:`PairTable` holds the per-pair constants of one set of clearance pairs: which bound
applies (bounding spheres for two bounded geoms, the other geom's sphere height above a
plane, none for height fields and SDFs), the bodies that move each geom, and the pairs of
the gripper or a held object with the environment. :func:`candidates` bounds every pair
at once; :func:`row_bounds` bounds a few chosen pairs; :func:`moved` bounds how far any
point of any geom has travelled since a reference pose. Every bound is at most the
signed distance ``mj_geomDistance`` reports.
"""

from __future__ import annotations

import mujoco
import numpy as np

from mj_manipulator.collision.checker import CollisionChecker
from mj_manipulator.collision.contact_kinds import ENVIRONMENT, GRIPPER, HELD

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
#: Pair kinds: bounding spheres, a plane and a bounded geom, anything else (no bound).
SPHERE, PLANE, UNBOUNDED = 0, 1, 2
#: Slack (m) subtracted from the bounds to absorb rounding.
SLACK = 1e-6
#: The box stage runs when the spheres leave more candidates than this.
BOX_STAGE_MIN = 10
#: Motion radius of geoms without a finite bounding sphere: any turn forces a rebuild.
_HUGE = 1e6
_GROUP_INDEX = {"environment": ENVIRONMENT, "arm": 1, "gripper": GRIPPER, "held": HELD}


class PairTable:
    """Per-pair constants of one set of distance pairs (rebuilt when the checker's change)."""

    def __init__(self, checker: CollisionChecker, pairs: tuple[np.ndarray, ...]) -> None:
        model = checker.model
        g1, g2, allowance = pairs
        self.source = g1  # identity of the checker's cached arrays
        self.g1, self.g2, self.allowance = g1, g2, allowance
        types, rbound = model.geom_type, model.geom_rbound
        plane1, plane2 = types[g1] == _PLANE, types[g2] == _PLANE
        bounded = np.isin(types, _BOUNDED_TYPES)
        sphere = bounded[g1] & bounded[g2]
        plane = (plane1 & bounded[g2]) | (plane2 & bounded[g1])
        self.kind = np.where(sphere, SPHERE, np.where(plane, PLANE, UNBOUNDED)).astype(np.int8)
        self.sphere_rows = np.flatnonzero(sphere)
        self.plane_rows = np.flatnonzero(plane)
        self.unbounded_rows = np.flatnonzero(self.kind == UNBOUNDED)
        # Per row, the bound's two geoms and radius: (g1, g2, r1 + r2) for spheres and
        # (plane, other, r_other) for planes, so the height is along the plane's z axis.
        flip = plane & plane2
        self.bound_a = np.where(flip, g2, g1)
        self.bound_b = np.where(flip, g1, g2)
        self.radius = np.where(plane, rbound[self.bound_b], rbound[g1] + rbound[g2])
        s = self.sphere_rows
        self.sphere_ab = np.concatenate([g1[s], g2[s]])
        self.rsum = self.radius[s]
        self.aabb_center = np.ascontiguousarray(model.geom_aabb[:, :3])
        self.aabb_half = np.ascontiguousarray(model.geom_aabb[:, 3:])
        self.geoms, inverse = np.unique(np.concatenate([g1, g2]), return_inverse=True)
        #: Per pair, the indices of its two geoms in :attr:`geoms`.
        self.i1, self.i2 = inverse[: g1.size], inverse[g1.size :]
        self.motion_radius = np.where(bounded[self.geoms], rbound[self.geoms], _HUGE)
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
        self._limit_margin: float | None = None
        self._sphere_limit = np.zeros(0)

    def sphere_limit(self, margin: float) -> np.ndarray:
        """Per sphere row, ``(margin + r1 + r2)²``: centres closer than this are candidates."""
        if margin != self._limit_margin:
            self._sphere_limit = (margin + self.rsum) ** 2
            self._limit_margin = margin
        return self._sphere_limit


def box_gap(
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


def candidates(t: PairTable, data: mujoco.MjData, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """(rows, lower bounds) of every pair whose bound is below ``margin``.

    Spheres first; when they leave more than :data:`BOX_STAGE_MIN` candidates, the
    world-aligned boxes tighten those.
    """
    pos = data.geom_xpos
    parts_rows, parts_bound = [], []
    n = t.sphere_rows.size
    if n:
        centres = pos.take(t.sphere_ab, axis=0)
        diff = centres[:n] - centres[n:]
        square = np.einsum("ij,ij->i", diff, diff)
        near = np.flatnonzero(square < t.sphere_limit(margin))
        rows = t.sphere_rows.take(near)
        bound = tighten(t, data, rows, np.sqrt(square.take(near)) - t.rsum.take(near), margin)
        keep = np.flatnonzero(bound < margin)
        parts_rows.append(rows.take(keep))
        parts_bound.append(bound.take(keep))
    if t.plane_rows.size:
        bound = row_bounds(t, data, t.plane_rows)
        near = np.flatnonzero(bound < margin)
        parts_rows.append(t.plane_rows.take(near))
        parts_bound.append(bound.take(near))
    if t.unbounded_rows.size:
        parts_rows.append(t.unbounded_rows)
        parts_bound.append(np.full(t.unbounded_rows.size, -np.inf))
    if len(parts_rows) == 1:
        return parts_rows[0], parts_bound[0] - SLACK
    return np.concatenate(parts_rows), np.concatenate(parts_bound) - SLACK


def tighten(
    t: PairTable, data: mujoco.MjData, rows: np.ndarray, lower: np.ndarray, margin: float
) -> np.ndarray:
    """``lower`` raised by the box bound where more than :data:`BOX_STAGE_MIN` sphere rows
    are still under ``margin`` (a copy; the other entries are kept)."""
    near = np.flatnonzero((lower < margin) & (t.kind.take(rows) == SPHERE))
    if near.size <= BOX_STAGE_MIN:
        return lower
    picked = rows.take(near)
    box = box_gap(data, t.aabb_center, t.aabb_half, t.g1.take(picked), t.g2.take(picked))
    out = lower.copy()
    out[near] = np.maximum(lower.take(near), box)
    return out


def row_bounds(t: PairTable, data: mujoco.MjData, rows: np.ndarray) -> np.ndarray:
    """Sphere or plane bounds of ``rows`` (``-inf`` for unbounded pairs), without the slack."""
    pos = data.geom_xpos
    a, b = t.bound_a.take(rows), t.bound_b.take(rows)
    diff = pos.take(a, axis=0) - pos.take(b, axis=0)
    kind = t.kind.take(rows)
    if not kind.any():  # only spheres: the common case
        return np.sqrt(np.einsum("ij,ij->i", diff, diff)) - t.radius.take(rows)
    out = np.sqrt(np.einsum("ij,ij->i", diff, diff))
    planes = np.flatnonzero(kind == PLANE)
    if planes.size:  # the other geom's height along the plane's z axis
        normal = data.geom_xmat.take(a.take(planes), axis=0)[:, 6:9]
        out[planes] = -np.einsum("ij,ij->i", diff.take(planes, axis=0), normal)
    out -= t.radius.take(rows)
    out[kind == UNBOUNDED] = -np.inf
    return out


def poses(t: PairTable, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    """World positions (G, 3) and rotations (G, 9) of the table's geoms."""
    return data.geom_xpos.take(t.geoms, axis=0), data.geom_xmat.take(t.geoms, axis=0)


def shifts(
    t: PairTable, pos: np.ndarray, rot: np.ndarray, ref: tuple[np.ndarray, np.ndarray]
) -> np.ndarray:
    """Per table geom, how far any of its points can have moved since the poses ``ref``.

    A point at offset ``r`` (``|r| <= rbound``) from its geom's centre moves by at most
    ``|Δc| + rbound ||ΔR||₂``, and the Frobenius norm bounds ``||ΔR||₂``.
    """
    dp, dr = pos - ref[0], rot - ref[1]
    shift = np.sqrt(np.einsum("ij,ij->i", dp, dp))
    shift += t.motion_radius * np.sqrt(np.einsum("ij,ij->i", dr, dr))
    return shift

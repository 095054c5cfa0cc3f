"""Independent path certificate with python-fcl: swept volumes covered by inflated geoms.

For a straight joint-space segment ``q(s) = q0 + s (q1 - q0)``, no point of a geom driven by
arm joints ``0..k`` travels farther than ``mu = sum_i rho_i |dq_i|`` (``rho_i`` bounds the
point's distance to joint ``i``'s anchor over all configurations; 1 for slide joints). So
over any sub-interval, a geom stays inside its copy at the sub-interval midpoint inflated
by ``mu_sub / 2``. Each geom pair is checked with ``fcl.collide`` on copies inflated by a
fixed ``margin`` at sub-interval midpoints, bisecting until ``mu_sub / 2 <= margin`` (for
two robot geoms, only the joints between them count, against twice the margin). Pairs
whose swept bounding spheres cannot meet are dropped without calling FCL.

This is a sound certificate (up to FCL's boolean GJK test): a segment reported free never
brings two geoms into contact. An inflated hit is re-tested with the true geometry at the
same pose: an overlap is reported as ``"collision"``; otherwise the pair is refined down to
a fraction of the margin and reported as ``"near"`` (closer than about two margins, so not
certified) if no overlap shows up.

Why not ``fcl.continuousCollide``: with python-fcl 0.7 its conservative advancement missed
collisions in tests on the Menagerie Panda hulls (a hand lowered 2.7 cm into a table near
its edge with the default libccd solver; offset convex shapes under pure rotation with
either solver), and segfaults on convex ↔ halfspace with libccd, so it cannot serve as a
certificate (see docs/grasp-aware-collision.md).
"""

from __future__ import annotations

import itertools
import logging
from dataclasses import dataclass
from enum import StrEnum

import fcl
import mujoco
import numpy as np

from mj_manipulator.collision.checker import CollisionChecker

logger = logging.getLogger(__name__)

_GEOM = mujoco.mjtGeom
_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)
#: Default inflation (m) of moving geoms; also the scale of "near" reports.
DEFAULT_MARGIN = 0.001
_MIN_INTERVAL = 1e-7
_CUBE = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)


class ContinuousStatus(StrEnum):
    """Outcome of certifying a path or segment."""

    FREE = "free"
    COLLISION = "collision"  # the true geometry overlaps at a sampled pose
    NEAR = "near"  # within about two margins of contact: not certified, no overlap found


@dataclass(frozen=True)
class ContinuousContact:
    """The first problem found along a path: segment index, fraction in it, and the pair."""

    segment: int
    fraction: float
    status: ContinuousStatus
    geom1: str
    geom2: str
    body1: str
    body2: str


@dataclass(frozen=True)
class SegmentReport:
    """Result of certifying one segment, with the work it took."""

    contact: ContinuousContact | None
    samples: int
    fcl_tests: int

    @property
    def certified(self) -> bool:
        """True when the whole segment is proven collision-free."""
        return self.contact is None


def _convex(points: np.ndarray) -> fcl.Convex:
    """FCL convex polytope (outward triangles) of the convex hull of ``points``."""
    from scipy.spatial import ConvexHull  # scipy ships with toppra, a core dependency

    hull = ConvexHull(points)
    keep = hull.vertices
    remap = -np.ones(len(points), dtype=int)
    remap[keep] = np.arange(len(keep))
    verts = points[keep]
    faces = []
    for simplex, eq in zip(hull.simplices, hull.equations, strict=True):
        a, b, c = points[simplex]
        tri = remap[simplex]
        if np.dot(np.cross(b - a, c - a), eq[:3]) < 0:
            tri = tri[[0, 2, 1]]
        faces.append((3, *tri))
    return fcl.Convex(verts, len(faces), np.array(faces, dtype=int).ravel())


def fcl_geometry(model: mujoco.MjModel, geom: int, offset: float = 0.0) -> fcl.CollisionGeometry:
    """FCL shape of a MuJoCo geom grown by ``offset`` (m): a superset of geom ⊕ ball(offset).

    A negative offset shrinks primitives by that much (contained in the erosion); meshes
    are never shrunk (their hull is kept, which is stricter).
    """
    gtype, size = int(model.geom_type[geom]), model.geom_size[geom]
    grow = max(offset, -0.99 * float(np.min(size[np.nonzero(size)] if size.any() else [1.0])))
    if gtype == _GEOM.mjGEOM_SPHERE:
        return fcl.Sphere(size[0] + grow)
    if gtype == _GEOM.mjGEOM_CAPSULE:
        return fcl.Capsule(size[0] + grow, 2.0 * size[1])
    if gtype == _GEOM.mjGEOM_CYLINDER:
        return fcl.Cylinder(size[0] + grow, 2.0 * (size[1] + grow))
    if gtype == _GEOM.mjGEOM_BOX:
        return fcl.Box(*(2.0 * (size + grow)))
    if gtype == _GEOM.mjGEOM_ELLIPSOID:  # the bounding box of the ellipsoid, grown
        return fcl.Box(*(2.0 * (size + max(offset, 0.0))))
    if gtype == _GEOM.mjGEOM_PLANE:
        return fcl.Halfspace(np.array([0.0, 0.0, 1.0]), offset)
    if gtype == _GEOM.mjGEOM_MESH:
        mesh = int(model.geom_dataid[geom])
        start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        verts = model.mesh_vert[start : start + count].astype(float)
        if offset > 0.0:  # Minkowski sum with a cube of half-size offset contains the ball
            verts = (verts[:, None, :] + offset * _CUBE[None, :, :]).reshape(-1, 3)
        return _convex(verts)
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, geom) or f"geom{geom}"
    raise ValueError(f"geom {name!r} of type {gtype} is not supported by the FCL certificate")


class ContinuousCollisionChecker:
    """Certifies joint paths of one arm with python-fcl, with the rules of a CollisionChecker.

    The world and grasp state are frozen at construction (a snapshot of ``checker``); the
    checked pairs and allowances are the checker's :meth:`~CollisionChecker.distance_pairs`.
    Moving geoms are tested grown by ``margin`` (m); pairs are first tried with geoms grown
    by ``coarse_factors`` times the margin, which needs fewer samples when they are far.
    """

    def __init__(
        self,
        checker: CollisionChecker,
        *,
        margin: float = DEFAULT_MARGIN,
        coarse_factors: tuple[float, ...] = (16.0, 4.0),
    ) -> None:
        if not isinstance(checker, CollisionChecker):
            raise TypeError(f"checker must be a CollisionChecker, got {type(checker).__name__}")
        if not np.isfinite(margin) or margin <= 0:
            raise ValueError(f"margin must be > 0 (m), got {margin}")
        factors = sorted({float(f) for f in coarse_factors if f > 1.0}, reverse=True)
        self.checker = checker.snapshot()
        self.margin = float(margin)
        self.margins = np.array([f * margin for f in factors] + [margin])
        self.model = self.checker.model
        g1, g2, allowance = self.checker.distance_pairs()
        self._g1, self._g2, self._allowance = g1, g2, allowance
        self._driver = self.checker.geom_driving_joints()
        self._moving = np.array(
            [self.checker.geom_group(g) != "environment" for g in range(self.model.ngeom)]
        )
        self._build_reach()
        self._build_pair_tables()
        self._build_objects()
        self._request = fcl.CollisionRequest(gjk_solver_type=fcl.GJKSolverType.GST_INDEP)

    # ------------------------------------------------------------------ setup
    def _build_reach(self) -> None:
        """rho[g, i]: bound on the distance from joint i's anchor to any point of geom g."""
        model, checker = self.model, self.checker
        joint_ids = checker.joint_ids
        bodies = model.jnt_bodyid[joint_ids]
        for parent, child in itertools.pairwise(bodies):
            b = int(child)
            while b not in (0, int(parent)):
                b = int(model.body_parentid[b])
            if b != int(parent) and child != parent:
                raise ValueError("joint_names must list the arm joints from base to tip")
        data = checker.forward(None)
        anchors = data.xanchor[joint_ids]
        is_hinge = model.jnt_type[joint_ids] == _HINGE
        links = np.linalg.norm(np.diff(anchors, axis=0), axis=1)
        travel = np.where(is_hinge, 0.0, np.ptp(model.jnt_range[joint_ids], axis=1))
        links = links + travel[:-1]  # a slide joint stretches the chain by its travel
        rho = np.zeros((model.ngeom, len(joint_ids)))
        for g in np.unique(np.concatenate([self._g1, self._g2])):
            k = int(self._driver[g])
            if k < 0:
                continue
            reach = np.linalg.norm(data.geom_xpos[g] - anchors[k]) + model.geom_rbound[g]
            for i in range(k, -1, -1):
                rho[g, i] = reach if is_hinge[i] else 1.0
                if i > 0:
                    reach += links[i - 1]
        self._rho = rho

    def _build_pair_tables(self) -> None:
        """Per pair: which side moves, static-side bounds, and relative-motion reach rows."""
        model, moving, driver = self.model, self._moving, self._driver
        g1, g2 = self._g1, self._g2
        n, dof = len(g1), self._rho.shape[1]
        both = moving[g1] & moving[g2]
        mover = np.where(moving[g1], g1, g2)
        static = np.where(moving[g1], g2, g1)
        rel_rho = np.zeros((n, dof))
        for p in np.flatnonzero(both):
            a, b = int(g1[p]), int(g2[p])
            lo, hi, g = (
                (driver[a], driver[b], b) if driver[a] < driver[b] else (driver[b], driver[a], a)
            )
            rel_rho[p, lo + 1 : hi + 1] = self._rho[g, lo + 1 : hi + 1]
        data = self.checker.forward(None)
        is_plane = ~both & (model.geom_type[static] == _GEOM.mjGEOM_PLANE)
        box_center = np.zeros((n, 3))
        box_half = np.full((n, 3), np.inf)
        plane_normal = np.zeros((n, 3))
        plane_point = np.zeros((n, 3))
        for p in np.flatnonzero(~both):
            g = int(static[p])
            R = data.geom_xmat[g].reshape(3, 3)
            if is_plane[p]:
                plane_normal[p], plane_point[p] = R[:, 2], data.geom_xpos[g]
            else:  # world AABB of the static geom
                box_center[p] = data.geom_xpos[g] + R @ model.geom_aabb[g, :3]
                box_half[p] = np.abs(R) @ model.geom_aabb[g, 3:]
        self._both, self._mover, self._static = both, mover, static
        self._rel_rho, self._is_plane = rel_rho, is_plane
        self._box_center, self._box_half = box_center, box_half
        self._plane_normal, self._plane_point = plane_normal, plane_point

    def _build_objects(self) -> None:
        """FCL objects per pair: one grown copy per margin level, and the true shapes."""
        model = self.model
        cache: dict[tuple[int, float], fcl.CollisionObject] = {}

        def obj(g: int, offset: float) -> fcl.CollisionObject:
            key = (int(g), round(float(offset), 12))
            if key not in cache:
                cache[key] = fcl.CollisionObject(fcl_geometry(model, int(g), offset))
            return cache[key]

        levels, true = [], []
        for g1, g2, a in zip(self._g1, self._g2, self._allowance, strict=True):
            # Moving geoms are grown by the margin and shrunk by the pair's allowance.
            m1, m2 = bool(self._moving[g1]), bool(self._moving[g2])
            levels.append(
                [
                    (obj(g1, m - a if m1 else 0.0), obj(g2, m - a if m2 else 0.0))
                    for m in self.margins
                ]
            )
            true.append((obj(g1, -a if m1 else 0.0), obj(g2, -a if m2 else 0.0)))
        self._level_objects, self._true_objects = levels, true

    # ------------------------------------------------------------------ helpers
    def _touching(self, data: mujoco.MjData, pairs: np.ndarray, mu: np.ndarray) -> np.ndarray:
        """Mask of pairs whose swept bounding volumes may meet (``mu``: per-geom path bound)."""
        rb = self.model.geom_rbound
        pos = data.geom_xpos
        slack = self.margins[0] + 1e-6
        g1, g2 = self._g1[pairs], self._g2[pairs]
        mover = self._mover[pairs]
        radius = rb[mover] + 0.5 * mu[mover] + slack
        out = np.empty(len(pairs), dtype=bool)
        both = self._both[pairs]
        if both.any():
            a, b = g1[both], g2[both]
            reach = rb[a] + rb[b] + 0.5 * (mu[a] + mu[b]) + 2.0 * slack
            out[both] = np.linalg.norm(pos[a] - pos[b], axis=1) < reach
        plane = self._is_plane[pairs]
        if plane.any():
            sel = pairs[plane]
            height = np.einsum(
                "ij,ij->i", self._plane_normal[sel], pos[mover[plane]] - self._plane_point[sel]
            )
            out[plane] = height < radius[plane]
        box = ~both & ~plane
        if box.any():
            sel = pairs[box]
            gap = np.abs(pos[mover[box]] - self._box_center[sel]) - self._box_half[sel]
            out[box] = np.linalg.norm(np.maximum(gap, 0.0), axis=1) < radius[box]
        return out

    def _collide(self, objects, data: mujoco.MjData, g1: int, g2: int) -> bool:
        o1, o2 = objects
        o1.setTransform(fcl.Transform(data.geom_xmat[g1].reshape(3, 3), data.geom_xpos[g1]))
        o2.setTransform(fcl.Transform(data.geom_xmat[g2].reshape(3, 3), data.geom_xpos[g2]))
        return fcl.collide(o1, o2, self._request, fcl.CollisionResult()) > 0

    def _name(self, obj: mujoco.mjtObj, idx: int) -> str:
        return mujoco.mj_id2name(self.model, obj, idx) or f"#{idx}"

    def _contact(
        self, segment: int, s: float, status: ContinuousStatus, p: int
    ) -> ContinuousContact:
        g1, g2 = int(self._g1[p]), int(self._g2[p])
        body = self.model.geom_bodyid
        return ContinuousContact(
            segment=segment,
            fraction=float(s),
            status=status,
            geom1=self._name(mujoco.mjtObj.mjOBJ_GEOM, g1),
            geom2=self._name(mujoco.mjtObj.mjOBJ_GEOM, g2),
            body1=self._name(mujoco.mjtObj.mjOBJ_BODY, int(body[g1])),
            body2=self._name(mujoco.mjtObj.mjOBJ_BODY, int(body[g2])),
        )

    # ------------------------------------------------------------------ certification
    def check_segment(self, q_from, q_to, *, segment: int = 0) -> SegmentReport:
        """Certify the straight segment ``q_from -> q_to``; report a problem, if any.

        A collision is reported in preference to a near miss, and the earliest sampled
        collision wins (its fraction is accurate to the local sample spacing).
        """
        q0 = self.checker._as_q(q_from)
        dq = self.checker._as_q(q_to) - q0
        last = len(self.margins) - 1
        fine = 0.125 * self.margin
        samples = tests = 0
        near: ContinuousContact | None = None
        hit: ContinuousContact | None = None
        n = len(self._g1)
        # (s0, s1, pair indices, margin level per pair, refining flag per pair)
        stack = [(0.0, 1.0, np.arange(n), np.zeros(n, dtype=int), np.zeros(n, dtype=bool))]
        while stack:
            s0, s1, pairs, level, refining = stack.pop()
            if hit is not None and s0 >= hit.fraction:
                continue  # a collision was already found earlier than this interval
            h, sm = s1 - s0, 0.5 * (s0 + s1)
            data = self.checker.forward_unchecked(q0 + sm * dq)
            samples += 1
            step = np.abs(h * dq)
            mu = self._rho @ step
            keep = self._touching(data, pairs, mu)
            pairs, level, refining = pairs[keep], level[keep], refining[keep]
            if pairs.size == 0:
                continue
            both = self._both[pairs]
            need = 0.5 * np.where(both, self._rel_rho[pairs] @ step, mu[self._mover[pairs]])
            scale = np.where(both, 2.0, 1.0)  # two grown geoms cover twice the relative sweep
            split = np.zeros(pairs.size, dtype=bool)
            for k in range(pairs.size):
                p = int(pairs[k])
                g1, g2 = int(self._g1[p]), int(self._g2[p])
                budget = fine if refining[k] else self.margins[level[k]] * scale[k]
                if need[k] > budget:
                    if h > _MIN_INTERVAL:
                        split[k] = True
                    elif near is None:  # cannot be resolved: do not certify it
                        near = self._contact(segment, sm, ContinuousStatus.NEAR, p)
                    continue
                # Try the grown copies from coarse to fine while the sweep allows it.
                grown_hit = True
                while grown_hit:
                    tests += 1
                    grown_hit = self._collide(self._level_objects[p][level[k]], data, g1, g2)
                    if not grown_hit or level[k] == last:
                        break
                    level[k] += 1
                    if need[k] > self.margins[level[k]] * scale[k]:
                        break
                if not grown_hit:
                    continue
                if level[k] < last:
                    split[k] = True  # finer copies need a shorter sweep
                    continue
                tests += 1
                if self._collide(self._true_objects[p], data, g1, g2):
                    if hit is None or sm < hit.fraction:
                        hit = self._contact(segment, sm, ContinuousStatus.COLLISION, p)
                    break
                if refining[k] or h <= _MIN_INTERVAL:
                    if near is None:
                        near = self._contact(segment, sm, ContinuousStatus.NEAR, p)
                    continue
                refining[k] = True
                split[k] = True
            if split.any():
                nxt = (pairs[split], level[split], refining[split])
                stack.append((sm, s1, *nxt))  # the right half waits: the left goes first
                stack.append((s0, sm, *nxt))
        return SegmentReport(hit if hit is not None else near, samples, tests)

    def check_path(self, path) -> ContinuousContact | None:
        """First collision (or near miss) along a joint path of shape (N, dof), or None."""
        path = np.asarray(path, dtype=float)
        if path.ndim != 2 or path.shape[1] != self.checker.dof or path.shape[0] < 1:
            raise ValueError(f"path must have shape (N, {self.checker.dof}), got {path.shape}")
        if path.shape[0] == 1:
            path = np.vstack([path, path])
        for i in range(path.shape[0] - 1):
            report = self.check_segment(path[i], path[i + 1], segment=i)
            if report.contact is not None:
                return report.contact
        return None

"""How closely one model's primitive collision geoms follow another model's link meshes.

A reference model (e.g. a Menagerie robot) gives, per body, a cloud of mesh vertices and the
convex hulls of those meshes (MuJoCo collides meshes through their hulls, so the hulls are the
reference envelope). A candidate model (a built-in robot with the same body names) gives the
primitive geoms (spheres, capsules, cylinders, boxes) of the same body. Both are taken in the
body frame, so the two models are compared link by link, independent of any configuration.

Per body the comparison reports the share of reference vertices inside the primitives, the
share within a tolerance of them (the coverage), and, by Monte-Carlo sampling, the volume of
the primitives lying outside every reference hull (the excess).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from mj_manipulator.core.mujoco_model import name_to_id
from mj_manipulator.core.transforms import quat_to_matrix
from mj_manipulator.core.validation import integer, non_negative

_SPHERE = int(mujoco.mjtGeom.mjGEOM_SPHERE)
_CAPSULE = int(mujoco.mjtGeom.mjGEOM_CAPSULE)
_CYLINDER = int(mujoco.mjtGeom.mjGEOM_CYLINDER)
_BOX = int(mujoco.mjtGeom.mjGEOM_BOX)
_MESH = int(mujoco.mjtGeom.mjGEOM_MESH)
#: A vertex this close outside a primitive (m) counts as inside it (float32 mesh vertices).
_ON_SURFACE = 1e-6
#: Primitive geom types whose signed distance :func:`primitive_distance` knows.
PRIMITIVE_TYPES = (_SPHERE, _CAPSULE, _CYLINDER, _BOX)


@dataclass(frozen=True)
class LinkEnvelope:
    """Coverage of one body's reference mesh vertices by the candidate's primitives."""

    body: str
    vertices: int
    #: Share of reference vertices inside the primitives or within ``tolerance`` of them.
    coverage: float
    #: Share of reference vertices strictly inside the primitives.
    inside: float
    tolerance: float
    #: Volume of the union of the reference hulls (m³, Monte-Carlo).
    reference_volume: float
    #: Volume of the union of the candidate primitives (m³, Monte-Carlo).
    primitive_volume: float
    #: Volume of the primitives outside every reference hull (m³, Monte-Carlo).
    excess_volume: float

    @property
    def excess_ratio(self) -> float:
        """Excess volume as a share of the reference volume."""
        return self.excess_volume / self.reference_volume if self.reference_volume else 0.0


def collidable_mesh_spec(spec: mujoco.MjSpec, groups: Sequence[int] | None = None) -> mujoco.MjSpec:
    """A copy of ``spec`` whose mesh geoms (in ``groups``) collide, so their hulls get built."""
    out = spec.copy()
    for geom in out.geoms:
        if geom.type == mujoco.mjtGeom.mjGEOM_MESH and (groups is None or geom.group in groups):
            geom.contype = 1
            geom.conaffinity = 1
    return out


def _geom_frame(
    model: mujoco.MjModel, geom: int, data: mujoco.MjData | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Rotation and position of a geom in its body frame, or in the world with ``data``."""
    if data is None:
        return quat_to_matrix(model.geom_quat[geom]), model.geom_pos[geom].copy()
    return data.geom_xmat[geom].reshape(3, 3).copy(), data.geom_xpos[geom].copy()


def body_geoms(
    model: mujoco.MjModel, body: str, *, types: Sequence[int], groups: Sequence[int] | None = None
) -> list[int]:
    """Ids of the geoms of ``body`` with a type in ``types`` (and a group in ``groups``)."""
    bid = name_to_id(model, mujoco.mjtObj.mjOBJ_BODY, body, "body")
    out = []
    for g in range(model.ngeom):
        if model.geom_bodyid[g] != bid or int(model.geom_type[g]) not in types:
            continue
        if groups is None or int(model.geom_group[g]) in groups:
            out.append(g)
    return out


def mesh_vertices(
    model: mujoco.MjModel, geom: int, data: mujoco.MjData | None = None
) -> np.ndarray:
    """Vertices of a mesh geom's mesh in its body frame (world frame with ``data``), (N, 3)."""
    mesh = int(model.geom_dataid[geom])
    adr, num = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
    R, p = _geom_frame(model, geom, data)
    return model.mesh_vert[adr : adr + num] @ R.T + p


def mesh_hull_planes(
    model: mujoco.MjModel, geom: int, data: mujoco.MjData | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Outward normals (F, 3) and offsets (F,) of a mesh geom's convex hull, body frame.

    With ``data`` the planes are in the world frame instead.

    A point ``x`` is inside the hull when ``normals @ x <= offsets`` for every face. Needs
    the compiled hull (``mesh_graph``), which MuJoCo builds for colliding mesh geoms only
    (see :func:`collidable_mesh_spec`).
    """
    mesh = int(model.geom_dataid[geom])
    adr = int(model.mesh_graphadr[mesh])
    if adr < 0:
        raise ValueError(f"mesh of geom {geom} has no compiled hull (make the geom collide)")
    graph = model.mesh_graph
    numvert, numface = int(graph[adr]), int(graph[adr + 1])
    start = adr + 2 + 2 * numvert + numvert + 3 * numface
    faces = graph[start : start + 3 * numface].reshape(numface, 3)
    vadr, vnum = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
    verts = model.mesh_vert[vadr : vadr + vnum].astype(float)
    a, b, c = verts[faces[:, 0]], verts[faces[:, 1]], verts[faces[:, 2]]
    normals = np.cross(b - a, c - a)
    lengths = np.linalg.norm(normals, axis=1)
    keep = lengths > 1e-12
    normals = normals[keep] / lengths[keep, None]
    offsets = np.einsum("ij,ij->i", normals, a[keep])
    centroid = verts.mean(axis=0)
    flip = normals @ centroid > offsets  # orient every face away from the centroid
    normals[flip] *= -1.0
    offsets[flip] *= -1.0
    R, p = _geom_frame(model, geom, data)
    normals_out = normals @ R.T
    return normals_out, offsets + normals_out @ p


def primitive_distance(
    model: mujoco.MjModel,
    geoms: Sequence[int],
    points: np.ndarray,
    data: mujoco.MjData | None = None,
) -> np.ndarray:
    """Signed distance (m) of ``points`` (N, 3) to the union of primitive geoms.

    Points are in the geoms' body frame, or in the world frame when ``data`` is given.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    best = np.full(pts.shape[0], np.inf)
    for g in geoms:
        R, p = _geom_frame(model, g, data)
        local = (pts - p) @ R
        kind = int(model.geom_type[g])
        size = model.geom_size[g]
        if kind == _SPHERE:
            d = np.linalg.norm(local, axis=1) - size[0]
        elif kind == _CAPSULE:
            z = np.clip(local[:, 2], -size[1], size[1])
            d = np.linalg.norm(local - np.c_[np.zeros((len(z), 2)), z], axis=1) - size[0]
        elif kind == _CYLINDER:
            q = np.c_[np.hypot(local[:, 0], local[:, 1]) - size[0], np.abs(local[:, 2]) - size[1]]
            d = np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)
        elif kind == _BOX:
            q = np.abs(local) - size
            d = np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)
        else:
            raise ValueError(f"geom {g}: type {kind} is not a primitive")
        best = np.minimum(best, d)
    return best


def _primitive_bounds(
    model: mujoco.MjModel, geoms: Sequence[int], data: mujoco.MjData | None
) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for g in geoms:
        R, p = _geom_frame(model, g, data)
        size = model.geom_size[g]
        kind = int(model.geom_type[g])
        if kind == _SPHERE:
            half = np.full(3, size[0])
        elif kind in (_CAPSULE, _CYLINDER):
            half = np.array([size[0], size[0], size[1] + (size[0] if kind == _CAPSULE else 0.0)])
        else:
            half = size[:3].copy()
        extent = np.abs(R) @ half
        lo, hi = np.minimum(lo, p - extent), np.maximum(hi, p + extent)
    return lo, hi


def _colliding_primitives(
    model: mujoco.MjModel, bodies: Sequence[str], groups: Sequence[int] | None
) -> list[int]:
    out = []
    for body in bodies:
        for g in body_geoms(model, body, types=PRIMITIVE_TYPES, groups=groups):
            if model.geom_contype[g] or model.geom_conaffinity[g]:
                out.append(g)
    if not out:
        raise ValueError(f"candidate bodies {list(bodies)} have no colliding primitive geoms")
    return out


def _reference_meshes(
    model: mujoco.MjModel, bodies: Sequence[str], groups: Sequence[int] | None
) -> list[int]:
    out = [g for body in bodies for g in body_geoms(model, body, types=(_MESH,), groups=groups)]
    if not out:
        raise ValueError(f"reference bodies {list(bodies)} have no mesh geoms in groups {groups}")
    return out


def _measure(
    label: str,
    reference: tuple[mujoco.MjModel, list[int], mujoco.MjData | None],
    candidate: tuple[mujoco.MjModel, list[int], mujoco.MjData | None],
    tolerance: float,
    samples: int,
    seed: int,
) -> LinkEnvelope:
    """Coverage and Monte-Carlo volumes of reference meshes against candidate primitives."""
    tol = non_negative(tolerance, "tolerance")
    n = integer(samples, "samples", minimum=1000)
    ref_model, ref_geoms, ref_data = reference
    cand_model, cand_geoms, cand_data = candidate
    verts = np.vstack([mesh_vertices(ref_model, g, ref_data) for g in ref_geoms])
    dist = primitive_distance(cand_model, cand_geoms, verts, cand_data)
    hulls = [mesh_hull_planes(ref_model, g, ref_data) for g in ref_geoms]
    lo, hi = _primitive_bounds(cand_model, cand_geoms, cand_data)
    lo, hi = np.minimum(lo, verts.min(axis=0)), np.maximum(hi, verts.max(axis=0))
    pts = np.random.default_rng(seed).uniform(lo, hi, size=(n, 3))
    in_prims = primitive_distance(cand_model, cand_geoms, pts, cand_data) <= 0.0
    in_ref = np.zeros(n, dtype=bool)
    for normals, offsets in hulls:
        in_ref |= np.all(pts @ normals.T <= offsets + 1e-9, axis=1)
    cell = float(np.prod(hi - lo)) / n
    return LinkEnvelope(
        body=label,
        vertices=int(verts.shape[0]),
        coverage=float(np.mean(dist <= tol)),
        inside=float(np.mean(dist <= _ON_SURFACE)),
        tolerance=tol,
        reference_volume=cell * int(in_ref.sum()),
        primitive_volume=cell * int(in_prims.sum()),
        excess_volume=cell * int((in_prims & ~in_ref).sum()),
    )


def compare_body(
    reference: mujoco.MjModel,
    candidate: mujoco.MjModel,
    body: str,
    *,
    reference_groups: Sequence[int] | None = None,
    candidate_groups: Sequence[int] | None = None,
    tolerance: float = 0.005,
    samples: int = 200_000,
    seed: int = 0,
) -> LinkEnvelope:
    """Compare ``body``'s reference meshes with the candidate's colliding primitives.

    Both are taken in the body frame, so the models need the same body frames but no
    common configuration. ``reference_groups`` picks the reference mesh geoms by geom group
    (None: every mesh geom of the body); the candidate's geoms are its primitives with
    contype or conaffinity set (in ``candidate_groups`` when given). Every reference mesh
    needs a compiled hull.
    """
    ref = _reference_meshes(reference, [body], reference_groups)
    cand = _colliding_primitives(candidate, [body], candidate_groups)
    return _measure(body, (reference, ref, None), (candidate, cand, None), tolerance, samples, seed)


def compare_posed(
    reference: tuple[mujoco.MjModel, mujoco.MjData],
    candidate: tuple[mujoco.MjModel, mujoco.MjData],
    reference_bodies: Sequence[str],
    candidate_bodies: Sequence[str],
    *,
    label: str = "",
    reference_groups: Sequence[int] | None = None,
    tolerance: float = 0.005,
    samples: int = 200_000,
    seed: int = 0,
) -> LinkEnvelope:
    """Compare groups of bodies of two posed models in the world frame.

    For mechanisms whose bodies differ between the models (a linkage modelled with fewer
    links): pose both (``mj_kinematics``) in matching configurations, then compare the
    reference bodies' meshes with the candidate bodies' colliding primitives.
    """
    ref_model, ref_data = reference
    cand_model, cand_data = candidate
    ref = _reference_meshes(ref_model, reference_bodies, reference_groups)
    cand = _colliding_primitives(cand_model, candidate_bodies, None)
    name = label or "+".join(candidate_bodies)
    return _measure(
        name, (ref_model, ref, ref_data), (cand_model, cand, cand_data), tolerance, samples, seed
    )

"""Triangle meshes and colours of MuJoCo geoms, for drawing a model in a browser.

Every visible geom type becomes an (vertices, faces) pair in the geom's own frame: boxes,
spheres, capsules, cylinders and ellipsoids are tessellated here, planes become a flat
quad, and mesh geoms take their triangles from ``model.mesh_vert`` / ``model.mesh_face``.
Colours follow MuJoCo's rule: a geom with a material and the default ``rgba`` shows the
material's colour, otherwise its own ``geom_rgba``.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

#: The ``rgba`` a geom gets when its XML sets none (MuJoCo's default).
DEFAULT_GEOM_RGBA = (0.5, 0.5, 0.5, 1.0)
#: Geom groups MuJoCo's own viewer shows by default.
VISIBLE_GROUPS = (0, 1, 2)
#: Half size (m) of the quad drawn for an infinite plane (size 0 in the model).
INFINITE_PLANE_HALF_SIZE = 3.0

Triangles = tuple[np.ndarray, np.ndarray]


@dataclass(frozen=True)
class GeomLook:
    """Colour (0-255 RGB) and opacity (0-1) a geom is drawn with."""

    rgb: tuple[int, int, int]
    opacity: float


def box_mesh(half: np.ndarray) -> Triangles:
    """Vertices and outward-wound triangles of a box with half sizes ``half``."""
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    faces = np.array(
        [
            [0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5],  # -x, +x
            [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],  # -y, +y
            [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3],  # -z, +z
        ]
    )  # fmt: skip
    return corners * np.asarray(half, dtype=float), faces


def sphere_mesh(radius: float, rings: int = 12, segments: int = 24) -> Triangles:
    """A UV sphere of ``radius`` (outward-wound)."""
    theta = np.linspace(0.0, np.pi, rings + 1)
    phi = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    vertices = radius * np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)
    vertices = vertices.reshape(-1, 3)
    faces = []
    for i in range(rings):
        for j in range(segments):
            a, b = i * segments + j, i * segments + (j + 1) % segments
            c, d = a + segments, b + segments
            faces += [[a, c, d], [a, d, b]]
    return vertices, np.array(faces)


def cylinder_mesh(radius: float, half_height: float, segments: int = 32) -> Triangles:
    """A closed cylinder along z (outward-wound)."""
    phi = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    ring = np.stack([radius * np.cos(phi), radius * np.sin(phi)], -1)
    bottom = np.column_stack([ring, np.full(segments, -half_height)])
    top = np.column_stack([ring, np.full(segments, half_height)])
    vertices = np.vstack([bottom, top, [[0, 0, -half_height], [0, 0, half_height]]])
    nb, nt = 2 * segments, 2 * segments + 1
    faces = []
    for j in range(segments):
        k = (j + 1) % segments
        faces += [[j, k, segments + k], [j, segments + k, segments + j]]
        faces += [[nb, k, j], [nt, segments + j, segments + k]]
    return vertices, np.array(faces)


def capsule_mesh(radius: float, half_length: float) -> Triangles:
    """A capsule along z: a sphere whose upper and lower halves are pushed apart."""
    vertices, faces = sphere_mesh(radius)
    vertices = vertices.copy()
    vertices[:, 2] += np.where(vertices[:, 2] >= 0.0, half_length, -half_length)
    return vertices, faces


def plane_mesh(half_x: float, half_y: float) -> Triangles:
    """A quad in the z = 0 plane facing +z; zero sizes (infinite planes) get a fixed size."""
    hx = half_x if half_x > 0 else INFINITE_PLANE_HALF_SIZE
    hy = half_y if half_y > 0 else INFINITE_PLANE_HALF_SIZE
    vertices = np.array([[-hx, -hy, 0.0], [hx, -hy, 0.0], [hx, hy, 0.0], [-hx, hy, 0.0]])
    return vertices, np.array([[0, 1, 2], [0, 2, 3]])


def geom_mesh(model: mujoco.MjModel, geom: int) -> Triangles | None:
    """Triangles of one geom in its own frame, or None for types not drawn (height fields)."""
    kind = int(model.geom_type[geom])
    size = np.asarray(model.geom_size[geom], dtype=float)
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return box_mesh(size)
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return sphere_mesh(float(size[0]))
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return cylinder_mesh(float(size[0]), float(size[1]))
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return capsule_mesh(float(size[0]), float(size[1]))
    if kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        vertices, faces = sphere_mesh(1.0)
        return vertices * size, faces
    if kind == mujoco.mjtGeom.mjGEOM_PLANE:
        return plane_mesh(float(size[0]), float(size[1]))
    if kind == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = int(model.geom_dataid[geom])
        if mesh < 0:
            return None
        v0, nv = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
        f0, nf = int(model.mesh_faceadr[mesh]), int(model.mesh_facenum[mesh])
        return model.mesh_vert[v0 : v0 + nv].copy(), model.mesh_face[f0 : f0 + nf].copy()
    return None


def simplify_mesh(vertices: np.ndarray, faces: np.ndarray, cell: float) -> Triangles:
    """Fewer triangles by vertex clustering: vertices in one ``cell``-sized grid cube merge
    (at their mean), and triangles that collapse or repeat are dropped. Winding is kept."""
    vertices = np.asarray(vertices, dtype=float).reshape(-1, 3)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if not cell > 0 or len(vertices) == 0:
        return vertices, faces
    keys = np.floor(vertices / cell).astype(np.int64)
    _, inverse = np.unique(keys, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    counts = np.bincount(inverse)
    merged = np.zeros((len(counts), 3))
    np.add.at(merged, inverse, vertices)
    merged /= counts[:, None]
    tri = inverse[faces]
    tri = tri[(tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 0] != tri[:, 2])]
    _, first = np.unique(np.sort(tri, axis=1), axis=0, return_index=True)
    return merged, tri[np.sort(first)]


def geom_rgba(model: mujoco.MjModel, geom: int) -> np.ndarray:
    """RGBA (0-1) a geom is rendered with: its material's unless it sets its own."""
    rgba = np.asarray(model.geom_rgba[geom], dtype=float)
    material = int(model.geom_matid[geom])
    if material >= 0 and np.allclose(rgba, DEFAULT_GEOM_RGBA):
        return np.asarray(model.mat_rgba[material], dtype=float)
    return rgba


def geom_look(model: mujoco.MjModel, geom: int) -> GeomLook:
    """The colour and opacity to draw one geom with."""
    rgba = np.clip(geom_rgba(model, geom), 0.0, 1.0)
    r, g, b = (int(np.rint(255 * c)) for c in rgba[:3])
    return GeomLook((r, g, b), float(rgba[3]))


def is_visible_geom(model: mujoco.MjModel, geom: int) -> bool:
    """True for a geom MuJoCo's viewer shows by default: visible group, not transparent."""
    if int(model.geom_group[geom]) not in VISIBLE_GROUPS:
        return False
    return float(geom_rgba(model, geom)[3]) > 0.0


def visible_geoms(model: mujoco.MjModel) -> list[int]:
    """Ids of every geom drawn in the browser, in model order."""
    return [g for g in range(model.ngeom) if is_visible_geom(model, g)]


def geom_local_pose(model: mujoco.MjModel, geom: int) -> tuple[np.ndarray, np.ndarray]:
    """(position, wxyz quaternion) of a geom in its body's frame (model constants)."""
    return (
        np.asarray(model.geom_pos[geom], dtype=float).copy(),
        np.asarray(model.geom_quat[geom], dtype=float).copy(),
    )

"""Envelope comparison: primitive signed distances, hull planes, coverage and excess volume."""

from __future__ import annotations

import itertools

import mujoco
import numpy as np
import pytest

from mj_manipulator.world.models.envelope import (
    collidable_mesh_spec,
    compare_body,
    mesh_hull_planes,
    mesh_vertices,
    primitive_distance,
)

_CUBE = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))
#: Outward triangles of the cube (vertex index = 4 x + 2 y + z over the corner signs).
_CUBE_FACES = [0, 1, 3, 0, 3, 2, 4, 6, 7, 4, 7, 5, 0, 4, 5, 0, 5, 1,
               2, 3, 7, 2, 7, 6, 0, 2, 6, 0, 6, 4, 1, 5, 7, 1, 7, 3]  # fmt: skip


def _reference(half: float = 0.05) -> mujoco.MjSpec:
    """A body ``link`` with a visual (non-colliding) cube mesh of half-size ``half``."""
    spec = mujoco.MjSpec()
    mesh = spec.add_mesh(name="cube")
    mesh.uservert = (_CUBE * half).ravel().tolist()
    mesh.userface = _CUBE_FACES
    body = spec.worldbody.add_body(name="link", pos=[0.3, 0.0, 0.0])
    body.add_joint(name="j", type=mujoco.mjtJoint.mjJNT_HINGE)
    geom = body.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname="cube", pos=[0.0, 0.0, 0.1])
    geom.contype = geom.conaffinity = 0
    return spec


def _candidate(*shapes: tuple) -> mujoco.MjModel:
    spec = mujoco.MjSpec()
    body = spec.worldbody.add_body(name="link")
    body.add_joint(name="j", type=mujoco.mjtJoint.mjJNT_HINGE)
    body.explicitinertial = True
    body.mass, body.inertia = 1.0, [1e-3, 1e-3, 1e-3]
    for kind, size, pos in shapes:
        body.add_geom(type=kind, size=size, pos=pos)
    return spec.compile()


def test_primitive_signed_distances():
    model = _candidate(
        (mujoco.mjtGeom.mjGEOM_SPHERE, [0.1, 0, 0], [0, 0, 0]),
        (mujoco.mjtGeom.mjGEOM_BOX, [0.1, 0.2, 0.3], [1, 0, 0]),
        (mujoco.mjtGeom.mjGEOM_CAPSULE, [0.1, 0.5, 0], [0, 1, 0]),
        (mujoco.mjtGeom.mjGEOM_CYLINDER, [0.1, 0.5, 0], [0, -1, 0]),
    )
    sphere, box, capsule, cylinder = range(4)
    assert primitive_distance(model, [sphere], [[0.3, 0, 0]])[0] == pytest.approx(0.2)
    assert primitive_distance(model, [box], [[1, 0, 0]])[0] == pytest.approx(-0.1)
    assert primitive_distance(model, [box], [[1.4, 0.5, 0]])[0] == pytest.approx(np.hypot(0.3, 0.3))
    assert primitive_distance(model, [capsule], [[0, 1, 0.7]])[0] == pytest.approx(0.1)
    assert primitive_distance(model, [cylinder], [[0, -1, 0.7]])[0] == pytest.approx(0.2)
    assert primitive_distance(model, [cylinder], [[0.3, -1, 0]])[0] == pytest.approx(0.2)
    both = primitive_distance(model, [sphere, box], [[0.3, 0, 0]])[0]
    assert both == pytest.approx(0.2)  # the nearer of the two (the box face is 0.6 away)


def test_hull_planes_need_a_collidable_mesh_and_enclose_the_vertices():
    spec = _reference()
    with pytest.raises(ValueError, match="no compiled hull"):
        mesh_hull_planes(spec.compile(), 0)
    with pytest.raises(ValueError, match="no compiled hull"):  # only group 3 made collidable
        mesh_hull_planes(collidable_mesh_spec(spec, (3,)).compile(), 0)
    model = collidable_mesh_spec(spec).compile()
    normals, offsets = mesh_hull_planes(model, 0)
    verts = mesh_vertices(model, 0)
    np.testing.assert_allclose(verts.mean(axis=0), [0.0, 0.0, 0.1], atol=1e-9)
    assert (verts @ normals.T - offsets).max() < 1e-9
    assert np.all(np.array([0.0, 0.0, 0.1]) @ normals.T < offsets)  # centre inside


def test_cube_against_box_sphere_and_too_small_box():
    reference = collidable_mesh_spec(_reference(half=0.05)).compile()
    exact = _candidate((mujoco.mjtGeom.mjGEOM_BOX, [0.05, 0.05, 0.05], [0, 0, 0.1]))
    result = compare_body(reference, exact, "link", samples=50_000)
    assert result.vertices == 8 and result.coverage == 1.0 and result.inside == 1.0
    assert result.reference_volume == pytest.approx(0.1**3, rel=0.03)
    assert result.excess_ratio < 0.02
    ball = _candidate((mujoco.mjtGeom.mjGEOM_SPHERE, [0.05 * np.sqrt(3), 0, 0], [0, 0, 0.1]))
    result = compare_body(reference, ball, "link", samples=50_000)
    assert result.coverage == 1.0
    expected = (4 / 3 * np.pi * (0.05 * np.sqrt(3)) ** 3 - 0.1**3) / 0.1**3
    assert result.excess_ratio == pytest.approx(expected, rel=0.05)
    short = _candidate((mujoco.mjtGeom.mjGEOM_BOX, [0.044, 0.05, 0.05], [0, 0, 0.1]))
    assert compare_body(reference, short, "link", tolerance=0.005).coverage == 0.0
    assert compare_body(reference, short, "link", tolerance=0.007).coverage == 1.0


def test_bodies_without_geoms_are_reported():
    reference = collidable_mesh_spec(_reference()).compile()
    empty = _candidate()
    with pytest.raises(ValueError, match="no colliding primitive"):
        compare_body(reference, empty, "link")
    with pytest.raises(ValueError, match="no mesh geoms"):
        compare_body(reference, empty, "link", reference_groups=(3,))
    with pytest.raises(ValueError, match="no body named"):
        compare_body(reference, empty, "other")

"""Geom meshes and colours: every drawable type tessellates closed and outward; colours
follow the material unless the geom sets its own; hidden groups and clear geoms are skipped."""

import mujoco
import numpy as np
import pytest

from mj_manipulator.apps.web.geometry import (
    geom_look,
    geom_mesh,
    is_visible_geom,
    plane_mesh,
    simplify_mesh,
    sphere_mesh,
    visible_geoms,
)


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    return float(np.sum(np.einsum("ij,ij->i", a, np.cross(b, c)))) / 6.0


@pytest.fixture
def model(geom_model):
    return geom_model[0]


@pytest.mark.parametrize(
    ("name", "volume", "rel"),
    [
        ("box", 0.1**3, 1e-12),
        ("sphere", 4 / 3 * np.pi * 0.04**3, 0.05),
        ("capsule", 4 / 3 * np.pi * 0.02**3 + np.pi * 0.02**2 * 0.1, 0.05),
        ("cylinder", np.pi * 0.03**2 * 0.08, 0.01),
        ("ellipsoid", 4 / 3 * np.pi * 0.03 * 0.02 * 0.01, 0.05),
        ("mesh", 0.1**3 / 6, 1e-6),  # float32 vertices
    ],
)
def test_solids_are_closed_and_outward(model, name, volume, rel):
    vertices, faces = geom_mesh(model, model.geom(name).id)
    assert faces.max() < len(vertices)
    assert signed_volume(vertices, faces) == pytest.approx(volume, rel=rel)


def test_planes_become_a_quad_facing_up(model):
    vertices, faces = geom_mesh(model, model.geom("floor").id)
    assert len(faces) == 2 and np.allclose(vertices[:, 2], 0.0)
    a, b, c = vertices[faces[0]]
    assert np.cross(b - a, c - a)[2] > 0
    v, _ = plane_mesh(0.5, 0.25)
    assert np.allclose(np.abs(v).max(axis=0)[:2], [0.5, 0.25])


def test_colours_follow_rgba_or_material(model):
    assert geom_look(model, model.geom("box").id).rgb == (255, 0, 0)
    assert geom_look(model, model.geom("mesh").id).rgb == (26, 204, 51)  # the material
    assert geom_look(model, model.geom("sphere").id).rgb == (128, 128, 128)  # default


def test_hidden_groups_and_clear_geoms_are_not_drawn(model):
    shown = {model.geom(g).name for g in visible_geoms(model)}
    assert {"floor", "table", "box", "sphere", "capsule", "cylinder", "ellipsoid", "mesh"} <= shown
    assert not is_visible_geom(model, model.geom("hidden").id)
    assert not is_visible_geom(model, model.geom("clear").id)


def test_height_fields_are_skipped():
    spec = mujoco.MjSpec()
    hfield = spec.add_hfield(name="h", size=[1, 1, 0.1, 0.1], nrow=2, ncol=2)
    hfield.userdata = [0.0, 0.0, 0.0, 0.0]
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname="h")
    assert geom_mesh(spec.compile(), 0) is None


def test_simplify_merges_close_vertices_and_keeps_the_shape():
    vertices, faces = sphere_mesh(0.1, rings=40, segments=80)
    small_v, small_f = simplify_mesh(vertices, faces, 0.02)
    assert len(small_f) < len(faces) / 4
    assert small_f.max() < len(small_v)
    assert signed_volume(small_v, small_f) == pytest.approx(signed_volume(vertices, faces), rel=0.1)
    _, same_f = simplify_mesh(vertices, faces, 0.0)
    assert len(same_f) == len(faces)

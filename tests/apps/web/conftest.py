"""Fixtures of the web UI tests: a Chromium to drive (skipping only where none can be had)
and a small model with every drawable geom type."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from mj_manipulator.apps.web.headless import find_chromium


@pytest.fixture(scope="session")
def chromium() -> str:
    """Path of the system Chromium (``.ci/run`` installs Debian's ``chromium``)."""
    pytest.importorskip("playwright.sync_api", reason="playwright is not installed (dev extra)")
    path = find_chromium()
    if path is None:
        pytest.skip("no Chromium executable (apt-get install chromium, or set MJ_CHROMIUM)")
    return path


TETRA = np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]], dtype=float)


def every_geom_model() -> tuple[mujoco.MjModel, mujoco.MjData]:
    """World plane and static box; a free body with box, sphere, capsule, cylinder,
    ellipsoid and mesh geoms; a hidden (group 3) and a transparent geom."""
    spec = mujoco.MjSpec()
    mesh = spec.add_mesh(name="tetra")
    mesh.uservert = TETRA.reshape(-1).tolist()
    material = spec.add_material(name="green")
    material.rgba = [0.1, 0.8, 0.2, 1.0]
    world = spec.worldbody
    world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05])
    world.add_geom(
        name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.3, 0.2, 0.1], pos=[1, 0, 0.1]
    )
    body = world.add_body(name="thing", pos=[0, 0, 1])
    body.add_freejoint(name="thing_free")
    G = mujoco.mjtGeom
    body.add_geom(name="box", type=G.mjGEOM_BOX, size=[0.05, 0.05, 0.05], rgba=[1, 0, 0, 1])
    body.add_geom(name="sphere", type=G.mjGEOM_SPHERE, size=[0.04, 0, 0], pos=[0.2, 0, 0])
    body.add_geom(name="capsule", type=G.mjGEOM_CAPSULE, size=[0.02, 0.05, 0], pos=[0, 0.2, 0])
    body.add_geom(name="cylinder", type=G.mjGEOM_CYLINDER, size=[0.03, 0.04, 0], pos=[0, 0, 0.2])
    body.add_geom(
        name="ellipsoid", type=G.mjGEOM_ELLIPSOID, size=[0.03, 0.02, 0.01], pos=[0.2, 0.2, 0]
    )
    body.add_geom(name="mesh", type=G.mjGEOM_MESH, meshname="tetra", material="green")
    body.add_geom(name="hidden", type=G.mjGEOM_SPHERE, size=[0.01, 0, 0], group=3)
    body.add_geom(name="clear", type=G.mjGEOM_SPHERE, size=[0.01, 0, 0], rgba=[1, 1, 1, 0])
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


@pytest.fixture
def geom_model() -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The model of :func:`every_geom_model` and its data after ``mj_forward``."""
    return every_geom_model()

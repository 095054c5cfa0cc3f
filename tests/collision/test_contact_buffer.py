"""ContactBuffer: the fixed contact view gives the same verdicts as MuJoCo's contact list."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from mj_manipulator.collision.checker import CollisionChecker
from mj_manipulator.collision.contact_buffer import ContactBuffer
from mj_manipulator.collision.grasp_manager import GraspManager

JOINTS = [f"joint{i}" for i in range(1, 8)]


@pytest.fixture(scope="module")
def cluttered(builtin_panda):
    """Panda scene with a table and free cans resting on it (environment contacts)."""
    spec = builtin_panda.spec()
    table = spec.worldbody.add_body(name="table", pos=[0.55, 0.0, 0.2])
    table.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.25, 0.4, 0.2])
    for i in range(4):
        can = spec.worldbody.add_body(name=f"can_{i}", pos=[0.4 + 0.08 * i, 0.2, 0.46])
        can.add_freejoint()
        can.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.03, 0.06], mass=0.3)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    for _ in range(300):
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    return model, data


def _slow_verdict(checker: CollisionChecker) -> bool:
    """True when MuJoCo's own contact list holds a collision (the reference rule)."""
    d, m = checker._data, checker.model
    con = d.contact
    group = checker._geom_group
    bad = con.dist < checker._threshold[group[con.geom1], group[con.geom2]]
    visible = (m.geom_contype | m.geom_conaffinity) != 0
    bad &= visible[con.geom1] & visible[con.geom2]
    return bool(bad.any())


def test_fast_verdicts_match_contact_list(cluttered):
    model, data = cluttered
    checker = CollisionChecker(model, data, JOINTS, grasp_manager=GraspManager(model, data))
    rng = np.random.default_rng(3)
    lo, hi = model.jnt_range[:7, 0], model.jnt_range[:7, 1]
    home = data.qpos[:7].copy()
    verdicts = []
    for _ in range(300):
        q = np.clip(home + rng.normal(0.0, 0.9, 7), lo, hi)
        valid = checker.is_valid(q)
        assert valid == (not _slow_verdict(checker))
        verdicts.append(valid)
    assert 20 < sum(verdicts) < 280  # both kinds were seen
    assert checker._contacts is not None and checker._contacts.matches()


def test_view_follows_the_arena_after_reset(cluttered):
    model, data = cluttered
    scratch = mujoco.MjData(model)
    scratch.qpos[:] = data.qpos
    buffer = ContactBuffer(model, scratch)
    table = np.zeros(model.ngeom * model.ngeom)  # every contact with dist < 0 counts
    for step in range(3):
        mujoco.mj_kinematics(model, scratch)
        mujoco.mj_collision(model, scratch)
        expected = bool((scratch.contact.dist < 0).any())
        assert buffer.any_below(table) == expected
        assert buffer.matches()
        mujoco.mj_resetData(model, scratch)
        scratch.qpos[:] = data.qpos
        scratch.qpos[0] = 0.3 * step


def test_single_contact_before_binding_is_left_to_the_caller():
    xml = """<mujoco><worldbody><geom type="plane" size="1 1 .1"/>
      <body pos="0 0 0.05"><freejoint/><geom type="sphere" size=".1"/></body>
    </worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert data.ncon == 1
    assert ContactBuffer(model, data).any_below(np.zeros(model.ngeom**2)) is None

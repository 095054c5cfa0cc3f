"""python-fcl path certificate on the Menagerie Panda, checked against dense MuJoCo sampling."""

from __future__ import annotations

import fcl
import mujoco
import numpy as np
import pytest

from helpers import CAN_HALF_HEIGHT, TABLE_TOP, env_at_home, panda_tabletop, reach
from mj_manipulator.collision.checker import CollisionChecker
from mj_manipulator.collision.continuous import (
    ContinuousCollisionChecker,
    ContinuousStatus,
    fcl_geometry,
)
from mj_manipulator.collision.grasp_manager import GraspManager

JOINTS = [f"joint{i}" for i in range(1, 8)]
CAN_BELOW_SITE = 0.03
#: link5 presses ~4 mm into the hand here (see test_collision.py).
Q_SELF_COLLISION = np.array([2.407, 0.6, 1.118, -2.58, -2.759, 0.23, 2.691])


@pytest.fixture(scope="module")
def panda_model(panda):
    """Panda scene with a table, two free cans and a grasp site on the hand."""
    return panda_tabletop(panda.spec(), {"can_0": (0.5, -0.15), "can_1": (0.5, 0.15)})


make_env = env_at_home


def first_invalid_fraction(checker, q0, q1, samples=2001):
    """Dense discrete MuJoCo reference: first sampled fraction that is invalid, or None."""
    for s in np.linspace(0.0, 1.0, samples):
        if not checker.is_valid(q0 + s * (q1 - q0)):
            return float(s)
    return None


@pytest.fixture(scope="module")
def free_arm(panda_model):
    """(env, discrete checker, certificate) for the Panda without held objects."""
    env = make_env(panda_model)
    checker = CollisionChecker(env.model, env.data, JOINTS)
    return env, checker, ContinuousCollisionChecker(checker)


@pytest.fixture(scope="module")
def holding_arm(panda_model):
    """(env, checker, certificate, q_rest): can_0 held, resting 0.3 mm deep on the table."""
    env = make_env(panda_model)
    q_rest = reach(env, [0.5, 0.0, TABLE_TOP + CAN_HALF_HEIGHT + CAN_BELOW_SITE - 0.0003])
    model, data = env.model, env.data
    data.qpos[:7] = q_rest
    data.qpos[7:9] = 0.029  # the pads squeeze the 3 cm-radius can by 1 mm
    mujoco.mj_kinematics(model, data)
    adr = model.jnt_qposadr[model.joint("can_0_joint").id]
    site = data.site_xpos[model.site("grasp_site").id]
    data.qpos[adr : adr + 3] = site - [0.0, 0.0, CAN_BELOW_SITE]
    data.qpos[adr + 3 : adr + 7] = [1.0, 0.0, 0.0, 0.0]
    mujoco.mj_forward(model, data)
    gm = GraspManager(model, data)
    gm.mark_grasped("can_0", "panda")
    gm.attach_object("can_0", "hand")
    checker = CollisionChecker(model, data, JOINTS, grasp_manager=gm, arm_name="panda")
    return env, checker, ContinuousCollisionChecker(checker), q_rest


def test_free_segment_is_certified(free_arm):
    env, checker, ccd = free_arm
    q0 = env.data.qpos[:7].copy()
    q1 = reach(env, [0.3, 0.3, 0.7], q0)
    assert first_invalid_fraction(checker, q0, q1) is None
    report = ccd.check_segment(q0, q1)
    assert report.certified and report.contact is None
    assert report.samples > 1 and report.fcl_tests > 0


def test_segment_into_the_table_collides_where_mujoco_says(free_arm):
    env, checker, ccd = free_arm
    q0 = reach(env, [0.5, 0.0, 0.6])
    q1 = reach(env, [0.5, 0.0, TABLE_TOP - 0.03], q0)
    reference = first_invalid_fraction(checker, q0, q1)
    assert reference is not None
    contact = ccd.check_segment(q0, q1).contact
    assert contact is not None and contact.status is ContinuousStatus.COLLISION
    assert "table" in (contact.body1, contact.body2)
    assert contact.fraction == pytest.approx(reference, abs=0.02)


def test_segment_into_self_collision_is_caught(free_arm):
    _, checker, ccd = free_arm
    q0 = Q_SELF_COLLISION + np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.4, 0.0])
    assert checker.is_valid(q0)
    contact = ccd.check_segment(q0, Q_SELF_COLLISION).contact
    assert contact is not None and contact.status is ContinuousStatus.COLLISION
    assert {contact.body1, contact.body2} == {"link5", "hand"}


def test_certificate_agrees_with_dense_sampling(free_arm):
    env, checker, ccd = free_arm
    rng = np.random.default_rng(11)
    lo, hi = env.model.jnt_range[:7, 0], env.model.jnt_range[:7, 1]
    home = env.data.qpos[:7].copy()
    outcomes = set()
    checked = 0
    while checked < 12:
        q0 = np.clip(home + rng.normal(0.0, 0.5, 7), lo, hi)
        if not checker.is_valid(q0):
            continue
        step = 0.3 if checked % 2 else 0.9  # short segments are mostly free, long ones not
        q1 = np.clip(q0 + rng.normal(0.0, step, 7), lo, hi)
        reference = first_invalid_fraction(checker, q0, q1, samples=801)
        contact = ccd.check_segment(q0, q1).contact
        if reference is not None:  # sound: a segment MuJoCo finds colliding is never certified
            assert contact is not None
        if contact is not None and contact.status is ContinuousStatus.COLLISION:
            assert reference is not None  # a reported overlap is real
        outcomes.add(reference is None)
        checked += 1
    assert outcomes == {True, False}  # the sample had both free and colliding segments


def test_held_can_lifts_off_the_table_but_cannot_be_pressed_in(holding_arm):
    env, checker, ccd, q_rest = holding_arm
    assert checker.is_valid(q_rest)
    q_lift = reach(env, [0.45, 0.05, 0.65], q_rest)
    assert ccd.check_segment(q_rest, q_lift).certified
    q_press = reach(env, [0.5, 0.0, TABLE_TOP + CAN_HALF_HEIGHT + CAN_BELOW_SITE - 0.01], q_rest)
    contact = ccd.check_segment(q_rest, q_press).contact
    assert contact is not None and contact.status is ContinuousStatus.COLLISION
    assert {contact.body1, contact.body2} == {"can_0", "table"}
    # beyond the 2 mm allowance after sinking from 0.3 mm to 10 mm: (2 - 0.3) / 9.7 of the way
    assert contact.fraction == pytest.approx(1.7 / 9.7, abs=0.02)


def test_check_path_reports_the_first_bad_segment(free_arm):
    env, _, ccd = free_arm
    q_home = env.data.qpos[:7].copy()
    q_high = reach(env, [0.4, 0.2, 0.7], q_home)
    q_above = reach(env, [0.5, 0.0, 0.6], q_high)
    q_in_table = reach(env, [0.5, 0.0, TABLE_TOP - 0.03], q_above)
    assert ccd.check_path([q_home, q_high, q_above]) is None
    contact = ccd.check_path([q_home, q_high, q_above, q_in_table])
    assert contact is not None and contact.segment == 2
    with pytest.raises(ValueError, match="path must have shape"):
        ccd.check_path(np.zeros((3, 6)))


def test_certificate_is_frozen_at_construction(panda_model):
    env = make_env(panda_model)
    checker = CollisionChecker(env.model, env.data, JOINTS)
    ccd = ContinuousCollisionChecker(checker)
    q0 = env.data.qpos[:7].copy()
    q1 = reach(env, [0.3, 0.3, 0.7], q0)
    model, data = env.model, env.data
    adr = model.jnt_qposadr[model.joint("can_1_joint").id]
    data.qpos[adr : adr + 3] = [0.3, 0.3, 0.79]  # a can moved into the hand afterwards
    mujoco.mj_forward(model, data)
    assert not checker.is_valid(q1)
    assert ccd.check_segment(q0, q1).certified


def test_grown_shapes_contain_the_original(panda_model):
    model = panda_model
    box = model.geom("table_top").id
    grown = fcl_geometry(model, box, 0.01)
    assert isinstance(grown, fcl.Box)
    np.testing.assert_allclose(grown.side, 2 * (model.geom_size[box] + 0.01))
    # the hand housing: a convex mesh on the Menagerie Panda, a box on the built-in one
    housing = [
        g
        for g in range(model.ngeom)
        if model.body(model.geom_bodyid[g]).name == "hand" and model.geom_contype[g]
    ]
    hand = next(
        (g for g in housing if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH), housing[0]
    )
    original = fcl.CollisionObject(fcl_geometry(model, hand, 0.0))
    inflated = fcl.CollisionObject(fcl_geometry(model, hand, 0.004))
    # a small sphere 2 mm beyond the shape along +z: outside it, inside the grown copy
    if model.geom_type[hand] == mujoco.mjtGeom.mjGEOM_MESH:
        start = model.mesh_vertadr[model.geom_dataid[hand]]
        verts = model.mesh_vert[start : start + model.mesh_vertnum[model.geom_dataid[hand]]]
        top = verts[np.argmax(verts[:, 2])]
    else:
        assert model.geom_type[hand] == mujoco.mjtGeom.mjGEOM_BOX
        top = np.array([0.0, 0.0, model.geom_size[hand][2]])
    probe = fcl.CollisionObject(fcl.Sphere(1e-4), fcl.Transform(top + np.array([0, 0, 0.002])))
    request = fcl.CollisionRequest()
    assert fcl.collide(original, probe, request, fcl.CollisionResult()) == 0
    assert fcl.collide(inflated, probe, request, fcl.CollisionResult()) > 0


def test_bad_arguments_raise(free_arm):
    _, checker, _ = free_arm
    with pytest.raises(ValueError, match="margin"):
        ContinuousCollisionChecker(checker, margin=0.0)
    with pytest.raises(TypeError, match="CollisionChecker"):
        ContinuousCollisionChecker("checker")

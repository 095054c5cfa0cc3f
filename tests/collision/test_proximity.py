"""ProximityQuery on the Menagerie Panda: near pairs, bounds, reuse, witness points, filters."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from helpers import TABLE_TOP, env_at_home, panda_tabletop, reach
from mj_manipulator.collision import proximity_bounds
from mj_manipulator.collision.checker import CollisionChecker
from mj_manipulator.collision.grasp_manager import GraspManager
from mj_manipulator.collision.proximity import ProximityQuery
from mj_manipulator.world.menagerie import menagerie_scene

JOINTS = [f"joint{i}" for i in range(1, 8)]


@pytest.fixture(scope="module")
def panda_model(panda_dir):
    """Panda scene with a table, a free can and a sphere obstacle; a grasp site on the hand."""
    spec = mujoco.MjSpec.from_file(str(menagerie_scene("franka_emika_panda")))
    ball = spec.worldbody.add_body(name="ball", pos=[0.3, 0.35, 0.6])
    ball.add_geom(name="ball_geom", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.05, 0, 0])
    return panda_tabletop(spec, {"can": (0.5, -0.25)})


@pytest.fixture
def env(panda_model):
    return env_at_home(panda_model)


@pytest.fixture
def checker(env):
    return CollisionChecker(env.model, env.data, JOINTS, arm_name="panda")


def _brute_force(checker, q, margin):
    """Every clearance pair's distance under ``margin``: {(g1, g2): distance}."""
    data = checker.forward(q)
    g1, g2, _ = checker.distance_pairs()
    out = {}
    for a, b in zip(g1.tolist(), g2.tolist(), strict=True):
        d = mujoco.mj_geomDistance(checker.model, data, a, b, margin, None)
        if d < margin:
            out[(a, b)] = d
    return out


def _random_states(env, n, seed, spread=0.6):
    rng = np.random.default_rng(seed)
    q0 = reach(env, [0.5, 0.0, TABLE_TOP + 0.06])
    lo, hi = env.model.jnt_range[:7].T
    return [np.clip(q0 + rng.normal(0.0, spread, 7), lo, hi) for _ in range(n)]


def test_near_pairs_match_brute_force_closest_first(env, checker):
    query = ProximityQuery(checker)
    found = 0
    for q in _random_states(env, 40, seed=1):
        expected = _brute_force(checker, q, 0.05)
        pairs = query.near_pairs(q, 0.05)
        keys = zip(pairs.geom1.tolist(), pairs.geom2.tolist(), strict=True)
        got = dict(zip(keys, pairs.distance.tolist(), strict=True))
        assert got.keys() == expected.keys()
        for key, d in expected.items():
            assert got[key] == pytest.approx(d, abs=1e-12)
        assert np.all(np.diff(pairs.distance) >= 0.0)
        closest = query.near_pairs(q, 0.05, max_pairs=3)
        np.testing.assert_allclose(closest.distance, np.sort(list(expected.values()))[:3])
        found += len(pairs)
    assert found > 40  # the states do bring pairs near (table, self, the ball)


def test_lower_bounds_never_exceed_the_distance(env, checker):
    query = ProximityQuery(checker)
    g1, g2, _ = checker.distance_pairs()
    for q in _random_states(env, 25, seed=2, spread=1.0):
        data = checker.forward(q)
        lower = query.lower_bounds(data)
        exact = np.array(
            [
                mujoco.mj_geomDistance(checker.model, data, a, b, 10.0, None)
                for a, b in zip(g1.tolist(), g2.tolist(), strict=True)
            ]
        )
        assert np.all(lower <= exact)


def test_reused_lists_and_distance_history_agree_with_brute_force(env, checker):
    query = ProximityQuery(checker)
    rng = np.random.default_rng(4)
    q = reach(env, [0.5, 0.1, TABLE_TOP + 0.03])
    lo, hi = env.model.jnt_range[:7].T
    for _ in range(200):  # a random walk: small steps, as a control loop makes them
        q = np.clip(q + rng.normal(0.0, 0.002, 7), lo, hi)
        expected = sorted(_brute_force(checker, q, 0.03).values())
        pairs = query.near_pairs(q, 0.03, max_pairs=4)
        np.testing.assert_allclose(pairs.distance, expected[:4], atol=1e-12)
    assert query.reuses > query.builds > 0


def test_witness_points_and_normals(env, checker):
    query = ProximityQuery(checker)
    for depth in (0.01, -0.004):  # fingertips 1 cm above the table, then 4 mm into it
        q = reach(env, [0.5, 0.0, TABLE_TOP + 0.0101 + depth])
        pairs = query.near_pairs(q, 0.05)
        assert len(pairs)
        # point2 - point1 = distance * normal, apart or penetrating; normals are unit
        np.testing.assert_allclose(
            pairs.point2 - pairs.point1, pairs.distance[:, None] * pairs.normal, atol=1e-9
        )
        np.testing.assert_allclose(np.linalg.norm(pairs.normal, axis=1), 1.0)
        table = env.model.geom("table_top").id
        on_table = pairs.geom2 == table
        assert on_table.any()
        # moving the table (geom2) up would close the gap: its normal points down
        assert np.all(pairs.normal[on_table, 2] < -0.99)
        assert np.all(pairs.body2[on_table] == -1)  # the arm cannot move the table
        assert pairs.distance.min() == pytest.approx(depth, abs=2e-3)


def test_held_can_pairs_ride_on_the_hand_and_hand_contact_filters(env):
    model, data = env.model, env.data
    q = reach(env, [0.5, 0.0, TABLE_TOP + 0.14])
    data.qpos[:7] = q
    data.qpos[7:9] = 0.03
    mujoco.mj_forward(model, data)
    adr = model.jnt_qposadr[model.joint("can_joint").id]
    data.qpos[adr : adr + 3] = data.site_xpos[model.site("grasp_site").id] - [0, 0, 0.03]
    data.qpos[adr + 3 : adr + 7] = [1, 0, 0, 0]
    mujoco.mj_forward(model, data)
    gm = GraspManager(model, data)
    gm.mark_grasped("can", "panda")
    gm.attach_object("can", "hand")
    checker = CollisionChecker(model, data, JOINTS, grasp_manager=gm, arm_name="panda")
    query = ProximityQuery(checker)
    pairs = query.near_pairs(q, 0.06)
    can = model.geom("can_geom").id
    table = model.geom("table_top").id
    hand = model.body("hand").id
    held = pairs.geom1 == can
    assert held.any() and np.all(pairs.body1[held] == hand)  # the can moves with the hand
    assert (pairs.geom2[held] == table).any()
    touch = query.near_pairs(q, 0.06, hand_contact=True)
    gripper_or_held = {can} | {
        g for g in range(model.ngeom) if checker.geom_group(g) in ("gripper", "held")
    }
    for g1, g2 in zip(touch.geom1.tolist(), touch.geom2.tolist(), strict=True):
        assert not (g1 in gripper_or_held and checker.geom_group(g2) == "environment")
    # the held can moved with the arm: its pairs follow q, not the live state
    lifted = reach(env, [0.5, 0.0, TABLE_TOP + 0.30], q)
    later = query.near_pairs(lifted, 0.06)
    assert not ((later.geom1 == can) & (later.geom2 == table)).any()


def test_bounds_helpers_and_arguments(env, checker):
    query = ProximityQuery(checker, skin=0.0)
    q = env.data.qpos[:7].copy()
    assert len(query.near_pairs(q, 1e-4)) == 0
    t = query._current_table()
    data = checker.forward(q)
    pos, rot = proximity_bounds.poses(t, data)
    assert np.all(proximity_bounds.shifts(t, pos, rot, (pos, rot)) == 0.0)
    with pytest.raises(ValueError, match="margin"):
        query.near_pairs(q, 0.0)
    with pytest.raises(ValueError, match="max_pairs"):
        query.near_pairs(q, 0.05, max_pairs=0)
    with pytest.raises(TypeError, match="CollisionChecker"):
        ProximityQuery(object())  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="skin"):
        ProximityQuery(checker, skin=-1.0)

"""CollisionChecker on the Menagerie Panda: grasp-aware filtering, modes, clearance."""

from __future__ import annotations

import itertools
import pickle
import threading

import mujoco
import numpy as np
import pytest

from helpers import CAN_HALF_HEIGHT, TABLE_TOP, env_at_home, panda_tabletop, reach
from mj_manipulator.collision.checker import (
    DEFAULT_PENETRATION_TOLERANCE,
    CollisionChecker,
    ContactKind,
)
from mj_manipulator.collision.grasp_manager import GraspManager
from mj_manipulator.core.config import ArmConfig, KinematicLimits
from mj_manipulator.model.arm import Arm

JOINTS = [f"joint{i}" for i in range(1, 8)]
#: The held can's centre sits this far below the grasp site, so its top clears the palm.
CAN_BELOW_SITE = 0.03
#: Found by random search: link5 presses ~4 mm into the hand, nothing else touches.
Q_SELF_COLLISION = np.array([2.407, 0.6, 1.118, -2.58, -2.759, 0.23, 2.691])
#: Found by random search: with can_0 held at the grasp pose it hits link4 (~20 mm).
Q_HELD_HITS_ARM = np.array([0.842, 0.028, 0.18, -2.167, 0.457, -0.018, 0.965])


@pytest.fixture(scope="module")
def panda_model(panda):
    """Panda scene with a table, three free cans and a grasp site on the hand."""
    cans = {"can_0": (0.5, -0.15), "can_1": (0.5, 0.15), "can_2": (0.65, 0.0)}
    return panda_tabletop(panda.spec(), cans)


@pytest.fixture
def env(panda_model):
    """A fresh Environment (own MjData) at the home keyframe."""
    return env_at_home(panda_model)


def site_position(env, q) -> np.ndarray:
    scratch = mujoco.MjData(env.model)
    scratch.qpos[:] = env.data.qpos
    scratch.qpos[:7] = q
    mujoco.mj_kinematics(env.model, scratch)
    return scratch.site_xpos[env.model.site("grasp_site").id].copy()


def put_can_in_gripper(env, can: str, q: np.ndarray, finger: float = 0.029) -> None:
    """Teleport the arm to ``q``, close the fingers to ``finger`` and the can between them."""
    model, data = env.model, env.data
    data.qpos[:7] = q
    data.qpos[7:9] = finger  # 0.04 is fully open; the pads touch a 3 cm-radius can at 0.03
    adr = model.jnt_qposadr[model.joint(f"{can}_joint").id]
    data.qpos[adr : adr + 3] = site_position(env, q) - [0.0, 0.0, CAN_BELOW_SITE]
    data.qpos[adr + 3 : adr + 7] = [1.0, 0.0, 0.0, 0.0]
    mujoco.mj_forward(model, data)


def grasp_site_height(depth_into_table: float) -> float:
    """Grasp-site height that makes a held can sink ``depth_into_table`` into the table."""
    return TABLE_TOP + CAN_HALF_HEIGHT + CAN_BELOW_SITE - depth_into_table


@pytest.fixture
def grasped(env):
    """The Panda holding can_0 just above the table: (env, grasp manager, checker, q_grasp)."""
    q_grasp = reach(env, [0.5, 0.0, grasp_site_height(-0.001)])
    put_can_in_gripper(env, "can_0", q_grasp)
    gm = GraspManager(env.model, env.data)
    gm.mark_grasped("can_0", "panda")
    gm.attach_object("can_0", "hand")
    checker = CollisionChecker(env.model, env.data, JOINTS, grasp_manager=gm, arm_name="panda")
    return env, gm, checker, q_grasp


def kinds(contacts) -> set[ContactKind]:
    return {c.kind for c in contacts if c.in_collision}


# ---------------------------------------------------------------------- basic rules
def test_home_configuration_is_valid(env):
    checker = CollisionChecker(env.model, env.data, JOINTS)
    q_home = env.data.qpos[:7].copy()
    assert checker.is_valid(q_home)
    assert checker.get_contacts(q_home, include_allowed=False) == []


def test_arm_into_table_is_invalid(env):
    checker = CollisionChecker(env.model, env.data, JOINTS)
    q_low = reach(env, [0.5, 0.0, TABLE_TOP - 0.02])  # hand 2 cm below the table top
    assert not checker.is_valid(q_low)
    bad = checker.get_contacts(q_low, include_allowed=False)
    assert kinds(bad) == {ContactKind.ROBOT_ENVIRONMENT}
    assert any("table" in (c.body1, c.body2) for c in bad)
    assert max(c.penetration for c in bad) > 0.01


def test_self_collision_is_invalid(env):
    checker = CollisionChecker(env.model, env.data, JOINTS)
    assert not checker.is_valid(Q_SELF_COLLISION)
    bad = checker.get_contacts(Q_SELF_COLLISION, include_allowed=False)
    assert kinds(bad) == {ContactKind.SELF}
    assert {frozenset((c.body1, c.body2)) for c in bad} == {frozenset(("link5", "hand"))}


def test_default_groups_put_the_hand_in_the_gripper(env):
    checker = CollisionChecker(env.model, env.data, JOINTS)
    names = {env.model.body(b).name for b in checker.gripper_body_ids}
    assert names == {"hand", "left_finger", "right_finger"}
    robot = {env.model.body(b).name for b in checker.robot_body_ids}
    assert "link1" in robot and "link0" not in robot  # the fixed base is environment
    assert checker.geom_group(env.model.geom("table_top").id) == "environment"


def test_environment_contacts_are_ignored(env):
    model, data = env.model, env.data
    adr = model.jnt_qposadr[model.joint("can_1_joint").id]
    data.qpos[adr + 2] -= 0.03  # push can_1 3 cm into the table
    mujoco.mj_forward(model, data)
    checker = CollisionChecker(model, data, JOINTS)
    q_home = data.qpos[:7].copy()
    contacts = checker.get_contacts(q_home)
    assert contacts and {c.kind for c in contacts} == {ContactKind.ENVIRONMENT}
    assert checker.is_valid(q_home) and not checker.is_arm_in_collision()


def test_gripper_touching_a_free_can_is_invalid(env):
    q_grasp = reach(env, [0.5, 0.0, grasp_site_height(-0.001)])
    put_can_in_gripper(env, "can_0", q_grasp)
    checker = CollisionChecker(
        env.model,
        env.data,
        JOINTS,
        grasp_manager=GraspManager(env.model, env.data),
        arm_name="panda",
    )
    assert not checker.is_valid(q_grasp)
    bad = checker.get_contacts(q_grasp, include_allowed=False)
    assert kinds(bad) == {ContactKind.ROBOT_ENVIRONMENT}
    assert {c.body1 for c in bad} | {c.body2 for c in bad} >= {"can_0", "left_finger"}


# ---------------------------------------------------------------------- held objects
def test_held_can_in_the_gripper_is_valid(grasped):
    _env, _, checker, q_grasp = grasped
    assert checker.held_objects == ["can_0"]
    assert checker.is_valid(q_grasp)
    contacts = checker.get_contacts(q_grasp)
    assert {c.kind for c in contacts} == {ContactKind.GRIPPER_HELD}
    assert all(not c.in_collision for c in contacts)


def test_held_can_moves_with_the_hand(grasped):
    env, _gm, checker, q_grasp = grasped
    q_lift = reach(env, [0.45, 0.1, 0.7], q_grasp)
    data = checker.forward(q_lift)
    can = env.model.body("can_0").id
    np.testing.assert_allclose(
        data.xpos[can], site_position(env, q_lift) - [0, 0, CAN_BELOW_SITE], atol=1e-9
    )
    assert checker.is_valid(q_lift)
    # the live can did not move
    assert np.linalg.norm(env.data.xpos[can] - data.xpos[can]) > 0.2


def test_held_can_resting_on_table_uses_the_tolerance(grasped):
    env, _, checker, q_grasp = grasped
    tol = DEFAULT_PENETRATION_TOLERANCE
    q_rest = reach(env, [0.5, 0.0, grasp_site_height(0.5 * tol)], q_grasp)
    assert checker.is_valid(q_rest)
    rest = [c for c in checker.get_contacts(q_rest) if c.kind is ContactKind.HELD_ENVIRONMENT]
    assert rest and max(c.penetration for c in rest) == pytest.approx(0.5 * tol, abs=2e-4)
    q_pressed = reach(env, [0.5, 0.0, grasp_site_height(2.5 * tol)], q_grasp)
    assert not checker.is_valid(q_pressed)
    assert kinds(checker.get_contacts(q_pressed)) == {ContactKind.HELD_ENVIRONMENT}
    strict = CollisionChecker(
        env.model,
        env.data,
        JOINTS,
        grasp_manager=checker.grasp_manager,
        arm_name="panda",
        penetration_tolerance=0.0,
    )
    assert not strict.is_valid(q_rest)


def test_held_can_hitting_the_arm_is_invalid(grasped):
    _, _, checker, _ = grasped
    assert not checker.is_valid(Q_HELD_HITS_ARM)
    bad = checker.get_contacts(Q_HELD_HITS_ARM, include_allowed=False)
    assert kinds(bad) == {ContactKind.HELD_ARM}
    # the can meets link4 on the Menagerie meshes; the built-in envelope of link5 reaches it first
    assert all("can_0" in (c.body1, c.body2) for c in bad)
    assert {b for c in bad for b in (c.body1, c.body2)} - {"can_0"} <= {"link4", "link5"}


def test_object_held_by_another_arm_is_environment(grasped):
    env, gm, _, q_grasp = grasped
    gm.mark_grasped("can_0", "other_arm")
    gm.detach_object("can_0")
    checker = CollisionChecker(env.model, env.data, JOINTS, grasp_manager=gm, arm_name="panda")
    assert checker.held_objects == []
    assert not checker.is_valid(q_grasp)


def test_grasped_but_unattached_object_rides_on_the_tip(grasped):
    env, gm, _, q_grasp = grasped
    gm.detach_object("can_0")
    checker = CollisionChecker(env.model, env.data, JOINTS, grasp_manager=gm, arm_name="panda")
    q_lift = reach(env, [0.45, 0.1, 0.7], q_grasp)
    data = checker.forward(q_lift)
    np.testing.assert_allclose(
        data.xpos[env.model.body("can_0").id],
        site_position(env, q_lift) - [0, 0, CAN_BELOW_SITE],
        atol=1e-9,
    )


def test_live_checker_follows_grasp_changes(grasped):
    _env, gm, checker, q_grasp = grasped
    assert checker.is_valid(q_grasp)
    gm.mark_released("can_0")
    gm.detach_object("can_0")
    assert not checker.is_valid(q_grasp)
    assert checker.held_objects == []


# ---------------------------------------------------------------------- state handling
def test_checks_leave_the_live_data_untouched(grasped):
    env, _, checker, q_grasp = grasped
    data = env.data
    mujoco.mj_collision(env.model, data)
    before = (data.qpos.copy(), data.qvel.copy(), data.xpos.copy(), data.ncon)
    contacts_before = data.contact.dist.copy()
    for q in (q_grasp, Q_SELF_COLLISION, Q_HELD_HITS_ARM):
        checker.is_valid(q)
        checker.get_contacts(q)
        checker.clearance(q, 0.05)
    checker.is_arm_in_collision()
    np.testing.assert_array_equal(data.qpos, before[0])
    np.testing.assert_array_equal(data.qvel, before[1])
    np.testing.assert_array_equal(data.xpos, before[2])
    assert data.ncon == before[3]
    np.testing.assert_array_equal(data.contact.dist, contacts_before)


def test_is_arm_in_collision_reads_the_live_state(env):
    checker = CollisionChecker(env.model, env.data, JOINTS)
    assert not checker.is_arm_in_collision()
    env.data.qpos[:7] = Q_SELF_COLLISION
    assert checker.is_arm_in_collision()


def test_snapshot_ignores_later_changes(grasped):
    env, gm, checker, q_grasp = grasped
    snap = checker.snapshot()
    assert snap.mode == "snapshot" and snap.grasp_manager.frozen
    gm.mark_released("can_0")
    gm.detach_object("can_0")
    model, data = env.model, env.data
    adr = model.jnt_qposadr[model.joint("can_2_joint").id]
    q_lift = reach(env, [0.45, 0.1, 0.7], q_grasp)
    data.qpos[adr : adr + 3] = site_position(env, q_lift) + np.array([0.0, 0.0, 0.05])  # hand
    mujoco.mj_forward(model, data)
    assert not checker.is_valid(q_grasp) and not checker.is_valid(q_lift)
    assert snap.is_valid(q_grasp) and snap.is_valid(q_lift)
    assert snap.held_objects == ["can_0"]


def test_snapshot_mode_constructor_freezes_state(env):
    checker = CollisionChecker(env.model, env.data, JOINTS, mode="snapshot")
    env.data.qpos[:7] = Q_SELF_COLLISION
    assert not checker.is_arm_in_collision()  # the snapshot kept the home state


def test_threads_with_separate_snapshots_agree(grasped):
    _env, _, checker, q_grasp = grasped
    rng = np.random.default_rng(7)
    qs = q_grasp + rng.normal(0.0, 0.6, size=(300, 7))
    expected = checker.is_valid_batch(qs)
    assert 0 < expected.sum() < len(qs)  # a mix of valid and invalid samples
    results: dict[int, np.ndarray] = {}

    def work(k: int, snap: CollisionChecker) -> None:
        results[k] = snap.is_valid_batch(qs)

    threads = [threading.Thread(target=work, args=(k, checker.snapshot())) for k in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for k in range(3):
        np.testing.assert_array_equal(results[k], expected)


def test_snapshot_pickles_for_other_processes(grasped):
    _env, _, checker, q_grasp = grasped
    with pytest.raises(TypeError, match="snapshot"):
        pickle.dumps(checker)
    restored = pickle.loads(pickle.dumps(checker.snapshot()))
    for q in (q_grasp, Q_HELD_HITS_ARM, Q_SELF_COLLISION):
        assert restored.is_valid(q) == checker.is_valid(q)


def test_hidden_geoms_never_count(env):
    model, data = env.model, env.data
    adr = model.jnt_qposadr[model.joint("can_2_joint").id]
    q_home = data.qpos[:7].copy()
    data.qpos[adr : adr + 3] = site_position(env, q_home)  # the can inside the hand
    mujoco.mj_forward(model, data)
    checker = CollisionChecker(model, data, JOINTS)
    assert not checker.is_valid(q_home)
    g = model.geom("can_2_geom").id
    saved = int(model.geom_contype[g]), int(model.geom_conaffinity[g])
    model.geom_contype[g] = model.geom_conaffinity[g] = 0
    try:
        assert checker.is_valid(q_home)
        assert checker.clearance(q_home, 0.05) > 0.0
    finally:
        model.geom_contype[g], model.geom_conaffinity[g] = saved
    assert not checker.is_valid(q_home)
    assert checker.clearance(q_home, 0.05) < 0.0


# ---------------------------------------------------------------------- batch and arm
def test_batch_matches_single_checks(grasped):
    _, _, checker, q_grasp = grasped
    qs = np.array([q_grasp, Q_SELF_COLLISION, Q_HELD_HITS_ARM, q_grasp + 0.01])
    np.testing.assert_array_equal(checker.is_valid_batch(qs), [checker.is_valid(q) for q in qs])
    with pytest.raises(ValueError, match="qs must have shape"):
        checker.is_valid_batch(qs[:, :6])


def test_for_arm_uses_the_arm_name_and_grasp_manager(grasped):
    env, gm, _, q_grasp = grasped
    config = ArmConfig(
        name="panda",
        joint_names=JOINTS,
        kinematic_limits=KinematicLimits(velocity=np.ones(7), acceleration=np.ones(7)),
        ee_site="grasp_site",
    )
    arm = Arm(env, config, grasp_manager=gm)
    checker = CollisionChecker.for_arm(arm)
    assert checker.arm_name == "panda" and checker.grasp_manager is gm
    assert checker.is_valid(q_grasp)
    # An object attached to one of this robot's bodies counts as held whatever the holder's
    # name; once detached, only the grasp record decides, and it names another arm.
    other = CollisionChecker.for_arm(arm, arm_name="someone_else")
    assert other.is_valid(q_grasp)
    gm.detach_object("can_0")
    assert not other.is_valid(q_grasp) and checker.is_valid(q_grasp)


def test_bad_arguments_raise(env):
    with pytest.raises(ValueError, match="joint_names"):
        CollisionChecker(env.model, env.data, ["joint1", "nope"])
    with pytest.raises(ValueError, match="mode"):
        CollisionChecker(env.model, env.data, JOINTS, mode="fast")
    with pytest.raises(ValueError, match="penetration_tolerance"):
        CollisionChecker(env.model, env.data, JOINTS, penetration_tolerance=-1.0)
    with pytest.raises(ValueError, match="gripper_bodies"):
        CollisionChecker(env.model, env.data, JOINTS, gripper_bodies=["table"])
    checker = CollisionChecker(env.model, env.data, JOINTS)
    with pytest.raises(ValueError, match=r"q must have shape \(7,\)"):
        checker.is_valid(np.zeros(6))
    with pytest.raises(ValueError, match="max_distance"):
        checker.clearance(np.zeros(7), 0.0)


# ---------------------------------------------------------------------- clearance
def brute_force_clearance(checker, q, max_distance):
    g1, g2, allowance = checker.distance_pairs()
    data = checker.forward(q)
    dists = [
        mujoco.mj_geomDistance(checker.model, data, int(a), int(b), 10.0, None) + tol
        for a, b, tol in zip(g1, g2, allowance, strict=True)
    ]
    return min(min(dists), max_distance)


def test_clearance_matches_brute_force_and_is_valid(grasped):
    _, _, checker, q_grasp = grasped
    rng = np.random.default_rng(3)
    qs = q_grasp + rng.normal(0.0, 0.5, size=(60, 7))
    signs_agree = 0
    for q in qs:
        c = checker.clearance(q, 0.2)
        assert c == pytest.approx(brute_force_clearance(checker, q, 0.2), abs=1e-9)
        if abs(c) > 1e-6:
            signs_agree += (c > 0) == checker.is_valid(q)
    assert signs_agree == sum(abs(checker.clearance(q, 0.2)) > 1e-6 for q in qs)


def test_clearance_shrinks_as_the_fingers_approach_the_table(env):
    checker = CollisionChecker(env.model, env.data, JOINTS)
    # Below ~1 cm the fingertips (1 cm under the grasp site) are the closest pair; above,
    # link5 ↔ link7 limit the clearance (about 2.2 cm apart at these wrist angles on the
    # Menagerie meshes, 1.1 cm on the built-in envelope fitted around them).
    heights = [0.419, 0.417, 0.415, 0.413, 0.412, 0.4105]
    q = env.data.qpos[:7].copy()
    values = []
    for z in heights:
        q = reach(env, [0.4, -0.3, z], q)
        values.append(checker.clearance(q, 0.5))
    assert all(a > b for a, b in itertools.pairwise(values)), values
    # the clearance tracks the fingertip-table gap one to one
    np.testing.assert_allclose(np.diff(values), np.diff(heights), atol=1e-5)
    assert 0.0 < values[-1] < 0.002


def test_clearance_of_a_resting_held_can_counts_the_tolerance(grasped):
    env, _, checker, q_grasp = grasped
    q_rest = reach(env, [0.5, 0.0, grasp_site_height(0.0005)], q_grasp)
    expected = DEFAULT_PENETRATION_TOLERANCE - 0.0005
    assert checker.clearance(q_rest, 0.05) == pytest.approx(expected, abs=2e-4)


def test_clearance_pairs_skip_rigid_and_allowed_pairs(grasped):
    env, _, checker, _ = grasped
    model = env.model
    g1, g2, _ = checker.distance_pairs()
    pairs = {
        frozenset((model.body(model.geom_bodyid[a]).name, model.body(model.geom_bodyid[b]).name))
        for a, b in zip(g1, g2, strict=True)
    }
    assert frozenset(("hand", "can_0")) not in pairs  # gripper ↔ held: allowed
    assert frozenset(("left_finger", "hand")) not in pairs  # rigid while the arm moves
    assert frozenset(("link1", "link0")) not in pairs  # a body and its mount
    assert frozenset(("can_0", "table")) in pairs and frozenset(("can_0", "link4")) in pairs
    assert frozenset(("link5", "hand")) in pairs and frozenset(("can_1", "table")) not in pairs

"""Analytic IK (EAIK): chain extraction, locked-joint choice, round trips, ordering, errors."""

from __future__ import annotations

import itertools
import math

import mujoco
import numpy as np
import pytest

from helpers import RobotModel
from mj_manipulator.arms.eaik_solver import (
    KinematicsNotDecomposableError,
    MuJoCoEAIKSolver,
    _extract_hp,
    find_locked_joint_index,
    lock_coverage,
    lock_values,
)
from mj_manipulator.arms.factory import arm_base_body_id
from mj_manipulator.arms.franka import add_franka_ee_site, create_franka_arm
from mj_manipulator.arms.iiwa14 import create_iiwa14_arm
from mj_manipulator.arms.joint_ranges import JointRanges, drop_duplicate_rows, order_by_distance
from mj_manipulator.arms.poe import PoEChain
from mj_manipulator.arms.ur5e import create_ur5e_arm
from mj_manipulator.core.transforms import make_pose, rotation_about
from mj_manipulator.world.environment import Environment

FK_TOL = 1e-9


# ---------------------------------------------------------------------- fixtures
# The arms from each model source: IK is exact on the Menagerie and the built-in models alike.
@pytest.fixture(scope="module")
def ur5e(model_source):
    return create_ur5e_arm(RobotModel("universal_robots_ur5e", model_source).env())


@pytest.fixture(scope="module")
def panda(model_source):
    spec = RobotModel("franka_emika_panda", model_source).spec()
    add_franka_ee_site(spec)
    return create_franka_arm(Environment(spec))


@pytest.fixture(scope="module")
def iiwa(model_source):
    return create_iiwa14_arm(RobotModel("kuka_iiwa_14", model_source).env())


def _random_configs(arm, n, seed):
    lo, hi = arm.get_joint_limits()
    return np.random.default_rng(seed).uniform(lo, hi, size=(n, arm.dof))


def _hp(arm):
    return _extract_hp(
        arm.model,
        arm.data,
        list(arm.joint_ids),
        arm.joint_qpos_indices,
        arm.ee_site_id,
        arm_base_body_id(arm),
    )


def _world_to_base(arm):
    b = arm_base_body_id(arm)
    T = make_pose(arm.data.xmat[b].reshape(3, 3), arm.data.xpos[b])
    return np.linalg.inv(T)


# ---------------------------------------------------------------------- extraction
class TestExtractHP:
    def test_shapes_units_and_snapping(self, ur5e):
        H, P, R6T = _hp(ur5e)
        assert H.shape == (6, 3) and P.shape == (7, 3) and R6T.shape == (3, 3)
        np.testing.assert_allclose(np.linalg.norm(H, axis=1), 1.0, atol=1e-12)
        for arr in (H, P, R6T):
            assert not np.any((np.abs(arr) > 0) & (np.abs(arr) < 1e-9))
        # UR5e: three parallel inner axes, as EAIK needs them (exactly equal after snapping)
        assert np.array_equal(H[1], H[2]) and np.array_equal(H[2], H[3])

    @pytest.mark.parametrize("name", ["ur5e", "panda", "iiwa"])
    def test_poe_fk_matches_mujoco(self, request, model_source, name):
        arm = request.getfixturevalue(name)
        chain = PoEChain(*_hp(arm))
        W2B = _world_to_base(arm)
        for q in _random_configs(arm, 20, seed=1):
            expected = W2B @ arm.forward_kinematics(q)
            np.testing.assert_allclose(chain.fk(q), expected, atol=1e-12)

    def test_uses_scratch_data(self, panda):
        before = panda.data.qpos.copy()
        panda.data.qpos[panda.joint_qpos_indices] = 0.3
        snapshot = panda.data.qpos.copy()
        H1, P1, _ = _hp(panda)
        np.testing.assert_array_equal(panda.data.qpos, snapshot)
        panda.data.qpos[:] = before
        H0, P0, _ = _hp(panda)
        np.testing.assert_array_equal(H0, H1)  # extracted at q = 0 whatever the live state
        np.testing.assert_array_equal(P0, P1)

    def test_rejects_joints_not_forming_the_chain(self, panda):
        ids = list(panda.joint_ids)
        with pytest.raises(ValueError, match="joints between the base body"):
            _extract_hp(
                panda.model,
                panda.data,
                ids[::-1],
                panda.model.jnt_qposadr[ids[::-1]],
                panda.ee_site_id,
                arm_base_body_id(panda),
            )


# ---------------------------------------------------------------------- locked joint
class TestFindLockedJointIndex:
    def test_panda_locks_last_joint(self, panda):
        H, P, _ = _hp(panda)
        assert find_locked_joint_index(H, P, panda.get_joint_limits(), n_poses=100) == 6

    def test_iiwa_locks_a_middle_joint_not_the_elbow(self, iiwa):
        # joints 3 and 5 (indices 2, 4) both solve ~99.8 % (ties at 100 poses); the elbow
        # (index 3) decomposes on paper but solves nothing
        H, P, _ = _hp(iiwa)
        assert find_locked_joint_index(H, P, iiwa.get_joint_limits(), n_poses=100) in (2, 4)
        assert lock_coverage(H, P, iiwa.get_joint_limits(), 3, n_poses=20) == 0.0

    def test_six_dof_rejected(self, ur5e):
        H, P, _ = _hp(ur5e)
        with pytest.raises(ValueError, match="7-joint"):
            find_locked_joint_index(H, P)

    def test_lock_levels_are_disjoint_and_avoid_centre(self):
        levels = [lock_values(-2.0, 2.0, 8, level) for level in range(3)]
        allv = np.concatenate(levels)
        assert len(np.unique(np.round(allv, 12))) == allv.size == 8 * (1 + 2 + 4)
        assert np.min(np.abs(allv)) > 1e-3  # 0 (often degenerate) is never a lock value
        assert allv.min() > -2.0 and allv.max() < 2.0


# ---------------------------------------------------------------------- round trips
def _fk_errors(arm, q, target):
    """Position error (m) and largest rotation-matrix entry error of FK(q) vs ``target``."""
    T = arm.forward_kinematics(q)
    return np.linalg.norm(T[:3, 3] - target[:3, 3]), np.abs(T[:3, :3] - target[:3, :3]).max()


def _check_solutions(arm, sols, target):
    for s in sols:
        assert arm.within_limits(s)
        dp, dr = _fk_errors(arm, s, target)
        assert dp <= FK_TOL and dr <= FK_TOL


class TestRoundTrip:
    @pytest.mark.parametrize("name,min_share", [("ur5e", 1.0), ("panda", 0.96), ("iiwa", 0.96)])
    def test_fk_ik_round_trip(self, request, model_source, name, min_share):
        arm = request.getfixturevalue(name)
        solved = 0
        configs = _random_configs(arm, 25, seed=2)
        for q in configs:
            target = arm.forward_kinematics(q)
            sols = arm.ik_solver.solve_valid(target)
            solved += bool(sols)
            _check_solutions(arm, sols[:10], target)
        assert solved / len(configs) >= min_share

    def test_ur5e_recovers_the_original_configuration_first(self, ur5e):
        for q in _random_configs(ur5e, 10, seed=3):
            sols = ur5e.ik_solver.solve_valid(ur5e.forward_kinematics(q), q_init=q)
            np.testing.assert_allclose(sols[0], q, atol=1e-7)

    def test_default_reference_is_live_configuration(self, ur5e):
        q = _random_configs(ur5e, 1, seed=4)[0]
        ur5e.set_joint_positions(q)
        try:
            sols = ur5e.ik_solver.solve_valid(ur5e.get_ee_pose())
            np.testing.assert_allclose(sols[0], q, atol=1e-7)
        finally:
            ur5e.set_joint_positions(np.zeros(6))

    @pytest.mark.parametrize("name", ["panda", "iiwa"])
    def test_ordering_by_distance(self, request, model_source, name):
        arm = request.getfixturevalue(name)
        q_ref = _random_configs(arm, 1, seed=6)[0]
        lengths = []
        for q in _random_configs(arm, 5, seed=5):
            sols = arm.ik_solver.solve_valid(arm.forward_kinematics(q), q_init=q_ref)
            d = [np.linalg.norm(s - q_ref) for s in sols]
            assert d == sorted(d)
            lengths.append(len(sols))
        assert max(lengths) > 1

    def test_solve_is_a_superset_of_solve_valid(self, panda):
        for q in _random_configs(panda, 3, seed=9):
            target = panda.forward_kinematics(q)
            everything = np.array(panda.ik_solver.solve(target))
            for s in panda.ik_solver.solve_valid(target):
                assert np.min(np.abs(everything - s).max(axis=1)) < 1e-12

    def test_seventh_joint_slice_of_q_init_is_used(self, panda):
        # Locking the last joint costs one EAIK robot, so q_init's own value is swept too:
        # for a small pose change the nearest solution keeps joint 7 exactly.
        q = np.array([0.2, 0.3, -0.1, -1.8, 0.1, 1.9, 0.4])
        target = panda.forward_kinematics(q + np.array([0.01, -0.01, 0.01, 0, 0.01, 0, 0]))
        sols = panda.ik_solver.solve_valid(target, q_init=q)
        assert sols[0][6] == pytest.approx(q[6], abs=1e-12)
        assert np.linalg.norm(sols[0] - q) < 0.05

    @pytest.mark.parametrize("name", ["iiwa", "ur5e"])
    def test_max_solutions_returns_the_nearest(self, request, model_source, name):
        arm = request.getfixturevalue(name)
        q = _random_configs(arm, 1, seed=7)[0]
        target = arm.forward_kinematics(q)
        q_ref = _random_configs(arm, 1, seed=8)[0]  # not a solution: aliases matter
        full = arm.ik_solver.solve_valid(target, q_init=q_ref)
        one = arm.ik_solver.solve_valid(target, q_init=q_ref, max_solutions=1)
        three = arm.ik_solver.solve_valid(target, q_init=q_ref, max_solutions=3)
        assert len(one) == 1 and len(three) == 3
        np.testing.assert_array_equal(one[0], full[0])
        np.testing.assert_array_equal(np.array(three), np.array(full[:3]))

    def test_solve_includes_out_of_limit_solutions(self, panda):
        found_invalid = False
        for q in _random_configs(panda, 10, seed=8):
            target = panda.forward_kinematics(q)
            all_sols = panda.ik_solver.solve(target)
            valid = [s for s in all_sols if panda.within_limits(s)]
            found_invalid |= len(valid) < len(all_sols)
            for s in all_sols:  # every one is an exact solution of the pose
                assert _fk_errors(panda, s, target)[0] <= FK_TOL
        assert found_invalid


class TestOtherLockChoices:
    """Both sweep strategies: first-joint lock (one robot) and a middle joint (a bank)."""

    @pytest.mark.parametrize("name,k", [("iiwa", 0), ("iiwa", 2), ("panda", 5)])
    def test_round_trip(self, request, model_source, name, k):
        arm = request.getfixturevalue(name)
        solver = MuJoCoEAIKSolver(
            arm.model,
            arm.data,
            list(arm.joint_ids),
            arm.joint_qpos_indices,
            arm.ee_site_id,
            arm_base_body_id(arm),
            arm.get_joint_limits(),
            fixed_joint_index=k,
        )
        solved = 0
        for q in _random_configs(arm, 12, seed=10):
            target = arm.forward_kinematics(q)
            sols = solver.solve_valid(target)
            solved += bool(sols)
            _check_solutions(arm, sols[:5], target)
        assert solved >= 11


class TestSixDofFastPath:
    def test_matches_the_general_path(self, ur5e):
        # solve_valid on a 6-DOF arm takes a lean path; the general 7-DOF-capable loop
        # (switched on here through the private flag) must give the same answer
        solver = ur5e.ik_solver
        lo, hi = ur5e.get_joint_limits()
        rng = np.random.default_rng(7)
        pairs = zip(rng.uniform(lo, hi, (60, 6)), rng.uniform(lo, hi, (60, 6)), strict=True)
        for q, q_init in pairs:
            target = ur5e.forward_kinematics(q)
            fast = solver.solve_valid(target, q_init=q_init)
            solver._fast = False
            try:
                slow = solver.solve_valid(target, q_init=q_init)
            finally:
                solver._fast = True
            assert len(fast) == len(slow)
            np.testing.assert_allclose(np.array(fast), np.array(slow), atol=1e-9)

    @pytest.mark.parametrize("name", ["panda", "iiwa"])
    def test_seven_dof_matches_the_general_path(self, request, model_source, name):
        # the 7-DOF fast path trusts EAIK's exact rows and de-duplicates while ordering;
        # the general loop FK-checks, wraps and de-duplicates first: same answer
        arm = request.getfixturevalue(name)
        solver = arm.ik_solver
        lo, hi = arm.get_joint_limits()
        rng = np.random.default_rng(11)
        pairs = zip(rng.uniform(lo, hi, (40, 7)), rng.uniform(lo, hi, (40, 7)), strict=True)
        for k, (q, q_init) in enumerate(pairs):
            target = arm.forward_kinematics(q)
            limit = None if k % 3 else 1 + k % 4
            fast = solver.solve_valid(target, q_init=q_init, max_solutions=limit)
            solver._fast = False
            try:
                slow = solver.solve_valid(target, q_init=q_init, max_solutions=limit)
            finally:
                solver._fast = True
            assert len(fast) == len(slow)
            np.testing.assert_allclose(np.array(fast), np.array(slow), atol=1e-9)

    def test_seven_dof_duplicates_are_dropped(self, panda):
        # the locked joint's q_init value can equal a grid value: its rows then repeat
        solver = panda.ik_solver
        grid = float(solver._sweep._level(0)[0][3])
        q = np.array([0.3, -0.4, 0.2, -2.0, 0.1, 1.8, grid])
        target = panda.forward_kinematics(q)
        sols = solver.solve_valid(target, q_init=q)
        stacked = np.array(sols)
        assert len(drop_duplicate_rows(stacked)) == len(sols)
        assert np.abs(stacked[0] - q).max() < 1e-9

    def test_elbow_just_past_its_limit_is_rejected(self, ur5e):
        # the UR5e elbow range (±3.1415) is 1.8e-4 rad short of 2π: an elbow of 3.14155 has
        # no in-limit alias, so that branch goes and the other branches stay
        solver = ur5e.ik_solver
        q = np.array([0.4, -1.3, 3.14155, -1.0, 0.7, 0.2])
        assert not ur5e.within_limits(q)
        target = ur5e.forward_kinematics(q)
        raw = solver._sweep.robot.calculate_IK(solver.frame.site_in_base(target)).Q
        assert np.any(np.abs(np.abs(raw[:, 2]) - 3.14155) < 1e-6)  # EAIK finds that branch
        sols = solver.solve_valid(target, q_init=q)
        assert sols and all(ur5e.within_limits(s) for s in sols)
        assert all(abs(abs(s[2]) - 3.14155) > 1e-6 for s in sols)
        solver._fast = False
        try:
            slow = solver.solve_valid(target, q_init=q)
        finally:
            solver._fast = True
        np.testing.assert_allclose(np.array(sols), np.array(slow), atol=1e-9)

    def test_solves_singular_poses(self, ur5e):
        # wrist straight (q5 = 0) or elbow straight (q3 = 0): EAIK often marks every row
        # least-squares; the exact ones are kept
        rng = np.random.default_rng(8)
        lo, hi = ur5e.get_joint_limits()
        solver = ur5e.ik_solver
        only_least_squares = 0
        for k, joint in enumerate([4, 2] * 10):
            q = rng.uniform(lo, hi)
            q[joint] = 0.0
            target = ur5e.forward_kinematics(q)
            raw = solver._sweep.robot.calculate_IK(solver.frame.site_in_base(target))
            only_least_squares += bool(raw.is_LS.all())
            sols = solver.solve_valid(target, q_init=q)
            assert sols, f"case {k}: no solution for a reachable singular pose"
            _check_solutions(ur5e, sols[:4], target)
        assert only_least_squares >= 1  # the case the old "drop least-squares rows" missed


class TestAliases:
    def test_ur5e_default_lists_each_branch_once_at_its_nearest_alias(self, ur5e):
        q = np.array([0.5, -1.0, 1.2, -0.7, 0.9, 2.0])
        q_init = q + 2 * np.pi * np.array([-1, 0, 0, 0, -1, 0]) + 0.1
        sols = np.array(ur5e.ik_solver.solve_valid(ur5e.forward_kinematics(q), q_init=q_init))
        assert len(sols) == 8
        near = q + 2 * np.pi * np.array([-1, 0, 0, 0, -1, 0])
        np.testing.assert_allclose(sols[0], near, atol=1e-7)  # the alias next to q_init
        lo, hi = ur5e.get_joint_limits()
        for s in sols:  # no in-limit 2π alias of any joint is nearer to q_init
            for shift in (-2 * np.pi, 2 * np.pi):
                alt = s + shift
                ok = (alt >= lo) & (alt <= hi)
                assert np.all(np.abs(s - q_init)[ok] <= np.abs(alt - q_init)[ok] + 1e-9)

    def test_ur5e_lists_every_in_limit_2pi_alias(self, ur5e):
        q = np.array([0.5, -1.0, 1.2, -0.7, 0.9, 2.0])
        sols = np.array(
            ur5e.ik_solver.solve_valid(ur5e.forward_kinematics(q), q_init=q, aliases=True)
        )
        lo, hi = ur5e.get_joint_limits()
        # brute force: all q + 2πk (k in -2..2 per joint) inside the limits
        shifts = itertools.product(range(-2, 3), repeat=6)
        expected = [q + 2 * np.pi * np.array(k) for k in shifts]
        expected = [e for e in expected if np.all(e >= lo) and np.all(e <= hi)]
        assert len(expected) == 32  # elbow ±π has none, the other five ±2π joints one each
        for e in expected:
            assert np.min(np.abs(sols - e).max(axis=1)) < 1e-7
        assert len(sols) == 8 * 32  # 8 branches for this generic pose

    def test_joint_ranges_wrap_against_brute_force(self):
        lower = np.array([-2.0 * np.pi, -0.5, -np.pi, 0.0])
        upper = np.array([2.0 * np.pi, 4.0, np.pi, 5.0])
        ranges = JointRanges(lower, upper)
        rng = np.random.default_rng(0)
        Q = rng.uniform(-np.pi, np.pi, size=(200, 4))
        Qw, valid = ranges.wrap(Q)
        expanded = ranges.expand_aliases(Qw)
        for row, ok in zip(Q, valid, strict=True):
            cands = [
                row + 2 * np.pi * np.array(k) for k in itertools.product(range(-3, 4), repeat=4)
            ]
            inside = [c for c in cands if np.all(c >= lower) and np.all(c <= upper)]
            assert ok == bool(inside)
            for c in inside:
                assert np.min(np.abs(expanded - c).max(axis=1)) < 1e-9
        assert ranges.within(expanded).all()

    def test_nearest_alias_equals_minimum_over_expansion(self):
        lower = np.array([-2.0 * np.pi, -0.5, -np.pi, 0.0, -7.0])
        upper = np.array([2.0 * np.pi, 4.0, np.pi, 5.0, 12.0])
        ranges = JointRanges(lower, upper)
        rng = np.random.default_rng(1)
        Qw, _ = ranges.wrap(rng.uniform(-np.pi, np.pi, size=(50, 5)))
        for q_ref in rng.uniform(lower, upper, size=(20, 5)):
            near = ranges.nearest_aliases(Qw, q_ref)
            assert ranges.within(near).all()
            full = ranges.expand_aliases(Qw)
            best_full = np.min(np.sum((full - q_ref) ** 2, axis=1))
            best_near = np.min(np.sum((near - q_ref) ** 2, axis=1))
            assert best_near == pytest.approx(best_full, abs=1e-12)

    def test_nearest_in_limits_equals_wrap_then_nearest_aliases(self):
        # wide (±2π, 0..7), exactly-2π-minus-a-bit (the UR5e elbow) and narrow joints
        lower = np.array([-2.0 * np.pi, -3.1415, -0.5, 0.0, -np.pi])
        upper = np.array([2.0 * np.pi, 3.1415, 2.0, 7.0, np.pi])
        ranges = JointRanges(lower, upper)
        rng = np.random.default_rng(4)
        Q = rng.uniform(-np.pi, np.pi, size=(64, 5))
        Q[0, 1] = np.pi - 1e-5  # inside the elbow's 2π period but above its limit
        Qw, _ = ranges.wrap(Q)
        for q_ref in rng.uniform(lower, upper, size=(30, 5)):
            fast = ranges.nearest_in_limits(Q, q_ref)
            slow = ranges.nearest_aliases(Qw, q_ref)
            assert fast.shape == slow.shape
            assert ranges.within(fast).all()
            np.testing.assert_allclose(fast, slow, atol=1e-9)

    def test_order_by_distance(self):
        Q = np.array([[1.0, 0.0], [0.0, 0.0], [3.0, 0.0], [-2.0, 0.5]])
        out = order_by_distance(Q, np.zeros(2))
        np.testing.assert_array_equal(np.array(out), Q[[1, 0, 3, 2]])
        assert len(order_by_distance(Q, np.zeros(2), max_solutions=2)) == 2

    def test_drop_duplicate_rows_against_brute_force(self):
        rng = np.random.default_rng(3)
        base = rng.uniform(-3, 3, size=(30, 7))
        Q = np.vstack([base, base[[2, 5, 5, 17]] + 1e-12, base[[9]] + 1e-6])
        kept = drop_duplicate_rows(Q)
        assert kept.shape[0] == 31  # the three 1e-12 copies go, the 1e-6 one is distinct
        D = np.abs(kept[:, None] - kept[None]).max(axis=2)
        np.fill_diagonal(D, np.inf)
        assert D.min() > 1e-9
        assert drop_duplicate_rows(base).shape == base.shape


# ---------------------------------------------------------------------- frames
class TestFrames:
    def test_follows_a_moving_base(self, model_source):
        env = RobotModel("universal_robots_ur5e", model_source).env()
        arm = create_ur5e_arm(env)
        base = arm_base_body_id(arm)
        q = np.array([0.3, -1.2, 1.0, -0.5, 0.8, 0.1])
        np.testing.assert_allclose(
            arm.ik_solver.solve_valid(arm.forward_kinematics(q), q_init=q)[0], q, atol=1e-7
        )
        env.model.body_pos[base] = [0.4, -0.2, 0.3]
        env.model.body_quat[base] = [np.cos(0.4), 0.0, 0.0, np.sin(0.4)]
        mujoco.mj_forward(env.model, env.data)
        target = arm.forward_kinematics(q)
        sols = arm.ik_solver.solve_valid(target, q_init=q)
        np.testing.assert_allclose(sols[0], q, atol=1e-7)

    def test_tcp_offset(self, model_source):
        tcp = make_pose(rotation_about([1, 0, 0], 0.3), [0.0, 0.02, 0.15])
        env = RobotModel("universal_robots_ur5e", model_source).env()
        arm = create_ur5e_arm(env, tcp_offset=tcp)
        q = np.array([0.1, -1.0, 1.3, -0.2, 1.1, -0.4])
        target = arm.forward_kinematics(q)  # includes the TCP offset
        sols = arm.ik_solver.solve_valid(target, q_init=q)
        np.testing.assert_allclose(sols[0], q, atol=1e-7)
        _check_solutions(arm, sols[:8], target)


# ---------------------------------------------------------------------- failures
class TestFailures:
    def test_unreachable_pose_gives_empty_lists(self, ur5e, panda, iiwa):
        far = make_pose(translation=[3.0, 0.0, 0.5])
        for arm in (ur5e, panda, iiwa):
            assert arm.ik_solver.solve_valid(far) == []
            assert arm.ik_solver.solve(far) == []

    @pytest.mark.parametrize(
        "pose,exc,match",
        [
            (np.eye(3), ValueError, "4x4"),
            (np.diag([2.0, 1.0, 1.0, 1.0]), ValueError, "rotation"),
            (np.full((4, 4), np.nan), ValueError, "NaN"),
            ("pose", TypeError, "4x4"),
            (
                make_pose(translation=[0, 0, 0.5]) + np.r_[[[0] * 4] * 3, [[0, 0, 1, 0]]],
                ValueError,
                "last row",
            ),
        ],
    )
    def test_bad_pose(self, ur5e, pose, exc, match):
        with pytest.raises(exc, match=match):
            ur5e.ik_solver.solve_valid(pose)
        with pytest.raises(exc, match=match):
            ur5e.ik_solver.solve(pose)

    def test_bad_q_init(self, panda):
        pose = panda.forward_kinematics(np.array([0, 0, 0, -1.5, 0, 1.5, 0.0]))
        with pytest.raises(ValueError, match="q_init"):
            panda.ik_solver.solve_valid(pose, q_init=np.zeros(6))
        with pytest.raises(ValueError, match="q_init"):
            panda.ik_solver.solve_valid(pose, q_init=np.full(7, np.nan))
        with pytest.raises(ValueError, match="max_solutions"):
            panda.ik_solver.solve_valid(pose, max_solutions=0)

    def test_bad_construction(self, ur5e, panda):
        common = {
            "model": panda.model,
            "data": panda.data,
            "joint_ids": list(panda.joint_ids),
            "joint_qpos_indices": panda.joint_qpos_indices,
            "ee_site_id": panda.ee_site_id,
            "base_body_id": arm_base_body_id(panda),
        }
        with pytest.raises(ValueError, match="joint_limits"):
            MuJoCoEAIKSolver(**common, joint_limits=(np.zeros(6), np.ones(6)))
        with pytest.raises(ValueError, match="fixed_joint_index"):
            MuJoCoEAIKSolver(**common, joint_limits=panda.get_joint_limits(), fixed_joint_index=9)
        with pytest.raises(KinematicsNotDecomposableError):
            MuJoCoEAIKSolver(**common, joint_limits=panda.get_joint_limits(), fixed_joint_index=0)

    def test_elbow_lock_on_iiwa_fails_its_self_test(self, iiwa):
        # EAIK claims a decomposition with the elbow locked but solves nothing with it
        with pytest.raises(KinematicsNotDecomposableError, match="self-test"):
            MuJoCoEAIKSolver(
                iiwa.model,
                iiwa.data,
                list(iiwa.joint_ids),
                iiwa.joint_qpos_indices,
                iiwa.ee_site_id,
                arm_base_body_id(iiwa),
                iiwa.get_joint_limits(),
                fixed_joint_index=3,
            )

    def test_poe_chain_validates_shapes(self):
        H = np.array([[0, 0, 1.0]] * 6)
        with pytest.raises(ValueError, match="P must have shape"):
            PoEChain(H, np.zeros((6, 3)))
        with pytest.raises(ValueError, match="unit"):
            PoEChain(2 * H, np.zeros((7, 3)))
        chain = PoEChain(H, np.zeros((7, 3)))
        with pytest.raises(ValueError, match="q must have shape"):
            chain.fk(np.zeros(5))

    def test_poe_chain_composes_rotations(self):
        chain = PoEChain(
            np.array([[0, 0, 1.0], [1.0, 0, 0]]), np.array([[0, 0, 1.0], [1, 0, 0], [0, 1, 0]])
        )
        q = np.array([0.4, -1.1])
        R1, R2 = rotation_about([0, 0, 1], q[0]), rotation_about([1, 0, 0], q[1])
        expected_p = (
            np.array([0, 0, 1.0]) + R1 @ np.array([1, 0, 0]) + R1 @ R2 @ np.array([0, 1, 0])
        )
        T = chain.fk(q)
        np.testing.assert_allclose(T[:3, :3], R1 @ R2, atol=1e-14)
        np.testing.assert_allclose(T[:3, 3], expected_p, atol=1e-14)
        assert math.isclose(np.linalg.det(T[:3, :3]), 1.0)


@pytest.mark.parametrize("n", [1, 2, 3, 5, 6, 7, 8])
def test_poe_batched_product_matches_sequential(n):
    rng = np.random.default_rng(n)
    H = rng.normal(size=(n, 3))
    H /= np.linalg.norm(H, axis=1, keepdims=True)
    chain = PoEChain(H, rng.normal(size=(n + 1, 3)), rotation_about([1, 1, 0], 0.3))
    Q = rng.normal(size=(5, n))
    for q, T in zip(Q, chain.fk_batch(Q), strict=True):
        expected = make_pose(translation=chain.P[0])
        for i in range(n):
            expected = (
                expected
                @ make_pose(rotation_about(H[i], q[i]))
                @ make_pose(translation=chain.P[i + 1])
            )
        expected = expected @ make_pose(chain.R_tip)
        np.testing.assert_allclose(T, expected, atol=1e-12)

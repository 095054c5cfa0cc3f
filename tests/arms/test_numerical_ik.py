"""Numerical IK fallback: round trips on Gen3 / xArm 7, determinism, math checks, errors."""

from __future__ import annotations

import numpy as np
import pytest

from mj_manipulator.arms.factory import arm_base_body_id
from mj_manipulator.arms.gen3 import create_gen3_arm
from mj_manipulator.arms.numerical_ik import NumericalIKSolver, rotation_error_vectors
from mj_manipulator.arms.xarm7 import create_xarm7_arm
from mj_manipulator.core.transforms import make_pose, rotation_about, rotation_log
from mj_manipulator.world.environment import Environment

POS_TOL = 1e-5
ROT_TOL = 1e-4


@pytest.fixture(scope="module")
def gen3(gen3_dir):
    return create_gen3_arm(Environment(gen3_dir / "scene.xml"))


@pytest.fixture(scope="module")
def xarm7(xarm7_dir):
    return create_xarm7_arm(Environment(xarm7_dir / "scene.xml"), with_ik="numerical")


def _configs(arm, n, seed):
    lo, hi = arm.get_joint_limits()
    return np.random.default_rng(seed).uniform(lo, hi, size=(n, arm.dof))


def _errors(arm, q, target):
    T = arm.forward_kinematics(q)
    dp = np.linalg.norm(T[:3, 3] - target[:3, 3])
    dr = np.linalg.norm(rotation_log(T[:3, :3].T @ target[:3, :3]))
    return dp, dr


def _solver(arm, **kwargs):
    return NumericalIKSolver(
        arm.model,
        arm.data,
        list(arm.joint_ids),
        arm.joint_qpos_indices,
        arm.ee_site_id,
        arm_base_body_id(arm),
        arm.get_joint_limits(),
        **kwargs,
    )


class TestRoundTrip:
    @pytest.mark.parametrize(
        "name",
        [
            pytest.param("gen3", marks=pytest.mark.menagerie("kinova_gen3")),
            pytest.param("xarm7", marks=pytest.mark.menagerie("ufactory_xarm7")),
        ],
    )
    def test_random_reachable_poses(self, request, name):
        arm = request.getfixturevalue(name)
        assert isinstance(arm.ik_solver, NumericalIKSolver)
        configs = _configs(arm, 20, seed=0)
        solved = 0
        for q in configs:
            target = arm.forward_kinematics(q)
            sols = arm.ik_solver.solve_valid(target)
            solved += bool(sols)
            for s in sols[:5]:
                assert arm.within_limits(s)
                dp, dr = _errors(arm, s, target)
                assert dp <= POS_TOL and dr <= ROT_TOL
        assert solved >= 19

    def test_start_from_nearby_q_init_converges_next_to_it(self, gen3):
        q = np.array([0.3, 0.5, -0.2, 1.4, 0.1, -0.9, 0.6])
        target = gen3.forward_kinematics(q + 0.02)
        sols = gen3.ik_solver.solve_valid(target, q_init=q)
        assert np.linalg.norm(sols[0] - q) < 0.2
        d = [np.linalg.norm(s - q) for s in sols]
        assert d == sorted(d)

    def test_solutions_are_distinct(self, gen3):
        target = gen3.forward_kinematics(_configs(gen3, 1, seed=1)[0])
        sols = np.array(gen3.ik_solver.solve_valid(target))
        D = np.abs(sols[:, None, :] - sols[None, :, :]).max(axis=2)
        np.fill_diagonal(D, np.inf)
        assert D.min() > gen3.ik_solver.duplicate_tolerance

    def test_continuous_joints_get_2pi_aliases(self, gen3):
        # Gen3 joints 1, 3, 5, 7 are continuous (nominal range ±2π): every solution also
        # appears shifted by 2π on those joints when that stays inside ±2π.
        target = gen3.forward_kinematics(np.array([0.2, 0.4, 0.1, 1.2, -0.3, 0.8, 0.5]))
        sols = np.array(gen3.ik_solver.solve_valid(target))
        first = sols[0]
        for j in (0, 2, 4, 6):
            alias = first.copy()
            alias[j] += 2 * np.pi if alias[j] < 0 else -2 * np.pi
            assert np.min(np.abs(sols - alias).max(axis=1)) < 1e-9


class TestDeterminism:
    def test_same_seed_same_answers(self, gen3):
        a, b = _solver(gen3, seed=7), _solver(gen3, seed=7)
        for q in _configs(gen3, 3, seed=2):
            target = gen3.forward_kinematics(q)
            qa = a.solve_valid(target, q_init=np.zeros(7))
            qb = b.solve_valid(target, q_init=np.zeros(7))
            np.testing.assert_array_equal(np.array(qa), np.array(qb))

    def test_repeated_calls_repeat(self, gen3):
        solver = _solver(gen3, seed=3)
        target = gen3.forward_kinematics(_configs(gen3, 1, seed=3)[0])
        first = solver.solve_valid(target, q_init=np.zeros(7))
        again = solver.solve_valid(target, q_init=np.zeros(7))
        np.testing.assert_array_equal(np.array(first), np.array(again))

    def test_generator_accepted(self, gen3):
        solver = _solver(gen3, seed=np.random.default_rng(11))
        target = gen3.forward_kinematics(_configs(gen3, 1, seed=4)[0])
        assert solver.solve_valid(target)


class TestMath:
    def test_jacobian_matches_finite_differences(self, gen3):
        chain = gen3.ik_solver.chain
        Q = _configs(gen3, 4, seed=5)
        T, J = chain.fk_and_jacobian_batch(Q)
        np.testing.assert_allclose(T, chain.fk_batch(Q), atol=1e-14)
        eps = 1e-6
        for k, q in enumerate(Q):
            for i in range(7):
                dq = np.zeros(7)
                dq[i] = eps
                Tp, Tm = chain.fk(q + dq), chain.fk(q - dq)
                lin = (Tp[:3, 3] - Tm[:3, 3]) / (2 * eps)
                ang = rotation_log(Tp[:3, :3] @ Tm[:3, :3].T) / (2 * eps)
                np.testing.assert_allclose(J[k, :3, i], lin, atol=1e-7)
                np.testing.assert_allclose(J[k, 3:, i], ang, atol=1e-7)

    def test_chain_matches_mujoco(self, xarm7):
        chain = xarm7.ik_solver.chain
        b = arm_base_body_id(xarm7)
        W = make_pose(xarm7.data.xmat[b].reshape(3, 3), xarm7.data.xpos[b])
        for q in _configs(xarm7, 10, seed=6):
            np.testing.assert_allclose(W @ chain.fk(q), xarm7.forward_kinematics(q), atol=1e-12)

    @pytest.mark.parametrize("angle", [0.0, 1e-7, 0.3, 2.0, np.pi - 1e-3, np.pi])
    def test_rotation_error_vectors_against_log(self, angle):
        axis = np.array([0.3, -0.5, 0.8])
        axis /= np.linalg.norm(axis)
        R = rotation_about([0.1, 0.9, 0.2], 0.7)
        R_target = rotation_about(axis, angle) @ R
        v = rotation_error_vectors(R_target, R[None])[0]
        assert np.linalg.norm(v) == pytest.approx(angle, abs=1e-9)
        if angle > 0:
            R_back = rotation_about(v, np.linalg.norm(v)) @ R
            np.testing.assert_allclose(R_back, R_target, atol=1e-9)


class TestFailures:
    def test_unreachable_pose(self, xarm7):
        assert xarm7.ik_solver.solve_valid(make_pose(translation=[3.0, 0.0, 0.3])) == []

    def test_bad_inputs(self, gen3):
        solver = gen3.ik_solver
        with pytest.raises(ValueError, match="4x4"):
            solver.solve_valid(np.eye(3))
        with pytest.raises(ValueError, match="NaN"):
            solver.solve_valid(np.full((4, 4), np.nan))
        with pytest.raises(ValueError, match="rotation"):
            solver.solve(np.diag([1.0, 2.0, 1.0, 1.0]))
        with pytest.raises(ValueError, match="q_init"):
            solver.solve_valid(gen3.forward_kinematics(np.zeros(7)), q_init=[0.0, 1.0])
        with pytest.raises(ValueError, match="n_restarts"):
            _solver(gen3, n_restarts=0)
        with pytest.raises(ValueError, match="position_tolerance"):
            _solver(gen3, position_tolerance=-1.0)

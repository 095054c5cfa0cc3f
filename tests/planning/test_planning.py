"""CBiRRT planning: joint space, edge resolution, certification, planner outcomes, Arm methods."""

from __future__ import annotations

import itertools

import mujoco
import numpy as np
import pytest

from mj_manipulator.planning import (
    CBiRRT,
    CBiRRTConfig,
    ClearanceCertifier,
    EdgeResolution,
    JointSpace,
    MotionValidator,
    PairwiseCertifier,
    PlanningResult,
    PlanStatus,
    compute_lever_arms,
    geom_lever_arms,
)
from mj_manipulator.planning.arm_planner import planning_context

PANDA_READY = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785])


# ---------------------------------------------------------------------------- scenes
def _panda_spec(panda, *, worktop: bool = True, cans: int = 3):
    from mj_manipulator.arms.franka import add_franka_ee_site, add_franka_finger_exclude

    spec = panda.spec()
    add_franka_ee_site(spec)
    add_franka_finger_exclude(spec)
    wb = spec.worldbody
    if worktop:
        top = wb.add_body(name="worktop", pos=[0.55, 0.0, 0.2])
        top.add_geom(name="worktop_top", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.3, 0.45, 0.02])
    for i, (x, y) in enumerate([(0.5, 0.15), (0.62, -0.18), (0.42, -0.05)][:cans]):
        can = wb.add_body(name=f"can_{i}", pos=[x, y, 0.22 + 0.0615])
        can.add_freejoint()
        can.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.033, 0.0615], mass=0.3)
    return spec


def _env(spec):
    from mj_manipulator.world.environment import Environment

    env = Environment(spec)
    env.data.qpos[:7] = PANDA_READY
    env.data.qpos[7:9] = 0.04  # fingers open
    mujoco.mj_forward(env.model, env.data)
    return env


@pytest.fixture(scope="module")
def panda_env(panda):
    """The Panda (each model source) above a worktop with three cans."""
    return _env(_panda_spec(panda))


@pytest.fixture(scope="module")
def franka(panda_env):
    """The Franka Arm (EAIK) on ``panda_env``."""
    from mj_manipulator.arms.franka import create_franka_arm

    return create_franka_arm(panda_env)


@pytest.fixture(scope="module")
def checker(panda_env):
    """Grasp-aware collision checker of the Panda (no held objects)."""
    from mj_manipulator.collision.checker import CollisionChecker

    return CollisionChecker(panda_env.model, panda_env.data, [f"joint{i}" for i in range(1, 8)])


@pytest.fixture(scope="module")
def space(franka):
    """The Panda's joint space."""
    return JointSpace.for_arm(franka)


@pytest.fixture(scope="module")
def planner(panda_env, checker, space, franka):
    """A CBiRRT on the Panda scene with the pair certificate."""
    model, data = panda_env.model, panda_env.data
    R, owner = geom_lever_arms(model, data, franka.joint_ids)
    cert = PairwiseCertifier(
        model, checker.forward, *checker.distance_pairs(), R, owner, space, franka.joint_ids
    )
    return CBiRRT(
        space,
        checker.is_valid,
        R.max(axis=0),
        certifier=cert,
        ik=lambda pose, q0: franka.ik_solver.solve_valid(pose, q0),
        fk=franka.forward_kinematics,
        jacobian=franka.get_jacobian,
    )


def _valid_samples(space, is_valid, n, seed):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        q = space.sample(rng)
        if is_valid(q):
            out.append(q)
    return out


def _geom_points(model, data, geoms):
    """World coordinates of every mesh vertex / box corner / sphere pole of ``geoms``."""
    pts = []
    for g in geoms:
        R, p = data.geom_xmat[g].reshape(3, 3), data.geom_xpos[g]
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:
            mid = model.geom_dataid[g]
            local = model.mesh_vert[
                model.mesh_vertadr[mid] : model.mesh_vertadr[mid] + model.mesh_vertnum[mid]
            ]
        else:
            s = model.geom_size[g]
            local = np.array(
                [[x, y, z] for x in (-s[0], s[0]) for y in (-s[1], s[1]) for z in (-s[2], s[2])]
            )
        pts.append(p + local @ R.T)
    return np.concatenate(pts)


def _dense_valid(space, is_valid, path, step=0.002):
    """True when every configuration on the polyline, sampled finely in joint space, is valid."""
    for a, b in itertools.pairwise(path):
        n = max(2, int(np.ceil(space.distance(a, b) / step)))
        for t in np.linspace(0.0, 1.0, n):
            if not is_valid(space.interpolate(a, b, t)):
                return False
    return True


# ---------------------------------------------------------------------------- joint space
class TestJointSpace:
    def test_continuous_joints_take_the_short_way_round(self):
        js = JointSpace([-1.0, -np.pi], [1.0, np.pi], continuous=[False, True])
        d = js.difference(np.array([0.0, 3.0]), np.array([0.5, -3.0]))
        assert d == pytest.approx([0.5, 2 * np.pi - 6.0])
        mid = js.interpolate(np.array([0.0, 3.0]), np.array([0.0, -3.0]), 0.5)
        assert js.wrap(mid)[1] == pytest.approx(-np.pi)  # through ±π, not through 0

    def test_unwrap_path_removes_2pi_jumps(self):
        js = JointSpace([-np.pi], [np.pi], continuous=[True])
        path = np.array([[3.0], [-3.1], [-2.9]])
        out = js.unwrap_path(path)
        assert np.all(np.abs(np.diff(out[:, 0])) < 0.5)
        assert np.allclose(js.wrap(out), js.wrap(path))

    def test_bad_limits_raise(self):
        with pytest.raises(ValueError, match="upper"):
            JointSpace([1.0], [0.0])
        with pytest.raises(ValueError, match="continuous"):
            JointSpace([0.0], [1.0], continuous=[True, False])


# ---------------------------------------------------------------------------- edge resolution
class TestEdgeResolution:
    def test_lever_arm_bound_holds_for_every_geom_vertex(self, panda_env, franka, space):
        """Σ r_i |Δq_i| bounds the path length of every collision-geom vertex (FK, 400 steps)."""
        model = panda_env.model
        data = mujoco.MjData(model)
        data.qpos[:] = panda_env.data.qpos
        lever = compute_lever_arms(model, data, franka.joint_ids)
        res = EdgeResolution(lever, space)
        robot = [
            g
            for g in range(model.ngeom)
            if (model.geom_contype[g] or model.geom_conaffinity[g])
            and model.body_rootid[model.geom_bodyid[g]] == model.body("link0").id
        ]
        rng = np.random.default_rng(3)
        worst = 0.0
        for _ in range(12):
            qa, qb = space.sample(rng), space.sample(rng)
            prev, arc = None, 0.0
            for t in np.linspace(0.0, 1.0, 401):
                data.qpos[franka.joint_qpos_indices] = qa + t * (qb - qa)
                mujoco.mj_kinematics(model, data)
                pts = _geom_points(model, data, robot)
                if prev is not None:
                    arc = arc + np.linalg.norm(pts - prev, axis=1)
                prev = pts
            worst = max(worst, float(np.max(arc)) / res.displacement_bound(qa, qb))
        assert worst <= 1.0
        assert worst > 0.3  # and the bound is not absurdly loose

    def test_held_object_counts_in_the_lever_arms(self, panda, franka):
        spec = _panda_spec(panda, cans=1)
        env = _env(spec)
        model = env.model
        hand = model.body("hand").id
        can = model.body("can_0").id
        bare = compute_lever_arms(model, env.data, franka.joint_ids)
        # put the can 0.3 m to the side of the hand and count it as held by the hand
        T = franka.forward_kinematics(PANDA_READY)
        env.data.qpos[
            model.jnt_qposadr[model.body_jntadr[can]] : model.jnt_qposadr[model.body_jntadr[can]]
            + 3
        ] = T[:3, 3] + 0.3 * T[:3, 0]
        holding = compute_lever_arms(model, env.data, franka.joint_ids, attached_bodies={can: hand})
        assert np.all(holding >= bare - 1e-12)
        assert holding[-1] > bare[-1] + 0.2  # the wrist joint now swings a 0.3 m object

    def test_checked_samples_are_at_most_5mm_apart_for_every_point(self, panda_env, franka, space):
        """The validator's sample spacing moves no geom vertex more than δ = 5 mm."""
        model = panda_env.model
        data = mujoco.MjData(model)
        data.qpos[:] = panda_env.data.qpos
        lever = compute_lever_arms(model, data, franka.joint_ids)
        res = EdgeResolution(lever, space, max_displacement=0.005)
        seen = []
        validator = MotionValidator(space, res, lambda q: seen.append(q.copy()) or True)
        robot = [
            g for g in range(model.ngeom) if model.geom_contype[g] and model.geom_bodyid[g] > 0
        ]
        qa, qb = PANDA_READY, PANDA_READY + np.array([0.8, -0.4, 0.3, 0.5, -0.6, 0.2, 1.0])
        assert validator.segment_valid(qa, qb)
        assert len(seen) == res.num_steps(qa, qb)  # n - 1 interior samples + the end
        qs = sorted([*seen, qa], key=lambda q: float((q - qa) @ (qb - qa)))
        pts = []
        for q in qs:
            data.qpos[franka.joint_qpos_indices] = q
            mujoco.mj_kinematics(model, data)
            pts.append(_geom_points(model, data, robot))
        step = max(float(np.max(np.linalg.norm(b - a, axis=1))) for a, b in itertools.pairwise(pts))
        assert step <= 0.005
        assert res.num_steps(qa, qb) == int(np.ceil(res.displacement_bound(qa, qb) / 0.005))


# ---------------------------------------------------------------------------- certification
class TestCertification:
    def test_half_step_clearance_rule(self, panda_env, checker, franka, space):
        """Steps of D <= δ with clearance >= δ/2 at both ends certify; the rule is sound."""
        lever = compute_lever_arms(panda_env.model, panda_env.data, franka.joint_ids)
        res = EdgeResolution(lever, space)
        cert = ClearanceCertifier(res, checker.clearance)
        delta = 0.005
        qa = PANDA_READY
        qb = qa + np.array([0.01, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        qb = qa + (qb - qa) * (delta / res.displacement_bound(qa, qb))  # D == δ exactly
        assert checker.clearance(qa, 0.1) >= delta / 2 and checker.clearance(qb, 0.1) >= delta / 2
        assert cert.certify_segment(qa, qb) == (True, "")
        assert cert.queries == 2  # no refinement needed

    def test_certified_segments_are_free_and_colliding_ones_rejected(
        self, checker, franka, space, panda_env
    ):
        model, data = panda_env.model, panda_env.data
        R, owner = geom_lever_arms(model, data, franka.joint_ids)
        pair = PairwiseCertifier(
            model, checker.forward, *checker.distance_pairs(), R, owner, space, franka.joint_ids
        )
        scalar = ClearanceCertifier(EdgeResolution(R.max(axis=0), space), checker.clearance)
        rng = np.random.default_rng(5)
        certified = colliding = 0
        for _ in range(80):
            qa, qb = _valid_samples(space, checker.is_valid, 2, seed=int(rng.integers(1 << 30)))
            ok_pair, _ = pair.certify_segment(qa, qb)
            ok_scalar, _ = scalar.certify_segment(qa, qb)
            free = _dense_valid(space, checker.is_valid, np.stack([qa, qb]), step=0.004)
            if ok_pair or ok_scalar:
                assert free  # soundness: a certificate is never wrong
            assert ok_pair or not ok_scalar  # the pairwise test is at least as strong
            certified += ok_pair
            colliding += not free
            if certified >= 3 and colliding >= 3:
                break
        assert certified >= 3 and colliding >= 3  # both outcomes were exercised

    def test_motion_bound_limits_how_fast_every_pair_distance_changes(
        self, checker, franka, space, panda_env
    ):
        """|d_p(t1) - d_p(t2)| <= D_p |t1 - t2| for exact pair distances on dense samples.

        Segments mix joint directions (the first-order bound must use signed joint
        motions: the twists of two joints can add or cancel).
        """
        model, data = panda_env.model, panda_env.data
        R, owner = geom_lever_arms(model, data, franka.joint_ids)
        g1, g2, allowance = checker.distance_pairs()
        cert = PairwiseCertifier(
            model, checker.forward, g1, g2, allowance, R, owner, space, franka.joint_ids
        )
        rng = np.random.default_rng(9)
        ts = np.linspace(0.0, 1.0, 41)
        worst = 0.0
        for _ in range(6):
            qa = PANDA_READY + rng.uniform(-0.6, 0.6, 7)
            qb = qa + rng.choice([-1.0, 1.0], 7) * rng.uniform(0.1, 0.4, 7)
            a, b = cert.samples([qa, qb])
            rows = np.arange(g1.size)
            D = cert._motion(a, b, rows, space.difference(qa, qb))
            dist = np.empty((ts.size, g1.size))
            for i, t in enumerate(ts):
                posed = checker.forward(qa + t * (qb - qa))
                for p in range(g1.size):
                    dist[i, p] = mujoco.mj_geomDistance(
                        model, posed, int(g1[p]), int(g2[p]), 10.0, None
                    )
            rate = np.abs(np.diff(dist, axis=0)).max(axis=0) / (ts[1] - ts[0])
            assert np.all(rate <= D + 1e-9), (rate - D).max()
            worst = max(worst, float((rate / np.maximum(D, 1e-12)).max()))
        assert worst > 0.2  # the bound is not vacuous: some pair comes close to it


# ---------------------------------------------------------------------------- planner
class TestPlannerOutcomes:
    def test_same_seed_same_path(self, planner, checker, space):
        goal = _valid_samples(space, checker.is_valid, 1, seed=11)[0]
        a = planner.plan(PANDA_READY, goal, seed=7)
        b = planner.plan(PANDA_READY, goal, seed=7)
        assert a.success and b.success
        assert np.array_equal(a.path, b.path)

    def test_returned_path_is_certified_and_densely_valid(self, planner, checker, space):
        for goal in _valid_samples(space, checker.is_valid, 3, seed=21):
            r = planner.plan(PANDA_READY, goal, seed=1, timeout=5.0)
            assert r.success, r
            assert r.stats["certified"] == 1.0
            assert np.allclose(r.path[0], PANDA_READY) and np.allclose(r.path[-1], goal)
            assert _dense_valid(space, checker.is_valid, r.path)

    def test_paths_agree_with_the_independent_fcl_certificate(self, planner, checker, space):
        """python-fcl swept-volume check finds no collision on returned paths."""
        cc = pytest.importorskip("mj_manipulator.collision.continuous")
        fcl_checker = cc.ContinuousCollisionChecker(checker)
        for goal in _valid_samples(space, checker.is_valid, 2, seed=21):
            r = planner.plan(PANDA_READY, goal, seed=1)
            assert r.success, r
            contact = fcl_checker.check_path(r.path)
            assert contact is None or contact.status is not cc.ContinuousStatus.COLLISION, contact

    def test_timeout_is_a_result(self, planner):
        start = PANDA_READY
        goal = PANDA_READY.copy()
        goal[0] = 2.5  # behind the robot: cannot be done in 1 ms
        r = planner.plan(start, goal, timeout=1e-3, seed=0)
        assert r.status is PlanStatus.TIMEOUT and not r.success and r.path is None

    def test_abort_fn_stops_the_search(self, planner):
        calls = []

        def abort():
            calls.append(1)
            return True

        goal = PANDA_READY.copy()
        goal[0] = 2.5
        r = planner.plan(PANDA_READY, goal, abort_fn=abort, seed=0, direct_connect_goals=0)
        assert r.status is PlanStatus.ABORTED and r.path is None
        assert calls

    def test_start_and_goal_in_collision(self, planner, franka, checker):
        into_table = np.array([0.0, 1.2, 0.0, -0.5, 0.0, 1.5, 0.785])
        assert not checker.is_valid(into_table)
        r = planner.plan(into_table, PANDA_READY)
        assert r.status is PlanStatus.START_IN_COLLISION
        r = planner.plan(PANDA_READY, into_table)
        assert r.status is PlanStatus.GOAL_IN_COLLISION

    def test_goal_outside_limits_and_bad_input(self, planner):
        far = PANDA_READY.copy()
        far[3] = 1.0  # joint4 upper limit is -0.0698
        assert planner.plan(PANDA_READY, far).status is PlanStatus.INVALID_INPUT
        with pytest.raises(ValueError, match="goal"):
            planner.plan(PANDA_READY, np.zeros(6))
        with pytest.raises(ValueError, match="NaN"):
            planner.plan(PANDA_READY, np.full(7, np.nan))
        with pytest.raises(ValueError, match="exactly one"):
            planner.plan(PANDA_READY)
        with pytest.raises(ValueError, match="timeout"):
            planner.plan(PANDA_READY, PANDA_READY, timeout=-1.0)
        with pytest.raises(TypeError, match="unknown planner options"):
            planner.plan(PANDA_READY, PANDA_READY, stepsize=0.1)

    def test_several_goals_report_which_was_reached(self, planner, checker, space):
        goals = _valid_samples(space, checker.is_valid, 3, seed=31)
        r = planner.plan(PANDA_READY, goals, seed=2)
        assert r.success and r.goal_index in (0, 1, 2)
        assert np.allclose(r.path[-1], goals[r.goal_index])


class TestTSRPlanning:
    def test_goal_tsr_is_reached_and_labelled(self, planner, franka):
        from mj_manipulator.tsr import TSR

        T = franka.forward_kinematics(PANDA_READY)
        unreachable = TSR.from_pose(T @ _translation([5.0, 0.0, 0.0]))
        reachable = TSR(T0_w=T @ _translation([0.05, 0.1, 0.1]), Bw=_bounds(xyz=0.03, yaw=np.pi))
        r = planner.plan(PANDA_READY, goal_tsrs=[unreachable, reachable], seed=4)
        assert r.success, r
        assert r.goal_index == 1
        assert reachable.distance(franka.forward_kinematics(r.path[-1]))[0] < 1e-6
        again = planner.plan(PANDA_READY, goal_tsrs=[unreachable, reachable], seed=4)
        assert np.array_equal(again.path, r.path)  # TSR sampling and IK are seeded too

    def test_unreachable_pose_is_no_ik(self, planner, franka):
        from mj_manipulator.tsr import TSR

        T = franka.forward_kinematics(PANDA_READY) @ _translation([3.0, 0.0, 0.0])
        r = planner.plan(PANDA_READY, goal_tsrs=[TSR.from_pose(T)], timeout=1.0)
        assert r.status is PlanStatus.NO_IK

    def test_constraint_with_rotated_frames_holds_at_every_waypoint(self, planner, franka):
        """Orientation held within ±0.15 rad about two axes of a rotated, offset TSR frame."""
        from mj_manipulator.tsr import TSR

        T_start = franka.forward_kinematics(PANDA_READY)
        T0_w = np.eye(4)  # an arbitrary TSR frame, neither identity nor aligned with the hand
        T0_w[:3, :3] = _rotation([1.0, 2.0, 0.5], 0.7)
        T0_w[:3, 3] = [0.2, -0.1, 0.3]
        Tw_e = np.linalg.inv(T0_w) @ T_start  # zero displacement = the start pose
        Bw = np.array([[-1, 1], [-1, 1], [-1, 1], [-0.15, 0.15], [-0.15, 0.15], [-np.pi, np.pi]])
        constraint = TSR(T0_w=T0_w, Tw_e=Tw_e, Bw=Bw)
        assert constraint.distance(T_start)[0] < 1e-9
        goal_pose = T_start @ _translation([0.1, -0.15, -0.05])
        r = planner.plan(
            PANDA_READY,
            goal_tsrs=[TSR.from_pose(goal_pose)],
            constraint_tsrs=[constraint],
            seed=3,
            timeout=10.0,
        )
        assert r.success, r
        for q in r.path:
            assert constraint.distance(franka.forward_kinematics(q))[0] < 1e-3
        for a, b in itertools.pairwise(r.path):  # short steps: the segments stay close too
            assert constraint.distance(franka.forward_kinematics(0.5 * (a + b)))[0] < 1e-2


class TestTreeBalance:
    @pytest.mark.parametrize("balance", [False, True])
    def test_a_tree_twice_the_size_of_the_other_waits(self, balance):
        """The goal sits in a cell no extension can leave: balanced, the start tree waits."""
        from mj_manipulator.planning.endpoints import EndpointSet
        from mj_manipulator.planning.lever_arms import EdgeResolution
        from mj_manipulator.planning.motion_validator import MotionValidator
        from mj_manipulator.planning.search import BiTreeSearch, SearchStopError
        from mj_manipulator.planning.tree import Tree

        space = JointSpace([-1.0, -1.0], [1.0, 1.0])
        start, goal = np.array([-0.8, 0.0]), np.array([0.8, 0.0])

        def is_valid(q):  # a moat of width 0.2 around the goal
            r = np.linalg.norm(q - goal)
            return r < 1e-9 or r > 0.3

        validator = MotionValidator(space, EdgeResolution(np.array([0.5, 0.5]), space), is_valid)
        settings = CBiRRTConfig(max_iterations=200, balance_trees=balance).search_settings()
        search = BiTreeSearch(
            space, validator, settings, np.random.default_rng(0), deadline=float("inf")
        )
        trees = (Tree(space), Tree(space))
        trees[0].add_root(start, 0)
        trees[1].add_root(goal, 0)
        sides = tuple(EndpointSet(validator, configurations=q[None, :]) for q in (start, goal))
        with pytest.raises(SearchStopError):
            search.run(trees, sides, direct=False)
        assert len(trees[1]) == 1  # the goal never grew
        if balance:
            assert len(trees[0]) <= 3  # at most twice the goal tree, plus one step
        else:
            assert len(trees[0]) > 50  # strict alternation keeps growing the start tree


class TestContinuousJoints:
    def test_plan_wraps_through_pi(self):
        """A free-spinning joint goes 3.0 → -3.0 the short way (0.28 rad), path unwrapped."""
        space = JointSpace([-np.pi, -1.0], [np.pi, 1.0], continuous=[True, False])
        planner = CBiRRT(space, lambda q: True, np.array([0.5, 0.3]))
        r = planner.plan(np.array([3.0, 0.0]), np.array([-3.0, 0.2]), seed=0)
        assert r.success
        assert r.path_length == pytest.approx(np.hypot(2 * np.pi - 6.0, 0.2), rel=1e-6)
        assert np.all(np.abs(np.diff(r.path[:, 0])) < 0.5)
        assert space.wrap(r.path[-1])[0] == pytest.approx(-3.0)

    def test_wrap_avoids_an_obstacle_in_the_middle(self):
        """With the short way blocked at ±π the planner must go the long way round."""
        space = JointSpace([-np.pi], [np.pi], continuous=[True])

        def is_valid(q):
            return abs(space.wrap(q)[0]) < 3.1

        planner = CBiRRT(space, is_valid, np.array([0.5]))
        r = planner.plan(np.array([3.0]), np.array([-3.0]), seed=0)
        assert r.success
        assert r.path_length >= 6.0 - 1e-9  # the long way round
        assert _dense_valid(space, is_valid, r.path)


# ---------------------------------------------------------------------------- Arm methods
class TestArmPlanning:
    def test_plan_to_configuration_and_retime(self, franka, checker, space, panda_env):
        qpos_before = panda_env.data.qpos.copy()
        goal = _valid_samples(space, checker.is_valid, 1, seed=41)[0]
        r = franka.plan_to_configuration(goal, seed=0)
        assert isinstance(r, PlanningResult) and r.success, r
        assert np.allclose(r.path[0], franka.get_joint_positions())
        assert np.array_equal(panda_env.data.qpos, qpos_before)  # live data untouched
        traj = franka.retime(r)
        assert np.allclose(traj.positions[-1], goal, atol=1e-6)

    def test_plan_to_pose_and_poses(self, franka):
        T = franka.forward_kinematics(PANDA_READY) @ _translation([0.08, -0.1, 0.05])
        r = franka.plan_to_pose(T, seed=1)
        assert r.success, r
        T_end = franka.forward_kinematics(r.path[-1])
        assert np.allclose(T_end, T, atol=1e-6)
        far = T @ _translation([4.0, 0.0, 0.0])
        r = franka.plan_to_poses([far, T], seed=1)
        assert r.success and r.goal_index == 1

    def test_failed_plan_cannot_be_retimed(self, franka):
        r = franka.plan_to_configuration(np.array([0.0, 1.2, 0.0, -0.5, 0.0, 1.5, 0.785]))
        assert r.status is PlanStatus.GOAL_IN_COLLISION
        with pytest.raises(ValueError, match="failed"):
            franka.retime(r)

    def test_lift_from_resting_contact_with_a_held_can(self, panda):
        """A can held in the hand and resting on the worktop can be lifted off it."""
        from mj_manipulator.arms.franka import create_franka_arm
        from mj_manipulator.collision.grasp_manager import GraspManager

        env = _env(_panda_spec(panda, cans=1))
        model, data = env.model, env.data
        gm = GraspManager(model, data)
        arm = create_franka_arm(env, grasp_manager=gm)
        # hand pointing down, palm 5 mm above the can's top; the can rests on the worktop
        can_adr = model.jnt_qposadr[model.body_jntadr[model.body("can_0").id]]
        can_xy = data.qpos[can_adr : can_adr + 2].copy()
        T = np.eye(4)
        T[:3, :3] = np.diag([1.0, -1.0, -1.0])
        T[:3, 3] = [can_xy[0], can_xy[1], 0.22 + 0.123 + 0.005]
        ctx = planning_context(arm)
        solutions = arm.inverse_kinematics(T, PANDA_READY)
        valid = [q for q in solutions if ctx.checker.is_valid(q)]
        assert valid, "no collision-free grasp configuration"
        q = valid[0]
        arm.set_joint_positions(q)
        gm.mark_grasped("can_0", arm.name)
        gm.attach_object("can_0", "hand")
        ctx.sync()
        assert ctx.checker.held_objects == ["can_0"]
        assert ctx.checker.is_valid(q)
        lift = arm.forward_kinematics(q)
        lift[2, 3] += 0.15
        r = arm.plan_to_pose(lift, seed=0)
        assert r.success, r
        assert r.stats["certified"] == 1.0


# ---------------------------------------------------------------------------- helpers
def _translation(xyz) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = xyz
    return T


def _rotation(axis, angle) -> np.ndarray:
    from mj_manipulator.core.transforms import rotation_about

    return rotation_about(axis, angle)


def _bounds(xyz: float = 0.0, yaw: float = 0.0) -> np.ndarray:
    Bw = np.zeros((6, 2))
    Bw[:3, 0], Bw[:3, 1] = -xyz, xyz
    Bw[5] = [-yaw, yaw]
    return Bw


def test_config_validation():
    with pytest.raises(ValueError, match="step_size"):
        CBiRRTConfig(step_size=0.0)
    with pytest.raises(ValueError, match="search_displacement"):
        CBiRRTConfig(max_displacement=0.01, search_displacement=0.005)

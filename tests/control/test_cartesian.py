"""CartesianController on Menagerie arms: the QP's math, exact limits, singularities, motions."""

import itertools

import mujoco
import numpy as np
import pytest

from mj_manipulator.control.cartesian import (
    LIMIT_JOINT,
    LIMIT_VELOCITY,
    CartesianController,
    CartesianControllerConfig,
    CartesianTermination,
)
from mj_manipulator.control.cartesian_qp import (
    OsqpSettings,
    make_box_qp_solver,
    upper_triangle_csc,
)
from mj_manipulator.core.config import ArmConfig, KinematicLimits
from mj_manipulator.core.transforms import make_pose, pose_error, rotation_about, rotation_log
from mj_manipulator.execution.executor import KinematicExecutor
from mj_manipulator.model.arm import Arm
from mj_manipulator.world.environment import Environment

PANDA_JOINTS = [f"joint{i}" for i in range(1, 8)]
PANDA_HOME = np.array([0.0, 0.0, 0.0, -1.57079, 0.0, 1.57079, -0.7853])
# Franka datasheet joint velocity / acceleration limits (test fixtures, not library constants).
PANDA_LIMITS = KinematicLimits(
    velocity=np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]),
    acceleration=np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]),
)
UR5E_JOINTS = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
]
UR5E_HOME = np.array([-1.5708, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])
WEIGHTS = np.array([1.0, 1.0, 1.0, 0.1, 0.1, 0.1])  # default length_scale 0.1 m
DT = 0.008


def _panda_spec(panda, with_table: bool = False) -> mujoco.MjSpec:
    spec = panda.spec()
    site = spec.body("hand").add_site()
    site.name = "grasp_site"
    site.pos = [0.0, 0.0, 0.1034]
    if with_table:
        body = spec.worldbody.add_body()
        body.name = "table"
        body.pos = [0.55, 0.0, 0.15]
        geom = body.add_geom()
        geom.name = "table_top"
        geom.type = mujoco.mjtGeom.mjGEOM_BOX
        geom.size = [0.15, 0.15, 0.02]
    return spec


def _panda_config() -> ArmConfig:
    return ArmConfig(
        name="panda", joint_names=PANDA_JOINTS, kinematic_limits=PANDA_LIMITS, ee_site="grasp_site"
    )


@pytest.fixture(scope="module")
def panda_model(builtin_panda):
    return _panda_spec(builtin_panda).compile()


@pytest.fixture
def panda(panda_model):
    arm = Arm(
        Environment(panda_model),
        _panda_config(),
    )
    arm.set_joint_positions(PANDA_HOME)
    return arm


@pytest.fixture
def ur5e(builtin_ur5e):
    arm = Arm(
        Environment(builtin_ur5e.spec()),
        ArmConfig(
            name="ur5e",
            joint_names=UR5E_JOINTS,
            kinematic_limits=KinematicLimits(np.full(6, np.pi), np.full(6, 8.0)),
            ee_site="attachment_site",
        ),
    )
    arm.set_joint_positions(UR5E_HOME)
    return arm


def _brute_force_box_qp(H, g, lower, upper):
    """Exact box-QP minimiser by enumerating every (free / at lower / at upper) pattern."""
    n = len(g)
    best_value, best_x = np.inf, None
    for pattern in itertools.product((0, 1, 2), repeat=n):
        x = np.where(np.array(pattern) == 1, lower, np.where(np.array(pattern) == 2, upper, 0.0))
        free = [i for i in range(n) if pattern[i] == 0]
        fixed = [i for i in range(n) if pattern[i] != 0]
        if free:
            rhs = -(g[free] + H[np.ix_(free, fixed)] @ x[fixed])
            x[free] = np.linalg.solve(H[np.ix_(free, free)], rhs)
        if np.all(x >= lower - 1e-12) and np.all(x <= upper + 1e-12):
            value = 0.5 * x @ H @ x + g @ x
            if value < best_value:
                best_value, best_x = value, x
    return best_x


def _qp_terms(J, twist, damping=1e-4):
    Jw = J * WEIGHTS[:, None]
    return Jw.T @ Jw + damping * np.eye(J.shape[1]), -(Jw.T @ (twist * WEIGHTS))


# --------------------------------------------------------------------------- configuration
@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("damping", 0.0),
        ("length_scale", -1.0),
        ("velocity_scale", 1.5),
        ("acceleration_scale", 0.0),
        ("position_margin", -0.1),
        ("max_joint_step", 0.0),
        ("servo_gain", float("nan")),
        ("stall_steps", 0),
        ("solver", "cvxpy"),
    ],
)
def test_config_rejects_bad_values(field, value):
    with pytest.raises(ValueError, match=field):
        CartesianControllerConfig(**{field: value})


def test_margin_wider_than_a_joint_range_is_rejected(panda):
    with pytest.raises(ValueError, match="position_margin"):
        CartesianController(panda, CartesianControllerConfig(position_margin=2.0))


def test_step_validates_its_inputs(panda):
    controller = CartesianController.from_arm(panda)
    with pytest.raises(ValueError, match=r"shape \(6,\)"):
        controller.step(np.zeros(5), DT)
    with pytest.raises(ValueError, match="NaN"):
        controller.step([0, 0, np.nan, 0, 0, 0], DT)
    with pytest.raises(TypeError, match="twist"):
        controller.step("up", DT)
    for bad_dt in (0.0, -0.01, float("inf")):
        with pytest.raises(ValueError, match="dt"):
            controller.step(np.zeros(6), bad_dt)
    with pytest.raises(ValueError, match="frame"):
        controller.step(np.zeros(6), DT, frame="base")
    with pytest.raises(ValueError, match=r"q must have shape \(7,\)"):
        controller.step(np.zeros(6), DT, q=np.zeros(6))
    with pytest.raises(TypeError, match="config"):
        CartesianController(panda, config={"damping": 1e-3})


# --------------------------------------------------------------------------- kinematics
def test_jacobian_matches_arm_and_finite_differences(panda):
    controller = CartesianController(panda)
    q = np.array([0.3, -0.4, 0.2, -2.0, 0.5, 1.8, 0.1])
    J = controller.jacobian(q)
    np.testing.assert_allclose(J, panda.get_jacobian(q), atol=1e-12)
    eps = 1e-6
    T0 = panda.forward_kinematics(q)
    for k in range(7):
        dq = np.zeros(7)
        dq[k] = eps
        T1 = panda.forward_kinematics(q + dq)
        np.testing.assert_allclose((T1[:3, 3] - T0[:3, 3]) / eps, J[:3, k], atol=1e-5)
        omega = rotation_log(T1[:3, :3] @ T0[:3, :3].T) / eps
        np.testing.assert_allclose(omega, J[3:, k], atol=1e-5)
    np.testing.assert_allclose(controller.ee_pose(q), T0, atol=1e-12)


# --------------------------------------------------------------------------- the QP
@pytest.mark.parametrize("solver", ["boxqp", "osqp", "pgd"])
def test_box_qp_solvers_match_brute_force(solver):
    rng = np.random.default_rng(3)
    qp = make_box_qp_solver(solver, 7)
    for _ in range(4):
        J = rng.normal(size=(6, 7))
        H = J.T @ J + 1e-2 * np.eye(7)
        g = -J.T @ rng.normal(size=6) * 2.0
        lower, upper = -rng.uniform(0.1, 1.0, 7), rng.uniform(0.1, 1.0, 7)
        exact = _brute_force_box_qp(H, g, lower, upper)
        x, status = qp.solve(H, g, lower, upper)
        tol = 1e-9 if solver == "boxqp" else 1e-4
        np.testing.assert_allclose(x, exact, atol=tol)
        assert status in ("solved", "max_iter_reached")


def test_osqp_pattern_is_a_dense_upper_triangle():
    indptr, indices, rows, cols = upper_triangle_csc(4)
    assert indptr.tolist() == [0, 1, 3, 6, 10]
    assert indices.tolist() == [0, 0, 1, 0, 1, 2, 0, 1, 2, 3]
    assert np.all(rows <= cols)


def test_free_step_is_damped_least_squares(panda):
    controller = CartesianController(panda)
    twist = np.array([0.02, -0.01, 0.03, 0.05, 0.0, -0.1])
    result = controller.step(twist, DT)
    H, g = _qp_terms(panda.get_jacobian(PANDA_HOME), twist)
    np.testing.assert_allclose(result.qd, np.linalg.solve(H, -g), atol=1e-10)
    np.testing.assert_array_equal(result.q_next, PANDA_HOME + result.qd * DT)
    assert result.limiting_factor is None
    assert result.status == "solved"
    assert 0.99 < result.achieved_fraction <= 1.0
    np.testing.assert_allclose(result.twist_achieved + result.twist_error, twist, atol=1e-12)


def test_saturated_step_is_the_exact_constrained_optimum(panda):
    controller = CartesianController(panda)
    twist = np.array([1.5, 0.4, -0.8, 0.0, 2.0, 0.0])  # far beyond the joint speed limits
    result = controller.step(twist, DT)
    lower, upper = controller.velocity_bounds(DT)
    H, g = _qp_terms(panda.get_jacobian(PANDA_HOME), twist)
    np.testing.assert_allclose(result.qd, _brute_force_box_qp(H, g, lower, upper), atol=1e-9)
    assert result.limiting_factor == LIMIT_VELOCITY
    assert result.achieved_fraction < 0.9


def test_qp_keeps_direction_better_than_clamped_pseudoinverse(panda):
    controller = CartesianController(panda)
    J = panda.get_jacobian(PANDA_HOME)
    rng = np.random.default_rng(5)
    for _ in range(20):
        twist = rng.normal(size=6) * np.array([1.0, 1.0, 1.0, 3.0, 3.0, 3.0])
        result = controller.step(twist, DT)
        vmax = PANDA_LIMITS.velocity
        clamped = np.clip(np.linalg.pinv(J) @ twist, -vmax, vmax)
        w_twist = twist * WEIGHTS
        qp_err = np.linalg.norm((J @ result.qd) * WEIGHTS - w_twist)
        clamp_err = np.linalg.norm((J @ clamped) * WEIGHTS - w_twist)
        assert qp_err <= clamp_err + 1e-9


def test_hand_frame_twist_equals_rotated_world_twist(panda):
    controller = CartesianController(panda)
    R = panda.get_ee_pose()[:3, :3]
    twist_hand = np.array([0.0, 0.0, 0.05, 0.1, 0.0, 0.0])
    in_hand = controller.step(twist_hand, DT, frame="hand")
    in_world = controller.step(np.concatenate([R @ twist_hand[:3], R @ twist_hand[3:]]), DT)
    np.testing.assert_allclose(in_hand.qd, in_world.qd, atol=1e-12)
    np.testing.assert_allclose(in_hand.twist_achieved[:3], R.T @ in_world.twist_achieved[:3])


def test_zero_twist_gives_zero_motion_even_at_a_limit(panda):
    lower, _ = panda.get_joint_limits()
    q = PANDA_HOME.copy()
    q[1] = lower[1]
    result = CartesianController(panda).step(np.zeros(6), DT, q=q)
    np.testing.assert_array_equal(result.qd, np.zeros(7))
    assert result.achieved_fraction == 1.0
    assert result.limiting_factor is None


# --------------------------------------------------------------------------- limits
def _random_states(arm, rng, count):
    """Joint states spread over the range, exactly at limits and a hair inside them."""
    lower, upper = arm.get_joint_limits()
    q = rng.uniform(lower, upper, size=(count, arm.dof))
    kind = rng.integers(0, 3, size=count)
    for i in np.flatnonzero(kind > 0):
        joints = rng.random(arm.dof) < 0.5
        at_upper = rng.random(arm.dof) < 0.5
        gap = 0.0 if kind[i] == 1 else 10.0 ** rng.uniform(-12, -2, arm.dof)
        edge = np.where(at_upper, upper - gap, lower + gap)
        q[i, joints] = edge[joints]
    return q


def _check_random_steps(arm, controller, count, seed):
    rng = np.random.default_rng(seed)
    lower, upper = arm.get_joint_limits()
    vmax = arm.config.kinematic_limits.velocity * controller.config.velocity_scale
    states = _random_states(arm, rng, count)
    directions = rng.normal(size=(count, 6))
    speeds = 10.0 ** rng.uniform(-4, 1, count)
    dts = 10.0 ** rng.uniform(-4, -1, count)
    frames = rng.choice(["world", "hand"], count)
    violations = 0
    for q, d, s, dt, frame in zip(states, directions, speeds, dts, frames, strict=True):
        r = controller.step(d / np.linalg.norm(d) * s, float(dt), frame=str(frame), q=q)
        violations += int(np.any(np.abs(r.qd) > vmax))
        violations += int(np.any(r.q_next > upper) or np.any(r.q_next < lower))
        assert np.array_equal(r.q_next, q + r.qd * dt)
    return violations


def test_ten_thousand_random_steps_never_violate_limits(panda):
    controller = CartesianController(panda)
    assert _check_random_steps(panda, controller, 10_000, seed=7) == 0


@pytest.mark.parametrize("solver", ["osqp", "pgd"])
def test_other_solvers_never_violate_limits_either(panda, solver):
    config = CartesianControllerConfig(solver=solver, osqp=OsqpSettings(eps_abs=1e-3, eps_rel=1e-3))
    controller = CartesianController(panda, config)
    assert _check_random_steps(panda, controller, 1_000 if solver == "osqp" else 150, seed=11) == 0


def test_margin_and_step_cap_are_respected(ur5e):
    config = CartesianControllerConfig(position_margin=0.05, max_joint_step=0.004)
    controller = CartesianController(ur5e, config)
    lower, upper = ur5e.get_joint_limits()
    rng = np.random.default_rng(2)
    for _ in range(500):
        q = rng.uniform(lower + 0.05, upper - 0.05)
        dt = float(10.0 ** rng.uniform(-3, -1))
        r = controller.step(rng.normal(size=6), dt, q=q)
        assert np.all(r.q_next <= upper - 0.05) and np.all(r.q_next >= lower + 0.05)
        assert np.all(np.abs(r.q_next - q) <= 0.004 * (1 + 1e-12))


def test_brake_bound_lets_each_joint_stop_before_its_limit(panda):
    controller = CartesianController(panda)
    _, upper = panda.get_joint_limits()
    acc = PANDA_LIMITS.acceleration
    for gap in (1e-6, 1e-3, 0.02, 0.2):
        q = upper - gap
        room = upper - q
        _, ub = controller.velocity_bounds(DT, q=q)
        assert np.all(ub * DT + ub**2 / (2 * acc) <= room * (1 + 1e-12))


def test_joint_at_its_limit_is_reported_and_held(panda):
    controller = CartesianController(panda)
    _, upper = panda.get_joint_limits()
    q = PANDA_HOME.copy()
    q[3] = upper[3]  # elbow fully stretched to its limit
    J = controller.jacobian(q)
    twist = 0.05 * J[:, 3] / np.linalg.norm(J[:3, 3])  # the motion only the elbow could make
    result = controller.step(twist, DT, q=q)
    assert result.limiting_factor == LIMIT_JOINT
    assert result.q_next[3] <= upper[3]
    assert result.achieved_fraction < 1.0


def test_state_beyond_a_limit_never_moves_further_out(panda):
    _, upper = panda.get_joint_limits()
    q = PANDA_HOME.copy()
    q[0] = upper[0] + 0.01  # e.g. physics overshoot
    controller = CartesianController(panda)
    rng = np.random.default_rng(4)
    for _ in range(200):
        r = controller.step(rng.normal(size=6), DT, q=q)
        assert r.q_next[0] <= q[0]


# --------------------------------------------------------------------------- singularities
def test_elbow_singularity_keeps_velocities_bounded_and_reports_shortfall(ur5e):
    controller = CartesianController(ur5e)
    for elbow, max_fraction in ((0.02, 0.2), (0.0, 1e-6)):
        q = np.array([-1.5708, -1.0, elbow, -1.5708, -1.5708, 0.0])
        J = controller.jacobian(q)
        U, _, _ = np.linalg.svd(J * WEIGHTS[:, None])
        towards_singular = U[:, -1] / WEIGHTS
        twist = 0.05 * towards_singular / np.linalg.norm(towards_singular[:3])
        result = controller.step(twist, DT, q=q)
        assert np.all(np.isfinite(result.qd))
        assert np.all(np.abs(result.qd) <= np.pi)
        assert result.achieved_fraction < max_fraction
        # The undamped pseudoinverse asks for much more joint speed near the singularity.
        if elbow > 0:
            assert np.linalg.norm(np.linalg.pinv(J) @ twist) > 10 * np.linalg.norm(result.qd)


def test_stretched_panda_stays_bounded_and_reports_shortfall(panda):
    controller = CartesianController(panda)
    _, upper = panda.get_joint_limits()
    q = np.zeros(7)
    q[3] = upper[3]  # elbow as straight as the Panda allows, wrist aligned: arm points up
    J = controller.jacobian(q)
    U, S, _ = np.linalg.svd(J * WEIGHTS[:, None])
    assert S[-1] < 0.01
    twist = U[:, -1] / WEIGHTS
    twist *= 0.5 / np.linalg.norm(twist[3:])
    result = controller.step(twist, DT, q=q)
    assert np.all(np.abs(result.qd) <= PANDA_LIMITS.velocity)
    assert result.achieved_fraction < 0.5  # damping trades the unreachable part for bounded qd
    assert controller.step(twist, DT, q=PANDA_HOME).achieved_fraction > 0.95


# --------------------------------------------------------------------------- motions
def test_move_follows_a_straight_line_for_max_distance(panda):
    controller = CartesianController(panda)
    start = panda.get_ee_pose()
    result = controller.move(np.array([0, 0, -0.05, 0, 0, 0]), DT, max_distance=0.05)
    assert result.termination is CartesianTermination.DISTANCE_REACHED and result
    end = panda.get_ee_pose()
    np.testing.assert_allclose(end[:3, 3] - start[:3, 3], [0, 0, -0.05], atol=2e-4)
    assert pose_error(start, end)[1] < 2e-3
    assert result.distance == pytest.approx(0.05, abs=1e-6)
    assert result.steps == pytest.approx(0.05 / (0.05 * DT), abs=3)
    np.testing.assert_array_equal(panda.get_joint_positions(), result.q_final)


def test_move_in_hand_frame_rotates_about_the_tool_axis(panda):
    controller = CartesianController(panda)
    start = panda.get_ee_pose()
    result = controller.move(np.array([0, 0, 0, 0, 0, 0.5]), DT, frame="hand", max_distance=0.3)
    assert result.termination is CartesianTermination.DISTANCE_REACHED
    end = panda.get_ee_pose()
    expected = start[:3, :3] @ rotation_about([0, 0, 1], 0.3)
    assert np.degrees(pose_error(make_pose(expected, start[:3, 3]), end)[1]) < 0.5
    np.testing.assert_allclose(end[:3, 3], start[:3, 3], atol=1e-3)


def test_move_into_the_workspace_boundary_stops_without_progress(panda):
    controller = CartesianController(panda)
    result = controller.move(np.array([0.3, 0, 0, 0, 0, 0]), DT, max_distance=3.0)
    assert result.termination is CartesianTermination.NO_PROGRESS
    assert not result
    assert panda.within_limits(panda.get_joint_positions())
    assert 0.1 < result.distance < 3.0


def test_move_stops_when_stop_condition_fires(panda):
    controller = CartesianController(panda)
    z_start = panda.get_ee_pose()[2, 3]
    result = controller.move(
        np.array([0, 0, -0.1, 0, 0, 0]),
        DT,
        stop_condition=lambda: panda.get_ee_pose()[2, 3] < z_start - 0.03,
    )
    assert result.termination is CartesianTermination.STOP_CONDITION
    assert panda.get_ee_pose()[2, 3] == pytest.approx(z_start - 0.03, abs=0.1 * DT + 1e-6)


def test_move_until_contact_stops_on_a_real_contact(builtin_panda):
    env = Environment(_panda_spec(builtin_panda, with_table=True))
    arm = Arm(
        env,
        _panda_config(),
    )
    arm.set_joint_positions(PANDA_HOME)
    table = mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_GEOM, "table_top")

    def touching_table() -> bool:
        geoms = env.data.contact.geom[: env.data.ncon]
        return bool(np.any(geoms == table))

    assert not touching_table()
    controller = CartesianController(arm)
    result = controller.move_until_contact(
        np.array([0, 0, -0.05, 0, 0, 0]), DT, touching_table, max_distance=0.6
    )
    assert result.success and result.termination is CartesianTermination.STOP_CONDITION
    assert touching_table()
    missed = controller.move_until_contact(
        np.array([0, 0, 0.05, 0, 0, 0]), DT, touching_table, max_distance=0.02
    )
    # Already touching at the start: the contact check fires before any step.
    assert missed.steps == 0 and missed.success


def test_move_sends_every_command_through_the_executor(panda):
    controller = CartesianController(panda)
    sent = []
    result = controller.move(
        np.array([0.05, 0, 0, 0, 0, 0]),
        DT,
        max_distance=0.01,
        executor=lambda q, qd: sent.append((q.copy(), qd.copy())),
    )
    # One command per step, then a final command at rest where the motion ended.
    assert len(sent) == result.steps + 1 and result.steps > 0
    np.testing.assert_array_equal(sent[-1][0], result.q_final)
    np.testing.assert_array_equal(sent[-1][1], np.zeros(7))
    np.testing.assert_array_equal(panda.get_joint_positions(), PANDA_HOME)  # never teleported
    for (q_prev, _), (q_next, qd) in itertools.pairwise([(PANDA_HOME, None), *sent[:-1]]):
        np.testing.assert_array_equal(q_next, q_prev + qd * DT)
    kinematic = KinematicExecutor(
        panda.model, panda.data, panda.joint_qpos_indices, panda.joint_qvel_indices
    )
    result = controller.move(
        np.array([0.05, 0, 0, 0, 0, 0]), DT, max_distance=0.01, executor=kinematic
    )
    np.testing.assert_array_equal(panda.get_joint_positions(), result.q_final)
    with pytest.raises(TypeError, match="executor"):
        controller.move(np.array([0.05, 0, 0, 0, 0, 0]), DT, executor=42)


def test_move_validates_its_arguments(panda):
    controller = CartesianController(panda)
    with pytest.raises(ValueError, match="non-zero"):
        controller.move(np.zeros(6), DT, max_distance=0.1)
    with pytest.raises(ValueError, match="max_distance"):
        controller.move(np.array([0.1, 0, 0, 0, 0, 0]), DT, max_distance=-1.0)
    with pytest.raises(ValueError, match="max_duration"):
        controller.move(np.array([0.1, 0, 0, 0, 0, 0]), DT, max_duration=0.0)
    result = controller.move(np.array([0.05, 0, 0, 0, 0, 0]), DT, max_duration=0.1)
    assert result.termination is CartesianTermination.DURATION_EXCEEDED and result.success
    assert result.steps == 12  # whole 8 ms periods that fit in 0.1 s


def test_move_to_converges_on_random_reachable_targets(panda):
    controller = CartesianController(panda)
    lower, upper = panda.get_joint_limits()
    rng = np.random.default_rng(0)
    outcomes = []
    for _ in range(12):
        q_target = np.clip(PANDA_HOME + rng.uniform(-0.6, 0.6, 7), lower + 0.05, upper - 0.05)
        target = panda.forward_kinematics(q_target)
        panda.set_joint_positions(PANDA_HOME)
        result = controller.move_to(target, DT, speed=0.1, angular_speed=1.0, timeout=15.0)
        dp, dr = pose_error(panda.get_ee_pose(), target)
        outcomes.append(result.success and dp <= 1e-3 + 1e-9 and dr <= 1e-2 + 1e-9)
        assert panda.within_limits(panda.get_joint_positions())
    assert np.mean(outcomes) >= 0.9


def test_move_to_gives_up_on_an_unreachable_target(panda):
    controller = CartesianController(panda)
    target = panda.get_ee_pose()
    target[:3, 3] += [2.0, 0.0, 0.0]
    result = controller.move_to(target, DT, speed=0.5, timeout=5.0)
    assert not result
    assert result.termination in (
        CartesianTermination.NO_PROGRESS,
        CartesianTermination.DURATION_EXCEEDED,
    )
    assert result.position_error > 1.0
    assert panda.within_limits(panda.get_joint_positions())


def test_move_to_current_pose_takes_no_step(panda):
    result = CartesianController(panda).move_to(panda.get_ee_pose(), DT)
    assert result.termination is CartesianTermination.CONVERGED and result.steps == 0


# --------------------------------------------------------------------------- state and output
def test_reset_forgets_the_warm_start(panda):
    controller = CartesianController(panda)
    twist = np.array([0.5, 0.5, 0.0, 0.0, 0.0, 1.0])
    for _ in range(5):
        controller.step(twist, DT)
    assert controller.last_result is not None
    controller.reset()
    assert controller.last_result is None
    again = controller.step(twist, DT)
    fresh = CartesianController(panda).step(twist, DT)
    np.testing.assert_allclose(again.qd, fresh.qd, atol=1e-12)


@pytest.mark.parametrize("polishing", [False, True])
def test_osqp_solver_prints_nothing(panda, capfd, polishing):
    config = CartesianControllerConfig(solver="osqp", osqp=OsqpSettings(polishing=polishing))
    controller = CartesianController(panda, config)
    for scale in (0.01, 10.0):  # no bound active, then saturated
        for _ in range(20):
            controller.step(np.array([scale, 0, 0, 0, 0, 0]), DT)
    assert controller.solver_name == "osqp"
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_move_and_move_to_drive_a_physics_sim_context(builtin_panda):
    from mj_manipulator.execution.sim_context import SimContext
    from mj_manipulator.model.arm import add_subtree_gravcomp

    spec = _panda_spec(builtin_panda)
    add_subtree_gravcomp(spec, "link0")
    env = Environment(spec)
    mujoco.mj_resetDataKeyframe(env.model, env.data, env.model.key("home").id)
    mujoco.mj_forward(env.model, env.data)
    arm = Arm(env, _panda_config())
    controller = CartesianController(arm)
    with SimContext(env.model, env.data, {"panda": arm}, physics=True) as ctx:

        def through_physics(q, qd):
            ctx.step_cartesian("panda", q, qd)

        start = arm.get_ee_pose()
        down = np.array([0, 0, -0.05, 0, 0, 0])
        result = controller.move(down, ctx.control_dt, max_distance=0.05, executor=through_physics)
        assert result.termination is CartesianTermination.DISTANCE_REACHED
        ctx.advance(0.5)
        moved = arm.get_ee_pose()[:3, 3] - start[:3, 3]
        np.testing.assert_allclose(moved, [0, 0, -0.05], atol=1e-3)
        target = start.copy()
        target[:3, 3] += [0.05, 0.05, 0.0]
        result = controller.move_to(target, ctx.control_dt, executor=through_physics)
        assert result.success
        ctx.advance(0.5)
        dp, dr = pose_error(arm.get_ee_pose(), target)
        assert dp < 2e-3 and dr < 2e-2


def test_same_controller_code_runs_the_iiwa14(builtin_iiwa14):
    env = Environment(builtin_iiwa14.spec())
    mujoco.mj_resetDataKeyframe(env.model, env.data, env.model.key("home").id)
    mujoco.mj_forward(env.model, env.data)
    arm = Arm(
        env,
        ArmConfig(
            name="iiwa14",
            joint_names=PANDA_JOINTS,  # the iiwa 14 also names them joint1..joint7
            kinematic_limits=KinematicLimits(np.full(7, 1.5), np.full(7, 5.0)),
            ee_site="attachment_site",
        ),
    )
    controller = CartesianController.from_arm(arm)
    start = arm.get_ee_pose()
    result = controller.move(np.array([0, 0.05, 0, 0, 0, 0]), DT, max_distance=0.04)
    assert result.success
    np.testing.assert_allclose(arm.get_ee_pose()[:3, 3] - start[:3, 3], [0, 0.04, 0], atol=2e-4)


def test_seed_example_with_the_franka_factory_and_a_tcp_offset(builtin_panda):
    from mj_manipulator.arms.franka import add_franka_ee_site, create_franka_arm

    spec = builtin_panda.spec()
    add_franka_ee_site(spec)
    env = Environment(spec)
    tcp = make_pose(rotation_about([1, 0, 0], 0.3), [0.01, -0.02, 0.05])
    arm = create_franka_arm(env, with_ik=False, tcp_offset=tcp)
    arm.set_joint_positions(arm.config.home)
    controller = CartesianController.from_arm(arm)
    q = arm.get_joint_positions()
    np.testing.assert_allclose(controller.jacobian(q), arm.get_jacobian(q), atol=1e-12)
    np.testing.assert_allclose(controller.ee_pose(q), arm.get_ee_pose(), atol=1e-12)
    result = controller.step(twist=np.array([0.05, 0, 0, 0, 0, 0]), dt=0.008)
    assert result.achieved_fraction > 0.99
    assert result.limiting_factor is None
    start = arm.get_ee_pose()
    moved = controller.move(np.array([0, 0, -0.05, 0, 0, 0]), dt=0.008, max_distance=0.05)
    assert moved.success
    np.testing.assert_allclose(arm.get_ee_pose()[:3, 3] - start[:3, 3], [0, 0, -0.05], atol=2e-4)


def test_steps_within_counts_whole_periods_and_logs_under_the_package():
    from mj_manipulator.control.cartesian import motions, step, steps_within

    assert steps_within(0.3, 0.1) == 3  # 0.3 / 0.1 is 2.9999999999999996 in floating point
    assert steps_within(0.0149, 0.01) == 1
    assert steps_within(1e-6, 0.01) == 1  # at least one step
    # Scripts listen on "mj_manipulator.control.cartesian"; the split modules log below it.
    for module in (step, motions):
        assert module.logger.name.startswith("mj_manipulator.control.cartesian.")

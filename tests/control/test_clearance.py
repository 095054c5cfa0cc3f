"""Clearance constraints of the Cartesian QP on the bundled Franka: sliding, held objects,
self-collision, the distance-rate rows, exact limits, the box-QP fallback and corners."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from mj_manipulator.collision.proximity import ProximityQuery
from mj_manipulator.control.cartesian import (
    LIMIT_COLLISION,
    CartesianController,
    CartesianControllerConfig,
    CartesianTermination,
    CollisionAvoidance,
)
from mj_manipulator.control.cartesian.clearance import ClearanceRows, resolve_avoidance
from mj_manipulator.core.transforms import make_pose

SCENE = {"objects": {"can": 1}, "fixtures": {"yellow_tote": [[0.0, 0.45, 0.0]]}}
DT = 0.008
TOP_DOWN = np.diag([1.0, -1.0, -1.0])
#: The fingertips are this far below the bundled Franka's EE site (m).
FINGERTIPS = 0.0463
D_SAFE = CollisionAvoidance().d_safe
#: A Franka configuration where link5 presses ~4 mm into the hand (a self-collision).
Q_SELF = np.array([2.407, 0.6, 1.118, -2.58, -2.759, 0.23, 2.691])


@pytest.fixture(scope="module")
def franka(panda_dir):
    from mj_manipulator.demos.franka_setup import build_franka_robot

    return build_franka_robot(SCENE, seed=0)


@pytest.fixture
def robot(franka):
    franka.home_now()
    _place_can(franka, None)
    return franka


def _place_can(robot, arm_q):
    """The can parked out of reach (``arm_q`` None) or held in the hand at ``arm_q``."""
    gm, model, data = robot.grasp_manager, robot.env.model, robot.env.data
    if gm.is_attached("can_0"):
        gm.detach_object("can_0")
    if "can_0" in gm.grasped_objects:
        gm.mark_released("can_0")
    adr = model.jnt_qposadr[model.body("can_0").jntadr[0]]
    arm = robot.arms["franka"]
    if arm_q is None:
        data.qpos[adr : adr + 7] = [2.0, 2.0, 0.1, 1, 0, 0, 0]
    else:
        arm.set_joint_positions(arm_q)
        T = arm.forward_kinematics(arm_q)
        data.qpos[adr : adr + 3] = T[:3, 3] + T[:3, 2] * (FINGERTIPS + 0.0615 - 0.025)
        data.qpos[adr + 3 : adr + 7] = [1, 0, 0, 0]
    mujoco.mj_forward(model, data)
    if arm_q is not None:
        gm.mark_grasped("can_0", "franka")
        gm.attach_object("can_0", "hand")


def _ik(arm, position, R=TOP_DOWN):
    q = arm.inverse_kinematics(make_pose(R, position), arm.config.home)[0]
    arm.set_joint_positions(q)
    return q


def _closest(query, q, margin=0.05):
    pairs = query.near_pairs(q, margin)
    return float(pairs.distance.min()) if len(pairs) else margin


def _worktop_top(robot):
    return float(robot.get_worktop_pose().pose[2, 3])


# ---------------------------------------------------------------------------- behaviour
def test_hand_pushed_into_the_worktop_stops_above_it_and_slides(robot):
    arm = robot.arms["franka"]
    checker = robot.collision_checker("franka")
    probe = ProximityQuery(checker, skin=0.0)
    top = _worktop_top(robot)
    q = _ik(arm, [0.45, -0.2, top + FINGERTIPS + 0.03])
    controller = CartesianController(arm, checker=checker)
    twist = np.array([0.0, 0.05, -0.1, 0.0, 0.0, 0.0])
    closest, tangential = [], []
    for _ in range(250):
        result = controller.step(twist, DT, q=q, collision_avoidance=True)
        before = arm.forward_kinematics(q)[:3, 3]
        q = result.q_next
        closest.append(_closest(probe, q))
        if result.limiting_factor == LIMIT_COLLISION:
            moved = (arm.forward_kinematics(q)[:3, 3] - before) / DT
            tangential.append(moved[1] / twist[1])
    assert min(closest) >= D_SAFE - 2e-4  # never closer than d_safe (to linearisation error)
    assert closest[-1] == pytest.approx(D_SAFE, abs=5e-4)
    assert len(tangential) > 150 and np.mean(tangential) > 0.95  # it slides along
    # sliding: only the tangential part is achieved, |v_t|² / |v|² = 0.2 of the twist
    assert result.limiting_factor == LIMIT_COLLISION
    assert result.achieved_fraction == pytest.approx(0.2, abs=0.02)
    assert checker.is_valid(q)
    # The same command without the constraints drives the fingers into the worktop.
    q = _ik(arm, [0.45, -0.2, top + FINGERTIPS + 0.03])
    plain = CartesianController(arm)
    for _ in range(250):
        q = plain.step(twist, DT, q=q).q_next
    assert not checker.is_valid(q)


def test_held_can_pushed_into_the_tote_wall_does_not_penetrate(robot):
    arm = robot.arms["franka"]
    tote = robot.env.data.xpos[robot.env.model.body("yellow_tote_0").id]
    q = _ik(arm, [tote[0], tote[1] - 0.05, 0.46])  # the can, not the hand, meets the wall
    _place_can(robot, q)
    checker = robot.collision_checker("franka")
    assert checker.held_objects == ["can_0"]
    probe = ProximityQuery(checker, skin=0.0)
    can = robot.env.model.geom("can_0/body").id
    controller = CartesianController(arm, checker=checker)
    twist = np.array([0.03, -0.1, 0.0, 0.0, 0.0, 0.2])  # into the near wall, turning
    can_gaps = []
    for _ in range(200):
        result = controller.step(twist, DT, q=q, collision_avoidance=True)
        q = result.q_next
        pairs = probe.near_pairs(q, 0.05)
        can_gaps.extend(pairs.distance[pairs.geom1 == can].tolist())
        assert checker.is_valid(q)
    assert can_gaps and min(can_gaps) >= D_SAFE - 2e-4
    assert min(can_gaps) < D_SAFE + 1e-3  # the can is what met the wall
    assert result.limiting_factor == LIMIT_COLLISION
    held = CollisionAvoidance(d_safe=0.01)
    for _ in range(100):  # a larger d_safe pushes the can back out, slowly
        result = controller.step(twist, DT, q=q, collision_avoidance=held)
        q = result.q_next
    pairs = probe.near_pairs(q, 0.05)
    assert pairs.distance[pairs.geom1 == can].min() > D_SAFE + 2e-3


def test_self_collision_is_avoided(robot):
    arm = robot.arms["franka"]
    checker = robot.collision_checker("franka")
    probe = ProximityQuery(checker, skin=0.0)
    home = arm.config.home
    q_start = home + (Q_SELF - home) * 0.9  # 1.7 cm from folding the hand into link5
    assert checker.is_valid(q_start)
    runs = {}
    for avoid in (False, True):
        controller = CartesianController(arm, checker=checker)
        q, closest = q_start.copy(), []
        for _ in range(150):  # a joint-space push toward the fold (teleop pose input)
            result = controller.step_joints(
                (Q_SELF - q_start) * 2.0, DT, q=q, collision_avoidance=avoid
            )
            q = result.q_next
            closest.append(_closest(probe, q))
        runs[avoid] = (min(closest), result.limiting_factor, checker.is_valid(q))
    assert runs[False][0] < -0.01 and not runs[False][2]  # link5 ends up inside the hand
    assert runs[True][0] >= D_SAFE - 2e-4 and runs[True][2]
    assert runs[True][1] == LIMIT_COLLISION


def test_move_and_move_to_stop_in_front_of_the_worktop(robot):
    arm = robot.arms["franka"]
    checker = robot.collision_checker("franka")
    probe = ProximityQuery(checker, skin=0.0)
    top = _worktop_top(robot)
    start = _ik(arm, [0.4, 0.0, top + FINGERTIPS + 0.05])
    controller = CartesianController(arm, checker=checker)
    down = np.array([0.0, 0.0, -0.05, 0.0, 0.0, 0.0])
    moved = controller.move(down, DT, max_distance=0.2, collision_avoidance=True)
    assert moved.termination is CartesianTermination.NO_PROGRESS and not moved
    assert moved.last_step is not None and moved.last_step.limiting_factor == LIMIT_COLLISION
    assert moved.distance == pytest.approx(0.05 - D_SAFE, abs=1e-3)
    assert _closest(probe, arm.get_joint_positions()) >= D_SAFE - 2e-4
    arm.set_joint_positions(start)
    target = arm.forward_kinematics(start)
    target[2, 3] = top  # the EE site on the surface: the fingertips would be inside
    reached = controller.move_to(target, DT, speed=0.1, collision_avoidance=True)
    assert reached.termination is CartesianTermination.NO_PROGRESS
    assert _closest(probe, arm.get_joint_positions()) >= D_SAFE - 2e-4
    config = CartesianControllerConfig(collision_avoidance=CollisionAvoidance())
    defaulted = CartesianController(arm, config, checker=checker)  # on by default here
    arm.set_joint_positions(start)
    assert (
        defaulted.move(down, DT, max_distance=0.2).termination is CartesianTermination.NO_PROGRESS
    )
    arm.set_joint_positions(start)
    off = defaulted.move(down, DT, max_distance=0.2, collision_avoidance=False)
    assert off.termination is CartesianTermination.DISTANCE_REACHED


# ---------------------------------------------------------------------------- the math
def test_distance_rate_rows_match_finite_differences(robot):
    """Each row nᵀ(J2 - J1) is the derivative of the pair's mj_geomDistance along q."""
    arm = robot.arms["franka"]
    model = robot.env.model
    tolerance = model.opt.ccd_tolerance
    model.opt.ccd_tolerance = 1e-12  # exact convex distances, so differences are clean
    try:
        top = _worktop_top(robot)
        q = _ik(arm, [0.45, 0.0, top + FINGERTIPS + 0.01], TOP_DOWN @ _tilt(0.3))
        _place_can(robot, q)
        q = q + np.array([0.0, 0.0, 0.0, 0.0, 0.3, 0.0, 0.0])  # a turned wrist
        checker = robot.collision_checker("franka")
        controller = CartesianController(arm, checker=checker)
        controller.jacobian(q)  # kinematics (and mj_comPos) of the controller's data at q
        rows = ClearanceRows(checker, controller._data, controller._dof_idx, 7)
        config = CollisionAvoidance(margin=0.08, max_pairs=20)
        pairs = rows.near(q, config)
        C, b, s_max = rows.rows(pairs, DT, config)
        kinds = {checker.geom_group(int(g)) for g in pairs.geom1}
        assert {"arm", "gripper", "held"} <= kinds  # self, hand and held-can pairs
        h = 1e-6
        checked = 0
        for k in range(len(pairs)):
            a, bb = int(pairs.geom1[k]), int(pairs.geom2[k])
            fd = np.zeros(7)
            for j in range(7):
                step = np.zeros(7)
                step[j] = h
                up = mujoco.mj_geomDistance(model, checker.forward(q + step), a, bb, 1.0, None)
                dn = mujoco.mj_geomDistance(model, checker.forward(q - step), a, bb, 1.0, None)
                fd[j] = (up - dn) / (2 * h)
            np.testing.assert_allclose(C[k], fd, rtol=1e-3, atol=1e-4)
            checked += 1
        assert checked >= 5
        expected = np.minimum(config.gain * (config.d_safe - pairs.distance) / DT, 0.01)
        np.testing.assert_allclose(b, expected)
        np.testing.assert_array_equal(s_max, np.maximum(b, 0.0))
    finally:
        model.opt.ccd_tolerance = tolerance


def _tilt(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def test_joint_limits_stay_exact_with_clearance_rows(robot):
    arm = robot.arms["franka"]
    checker = robot.collision_checker("franka")
    controller = CartesianController(arm, checker=checker)
    lo, hi = arm.get_joint_limits()
    rng = np.random.default_rng(7)
    top = _worktop_top(robot)
    base = _ik(arm, [0.45, 0.0, top + FINGERTIPS + 0.01])
    solved = 0
    for i in range(600):
        q = np.clip(base + rng.normal(0.0, 0.4, 7), lo, hi)
        if i % 3 == 0:  # some joints exactly on (or a hair inside) a limit
            j = rng.integers(7)
            q[j] = (lo if rng.random() < 0.5 else hi)[j] - rng.choice([0.0, 1e-12, 1e-6])
            q = np.clip(q, lo, hi)
        twist = rng.normal(0.0, 0.3, 6)
        dt = float(rng.choice([0.001, 0.008, 0.05]))
        result = controller.step(twist, dt, q=q, collision_avoidance=True)
        lower, upper = controller.velocity_bounds(dt, q)
        assert np.all(result.qd >= lower) and np.all(result.qd <= upper)
        assert np.all(result.q_next >= np.minimum(lo, q)) and np.all(
            result.q_next <= np.maximum(hi, q)
        )
        solved += controller._clearance is not None and controller._clearance.solved
    assert solved > 50  # OSQP answered many of them


def test_nothing_near_gives_the_plain_box_qp_step_bit_for_bit(robot):
    arm = robot.arms["franka"]
    checker = robot.collision_checker("franka")
    rng = np.random.default_rng(3)
    tiny = CollisionAvoidance(margin=0.002, d_safe=0.001)  # no pair that close at home
    for avoidance in (tiny, CollisionAvoidance()):  # default: pairs near, rows not binding
        avoid, plain = CartesianController(arm, checker=checker), CartesianController(arm)
        q = arm.config.home.copy()
        for _ in range(50):
            twist = np.concatenate([rng.normal(0, 0.02, 3), rng.normal(0, 0.1, 3)])
            a = avoid.step(twist, DT, q=q, collision_avoidance=avoidance)
            b = plain.step(twist, DT, q=q)
            np.testing.assert_array_equal(a.qd, b.qd)
            np.testing.assert_array_equal(a.q_next, b.q_next)
            assert a.limiting_factor == b.limiting_factor
            q = a.q_next
        near = avoid._clearance.last_pairs if avoid._clearance else None
        assert (len(near) == 0) == (avoidance is tiny)


def test_inside_d_safe_the_step_backs_out_and_never_closes_in(robot):
    arm = robot.arms["franka"]
    checker = robot.collision_checker("franka")
    probe = ProximityQuery(checker, skin=0.0)
    top = _worktop_top(robot)
    q = _ik(arm, [0.45, -0.1, top + FINGERTIPS + 0.002])  # 2 mm: inside d_safe
    gap = _closest(probe, q)
    assert 0.0 < gap < D_SAFE
    controller = CartesianController(arm, checker=checker)
    for twist in ([0, 0, -0.1, 0, 0, 0], [0, 0, 0, 0.5, 0, 0]):  # press down; roll
        result = controller.step(np.array(twist, float), DT, q=q, collision_avoidance=True)
        assert result.limiting_factor == LIMIT_COLLISION
        after = _closest(probe, result.q_next)
        assert after > gap  # backs out (at escape_speed)
        assert after - gap <= CollisionAvoidance().escape_speed * DT + 1e-5
    # a squeeze: the same pair asked to back out while its joints may not move at all
    frozen = CartesianController(
        arm, CartesianControllerConfig(max_joint_step=1e-9), checker=checker
    )
    result = frozen.step(np.array([0, 0, -0.1, 0, 0, 0.0]), DT, q=q, collision_avoidance=True)
    assert np.abs(result.qd * DT).max() <= 1e-9
    assert _closest(probe, result.q_next) >= gap - 1e-9


# ---------------------------------------------------------------------------- options
def test_collision_avoidance_options_are_checked(robot):
    default = CollisionAvoidance()
    assert resolve_avoidance(None, None) is None and resolve_avoidance(False, default) is None
    assert resolve_avoidance(True, None) == default and resolve_avoidance(True, default) is default
    custom = CollisionAvoidance(margin=0.1)
    assert resolve_avoidance(custom, default) is custom
    with pytest.raises(TypeError, match="collision_avoidance"):
        resolve_avoidance("yes", None)  # type: ignore[arg-type]
    for bad in (
        {"margin": 0.0},
        {"d_safe": 0.05},  # not below the margin
        {"gain": 0.0},
        {"gain": 1.5},
        {"escape_speed": -1.0},
        {"max_pairs": 0},
        {"slack_penalty": 0.0},
    ):
        with pytest.raises(ValueError):
            CollisionAvoidance(**bad)
    with pytest.raises(TypeError):
        CollisionAvoidance(max_pairs=2.5)  # type: ignore[arg-type]
    with pytest.raises(dataclasses.FrozenInstanceError):
        default.margin = 1.0  # type: ignore[misc]
    with pytest.raises(TypeError, match="CollisionAvoidance"):
        CartesianControllerConfig(collision_avoidance=True)  # type: ignore[arg-type]
    arm = robot.arms["franka"]
    with pytest.raises(TypeError, match="checker"):
        CartesianController(arm, checker=object())  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="collision_avoidance"):
        CartesianController(arm).step(np.zeros(6), DT, collision_avoidance=1)  # type: ignore[arg-type]

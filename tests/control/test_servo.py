"""Servo primitives through SimContext: pose servo, force-guarded moves, safe retreats."""

import itertools

import mujoco
import numpy as np
import pytest

from mj_manipulator.collision.checker import CollisionChecker
from mj_manipulator.control.servo import (
    CollisionGate,
    ForceThresholds,
    OutcomeKind,
    SpeedProfile,
    SpeedRamp,
    WrenchUnavailableError,
    ft_guarded_move,
    safe_retract,
    servo_to_pose,
)
from mj_manipulator.core.config import ArmConfig, KinematicLimits
from mj_manipulator.core.transforms import make_pose, pose_error, rotation_about, rotation_log
from mj_manipulator.execution.ownership import OwnerLevel
from mj_manipulator.execution.sim_context import SimContext
from mj_manipulator.model.arm import Arm, add_subtree_gravcomp
from mj_manipulator.world.environment import Environment

SCENE = {"objects": {"can": 1}}
TABLE_TOP = 0.22  # top face of the F/T scene's table (m)


@pytest.fixture(scope="module")
def franka():
    from mj_manipulator.demos.franka_setup import build_franka_robot

    return build_franka_robot(SCENE, seed=0, model="builtin")


@pytest.fixture
def robot(franka):
    franka.reset(SCENE, seed=0)
    return franka


def _record_poses(ctx, arm) -> list:
    poses = [arm.get_ee_pose()]
    ctx.add_tick_hook(lambda c: poses.append(arm.get_ee_pose()))
    return poses


def _peak_speeds(poses, dt) -> tuple[float, float]:
    P = np.asarray(poses)
    v = np.linalg.norm(np.diff(P[:, :3, 3], axis=0), axis=1) / dt
    w = [
        np.linalg.norm(rotation_log(b[:3, :3] @ a[:3, :3].T)) / dt for a, b in itertools.pairwise(P)
    ]
    return float(v.max()), float(max(w))


def _offset_target(arm, shift, angle):
    T = arm.get_ee_pose()
    return make_pose(rotation_about([0, 0, 1], angle) @ T[:3, :3], T[:3, 3] + shift)


# ---------------------------------------------------------------------------- servo_to_pose
@pytest.mark.parametrize("physics", [False, True])
def test_servo_converges_and_holds_both_speed_caps(robot, physics):
    arm = robot.arms["franka"]
    speed = SpeedProfile(linear=0.08, angular=0.4)
    with robot.session(physics=physics) as ctx:
        target = _offset_target(arm, [0.06, 0.08, -0.05], 0.4)
        poses = _record_poses(ctx, arm)
        outcome = servo_to_pose(arm, ctx, target, speed=speed)
        assert outcome.kind is OutcomeKind.SUCCESS and outcome
        assert outcome.position_error <= 0.0025 and outcome.rotation_error <= 0.025
        ctx.advance(0.3)
        dp, dr = pose_error(arm.get_ee_pose(), target)
        assert dp < 0.005 and dr < 0.05
        v_peak, w_peak = _peak_speeds(poses, ctx.control_dt)
    slack = 1.05 if physics else 1.0 + 1e-6
    assert v_peak <= speed.linear * slack and w_peak <= speed.angular * slack
    assert v_peak > 0.9 * speed.linear  # the cap is what limited the motion
    # The path is close to the straight line (distance = measured path length).
    assert outcome.distance < 1.05 * np.linalg.norm([0.06, 0.08, -0.05])


def test_servo_angular_cap_binds_a_rotation_dominant_move(robot):
    arm = robot.arms["franka"]
    speed = SpeedProfile(linear=0.1, angular=0.25)
    with robot.session(physics=False) as ctx:
        target = _offset_target(arm, [0.0, 0.01, 0.0], 0.6)
        poses = _record_poses(ctx, arm)
        outcome = servo_to_pose(arm, ctx, target, speed=speed, tolerance_rot=0.01)
        v_peak, w_peak = _peak_speeds(poses, ctx.control_dt)
    assert outcome.success
    assert w_peak <= 0.25 * (1 + 1e-6) and w_peak > 0.9 * 0.25
    assert outcome.duration >= 0.59 / 0.25  # could not be faster than the angular cap allows
    assert v_peak < 0.02  # position and rotation share one uniform scale


def test_servo_reports_unreachable_without_moving(robot):
    arm = robot.arms["franka"]
    with robot.session(physics=False) as ctx:
        q0 = arm.get_joint_positions()
        far = _offset_target(arm, [1.5, 0.0, 0.0], 0.0)
        outcome = servo_to_pose(arm, ctx, far)
        assert outcome.kind is OutcomeKind.UNREACHABLE and not outcome
        assert outcome.steps == 0
        np.testing.assert_array_equal(arm.get_joint_positions(), q0)


def test_servo_never_enters_a_collision_with_a_checker(robot):
    arm = robot.arms["franka"]
    checker = CollisionChecker.for_arm(arm, robot.grasp_manager)
    with robot.session(physics=False) as ctx:
        below = _offset_target(arm, [0.0, 0.0, -0.50], 0.0)  # under the worktop surface
        outcome = servo_to_pose(
            arm,
            ctx,
            below,
            speed=SpeedProfile(linear=0.2),
            checker=checker,
            collision_avoidance=False,  # the gate alone
        )
        assert outcome.kind is OutcomeKind.COLLISION
        assert checker.is_valid(arm.get_joint_positions())
        assert outcome.position_error > 0.05


def test_servo_timeout_estop_and_ownership(robot):
    arm = robot.arms["franka"]
    with robot.session(physics=False) as ctx:
        target = _offset_target(arm, [0.0, 0.1, 0.0], 0.0)
        short = servo_to_pose(arm, ctx, target, timeout=0.2)
        assert short.kind is OutcomeKind.TIMEOUT and short.steps == 25
        assert 0.0 < short.distance < 0.1
        token = object()
        assert ctx.ownership.acquire("franka", OwnerLevel.TELEOP, token)
        owned = servo_to_pose(arm, ctx, target)
        assert owned.kind is OutcomeKind.SAFETY_ABORT and "TELEOP" in owned.message
        ctx.ownership.release("franka", token)
        ctx.estop("test")
        stopped = servo_to_pose(arm, ctx, target)
        assert stopped.kind is OutcomeKind.ESTOP and stopped.steps == 0
        ctx.clear_estop()
        assert servo_to_pose(arm, ctx, target).success
        assert ctx.ownership.owner("franka") is None  # released after the motion


def test_servo_is_preempted_by_a_higher_owner(robot):
    arm = robot.arms["franka"]
    with robot.session(physics=False) as ctx:
        token = object()

        def take_over_after_ten_ticks(c, n=[0]):  # noqa: B006 - a tick counter
            n[0] += 1
            if n[0] == 10:
                c.ownership.acquire("franka", OwnerLevel.TELEOP, token)

        ctx.add_tick_hook(take_over_after_ten_ticks)
        outcome = servo_to_pose(arm, ctx, _offset_target(arm, [0.0, 0.1, 0.0], 0.0))
        assert outcome.kind is OutcomeKind.SAFETY_ABORT and outcome.steps == 10
        assert ctx.ownership.owner("franka").token is token


# ---------------------------------------------------------------------------- force guard
def _panda_with_ft(panda):
    """Panda with a wrist force/torque sensor on the hand and a small table below it."""
    spec = panda.spec()
    add_subtree_gravcomp(spec, "link0")
    hand = spec.body("hand")
    hand.add_site(name="grasp_site", pos=[0, 0, 0.1034])
    hand.add_site(name="ft_site")
    for name, kind in (("ft_force", "FORCE"), ("ft_torque", "TORQUE")):
        spec.add_sensor(
            name=name,
            type=getattr(mujoco.mjtSensor, f"mjSENS_{kind}"),
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            objname="ft_site",
        )
    table = spec.worldbody.add_body(name="table", pos=[0.55, 0, TABLE_TOP - 0.02])
    table.add_geom(name="table_top", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.15, 0.15, 0.02])
    env = Environment(spec)
    mujoco.mj_resetDataKeyframe(env.model, env.data, env.model.key("home").id)
    mujoco.mj_forward(env.model, env.data)
    config = ArmConfig(
        name="panda",
        joint_names=[f"joint{i}" for i in range(1, 8)],
        kinematic_limits=KinematicLimits(np.full(7, 1.0), np.full(7, 4.0)),
        ee_site="grasp_site",
        ft_force_sensor="ft_force",
        ft_torque_sensor="ft_torque",
    )
    return env, Arm(env, config)


def _touches_table(env) -> bool:
    table = env.model.geom("table_top").id
    return any(table in (c.geom1, c.geom2) for c in env.data.contact[: env.data.ncon])


def test_guarded_approach_stops_on_contact_with_the_table(builtin_panda):
    env, arm = _panda_with_ft(builtin_panda)
    with SimContext(env.model, env.data, {"panda": arm}, physics=True) as ctx:
        ctx.advance(0.1)
        z0 = arm.get_ee_pose()[2, 3]
        w0 = arm.get_ft_wrench()  # the hand's weight, tared away by the primitive
        down = np.array([0, 0, -0.05, 0, 0, 0])
        outcome = ft_guarded_move(
            arm, ctx, down, max_distance=0.5, thresholds=ForceThresholds(force=5.0)
        )
        assert outcome.kind is OutcomeKind.CONTACT and outcome.success
        assert np.linalg.norm(outcome.wrench[:3]) > 5.0
        assert "force" in outcome.message
        assert _touches_table(env)
        # It stopped at the table, well before max_distance, and kept the line.
        assert outcome.distance == pytest.approx(z0 - arm.get_ee_pose()[2, 3], abs=1e-9)
        assert 0.2 < outcome.distance < 0.35
        assert np.linalg.norm(arm.get_ee_pose()[:2, 3] - [0.5545, 0.0]) < 2e-3
        # After the stop the arm holds its measured pose instead of pressing on.
        ctx.advance(0.3)
        resting = np.linalg.norm((arm.get_ft_wrench() - w0)[:3])
        assert resting < 0.5 * np.linalg.norm(outcome.wrench[:3])


def test_guarded_transit_and_missing_contact(builtin_panda):
    env, arm = _panda_with_ft(builtin_panda)
    with SimContext(env.model, env.data, {"panda": arm}, physics=True) as ctx:
        up = np.array([0, 0, 0.05, 0, 0, 0])
        transit = ft_guarded_move(arm, ctx, up, max_distance=0.05, expect_contact=False)
        assert transit.kind is OutcomeKind.SUCCESS
        assert transit.distance == pytest.approx(0.05, abs=1e-3)
        missing = ft_guarded_move(arm, ctx, -up, max_distance=0.03)
        assert missing.kind is OutcomeKind.NO_CONTACT and not missing.success
        assert missing.distance >= 0.9 * 0.03  # physics reaches >= 90 % of the command


def test_guarded_move_needs_a_wrench_source(builtin_panda, robot):
    env, arm = _panda_with_ft(builtin_panda)
    kinematic = SimContext(env.model, env.data, {"panda": arm}, physics=False)
    with kinematic as ctx, pytest.raises(WrenchUnavailableError, match=r"source.*kinematic mode"):
        ft_guarded_move(arm, ctx, [0, 0, -0.05, 0, 0, 0], max_distance=0.1)
    franka = robot.arms["franka"]  # no F/T sensor at all
    with robot.session(physics=True) as ctx, pytest.raises(WrenchUnavailableError, match="F/T"):
        ft_guarded_move(franka, ctx, [0, 0, -0.05, 0, 0, 0], max_distance=0.1)


def test_guarded_move_with_a_supplied_wrench_in_kinematic_mode(robot):
    arm = robot.arms["franka"]
    surface = arm.get_ee_pose()[2, 3] - 0.04

    def virtual_spring() -> np.ndarray:  # 500 N/m below a virtual surface
        depth = max(0.0, surface - arm.get_ee_pose()[2, 3])
        return np.array([0.0, 0.0, 500.0 * depth, 0.0, 0.0, 0.0])

    with robot.session(physics=False) as ctx:
        outcome = ft_guarded_move(
            arm,
            ctx,
            [0, 0, -0.05, 0, 0, 0],
            max_distance=0.2,
            thresholds=ForceThresholds(force=2.0, samples=2),
            wrench_fn=virtual_spring,
        )
    assert outcome.kind is OutcomeKind.CONTACT
    # 2 N at 500 N/m is 4 mm past the surface; debouncing adds at most two steps of motion.
    assert 0.044 <= outcome.distance <= 0.0445 + 2 * 0.05 * 0.008


# ---------------------------------------------------------------------------- safe_retract
def test_retract_keeps_what_it_got_when_a_collision_blocks(robot):
    arm = robot.arms["franka"]
    checker = CollisionChecker.for_arm(arm, robot.grasp_manager)
    with robot.session(physics=False) as ctx:
        down = np.array([0, 0, -0.1, 0, 0, 0])
        blocked = safe_retract(
            arm, ctx, down, 0.6, checker=checker, speed=SpeedProfile(0.2), collision_avoidance=False
        )
        assert blocked.kind is OutcomeKind.COLLISION and not blocked.success
        assert 0.3 < blocked.distance < 0.6 and "of 0.6000 m" in blocked.message
        q_stop = arm.get_joint_positions()
        assert checker.is_valid(q_stop)
        # From there, retreating upward succeeds for the full distance.
        up = safe_retract(arm, ctx, -down, 0.1, checker=checker, speed=SpeedProfile(0.2))
        assert up.kind is OutcomeKind.SUCCESS and up.distance == pytest.approx(0.1, abs=1e-4)
        assert up.position_error < 1e-3


def test_retract_backs_out_of_a_collision_it_starts_in(robot):
    arm = robot.arms["franka"]
    checker = CollisionChecker.for_arm(arm, robot.grasp_manager)
    with robot.session(physics=False) as ctx:
        down = np.array([0, 0, -0.1, 0, 0, 0])
        safe_retract(
            arm, ctx, down, 0.6, checker=checker, speed=SpeedProfile(0.2), collision_avoidance=False
        )
        # Push 5 mm into the worktop without a checker, then retreat with one.
        safe_retract(arm, ctx, down, 0.005, collision_avoidance=False)
        assert not checker.is_valid(arm.get_joint_positions())
        up = safe_retract(arm, ctx, -down, 0.05, checker=checker)
        assert up.kind is OutcomeKind.SUCCESS
        assert checker.is_valid(arm.get_joint_positions())


def test_retract_stops_at_the_workspace_boundary(robot):
    arm = robot.arms["franka"]
    with robot.session(physics=False) as ctx:
        out = safe_retract(arm, ctx, [0.2, 0, 0, 0, 0, 0], 2.0, speed=SpeedProfile(0.2))
    assert out.kind is OutcomeKind.NO_PROGRESS and not out.success
    assert 0.1 < out.distance < 1.0
    assert "cannot continue" in out.message


# ---------------------------------------------------------------------------- building blocks
def test_force_thresholds_check_magnitudes_axes_and_debounce():
    t = ForceThresholds(force=10.0, torque=1.0, force_axes=(None, None, 4.0))
    assert t.violation([3, 3, 3, 0, 0, 0]) is None
    assert "force" in t.violation([8, 8, 0, 0, 0, 0])
    assert "torque" in t.violation([0, 0, 0, 0.8, 0.8, 0])
    assert "fz" in t.violation([0, 0, -4.5, 0, 0, 0])
    with pytest.raises(ValueError, match="at least one limit"):
        ForceThresholds(force=None)
    with pytest.raises(ValueError, match="force_axes"):
        ForceThresholds(force_axes=(1.0, 2.0))
    with pytest.raises(ValueError, match="samples"):
        ForceThresholds(samples=0)


def test_speed_ramp_reaches_the_cap_with_bounded_acceleration_and_jerk():
    dt, cap, accel, jerk = 0.008, 0.1, 0.5, 5.0
    ramp = SpeedRamp(accel, jerk)
    speeds = []
    for _ in range(200):
        v = ramp.limit(cap, dt)
        ramp.update(v, dt)
        speeds.append(v)
    v = np.array([0.0, *speeds])
    a = np.diff(v) / dt
    assert v.max() <= cap and v[-1] == cap
    assert a.max() <= accel + 1e-9 and a.min() >= 0.0
    # Discrete time: the last step before the cap may drop the acceleration by 2 jerk dt.
    assert np.abs(np.diff(a)).max() / dt <= 2 * jerk * (1 + 1e-6)
    assert a[-1] == 0.0  # arrives at the cap with zero acceleration


def test_collision_gate_admits_free_and_escaping_steps_only(robot):
    arm = robot.arms["franka"]
    checker = CollisionChecker.for_arm(arm, robot.grasp_manager)
    gate = CollisionGate(checker)
    q_free = arm.get_joint_positions()
    assert gate.reset(q_free) and gate.admits(q_free)
    down = [0, 0, -0.1, 0, 0, 0]
    with robot.session(physics=False) as ctx:
        kw = {"collision_avoidance": False}
        safe_retract(arm, ctx, down, 0.6, checker=checker, speed=SpeedProfile(0.2), **kw)
        q_touch = arm.get_joint_positions()
        safe_retract(arm, ctx, down, 0.004, **kw)
        q_in = arm.get_joint_positions()
        safe_retract(arm, ctx, down, 0.004, **kw)
        q_deeper = arm.get_joint_positions()
    assert not gate.admits(q_in)  # free -> colliding is refused
    assert not gate.reset(q_in)
    assert gate.penetration(q_deeper) > gate.penetration(q_in) > 0
    assert not gate.admits(q_deeper)  # digging in is refused
    assert gate.admits(q_in + 0.5 * (q_touch - q_in))  # backing out is admitted
    assert gate.admits(q_touch)
    with pytest.raises(TypeError, match="is_valid"):
        CollisionGate(object())


def test_primitives_reject_bad_arguments(robot):
    arm = robot.arms["franka"]
    with robot.session(physics=False) as ctx:
        with pytest.raises(ValueError, match="target_pose"):
            servo_to_pose(arm, ctx, np.eye(3))
        with pytest.raises(ValueError, match="tolerance_pos"):
            servo_to_pose(arm, ctx, arm.get_ee_pose(), tolerance_pos=0.0)
        with pytest.raises(TypeError, match="speed"):
            servo_to_pose(arm, ctx, arm.get_ee_pose(), speed=0.1)
        with pytest.raises(ValueError, match="twist"):
            safe_retract(arm, ctx, [0, 0, 1], 0.1)
        with pytest.raises(ValueError, match="max_distance"):
            safe_retract(arm, ctx, [0, 0, 0.1, 0, 0, 0], -0.1)
        with pytest.raises(ValueError, match="non-zero linear part"):
            safe_retract(arm, ctx, [0, 0, 0, 0, 0, 1.0], 0.1)
        with pytest.raises(ValueError, match="frame"):
            safe_retract(arm, ctx, [0, 0, 0.1, 0, 0, 0], 0.1, frame="tool")
    with pytest.raises(ValueError, match="linear"):
        SpeedProfile(linear=0.0)
    with pytest.raises(TypeError, match="angular"):
        SpeedProfile(angular="fast")


def test_guarded_approach_on_hardware_reads_the_driver_wrench(builtin_panda):
    from mj_manipulator.execution.hardware import HardwareContext, LoopbackDriver

    env, arm = _panda_with_ft(builtin_panda)
    driver = LoopbackDriver(
        env.model,
        {"panda": arm},
        world_data=env.data,
        wrench_sensors={"panda": ("ft_force", "ft_torque")},
    )
    with HardwareContext(env.model, env.data, {"panda": arm}, driver) as ctx:
        outcome = ft_guarded_move(arm, ctx, [0, 0, -0.08, 0, 0, 0], max_distance=0.5)
        assert outcome.kind is OutcomeKind.CONTACT
        assert 0.2 < outcome.distance < 0.35
    table = driver.model.geom("table_top").id
    touching = [c for c in driver.data.contact[: driver.data.ncon] if table in (c.geom1, c.geom2)]
    assert touching  # the loopback robot, not only the mirror, is on the table

"""TeleopController on the bundled Franka: inputs, caps, safety modes, threads, recordings."""

import itertools
import json
import threading

import numpy as np
import pytest

from mj_manipulator.collision.checker import ContactKind
from mj_manipulator.collision.grasp_manager import GraspManager
from mj_manipulator.control.cartesian import CartesianController
from mj_manipulator.control.teleop import (
    RECORDING_FORMAT,
    SafetyMode,
    TeleopConfig,
    TeleopController,
    TeleopFrame,
    TeleopState,
    load_recording,
    save_recording,
)
from mj_manipulator.core.transforms import make_pose, pose_error, rotation_about, rotation_log
from mj_manipulator.execution.hardware import HardwareContext, LoopbackDriver
from mj_manipulator.execution.ownership import OwnerLevel
from mj_manipulator.execution.sim_context import ExecutionStatus, SimContext
from mj_manipulator.skills import primitives

SCENE = {"objects": {"can": 1}}
CAP_LIN, CAP_ANG = 0.10, 1.0  # TeleopConfig defaults


@pytest.fixture(scope="module")
def franka():
    from mj_manipulator.demos.franka_setup import build_franka_robot

    return build_franka_robot(SCENE, seed=0, model="builtin")


@pytest.fixture
def robot(franka):
    franka.reset(SCENE, seed=0)
    return franka


def _drive(teleop, arm, twist, steps, frame="world"):
    """Renew ``twist`` before every step; return the EE poses before and after each step."""
    poses = [arm.get_ee_pose()]
    states = []
    for _ in range(steps):
        teleop.set_target_twist(twist, frame=frame)
        states.append(teleop.step())
        poses.append(arm.get_ee_pose())
    return np.asarray(poses), states


def _speeds(poses, dt):
    v = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1) / dt
    w = np.array(
        [
            np.linalg.norm(rotation_log(b[:3, :3] @ a[:3, :3].T)) / dt
            for a, b in itertools.pairwise(poses)
        ]
    )
    return v, w


# ---------------------------------------------------------------------------- twist input
def test_twist_is_followed_along_its_direction_at_the_linear_cap(robot):
    arm = robot.arms["franka"]
    with robot.session(physics=False) as ctx:
        teleop = TeleopController(arm, ctx)
        teleop.activate()
        poses, states = _drive(teleop, arm, [0.4, 0.3, 0.0, 0, 0, 0], 100)
    v, w = _speeds(poses, ctx.control_dt)
    assert set(states) == {TeleopState.TRACKING}
    assert v.max() <= CAP_LIN * (1 + 1e-6)
    assert v[-30:].min() > 0.96 * CAP_LIN  # the ramp is over; cruising at the cap (3 % margin)
    moved = poses[-1][:3, 3] - poses[0][:3, 3]
    np.testing.assert_allclose(moved / np.linalg.norm(moved), [0.8, 0.6, 0.0], atol=2e-3)
    assert w.max() < 0.01  # orientation held


def test_angular_cap_and_hand_frame_twists(robot):
    arm = robot.arms["franka"]
    with robot.session(physics=False) as ctx:
        teleop = TeleopController(arm, ctx)
        teleop.activate()
        poses, _ = _drive(teleop, arm, [0, 0, 0, 0, 0, 3.0], 80)
        v, w = _speeds(poses, ctx.control_dt)
        assert w.max() <= CAP_ANG * (1 + 1e-6) and w[-20:].min() > 0.95 * CAP_ANG
        assert v.max() < 0.005
        # The hand's z axis points down: +z in the hand frame is -z in the world.
        start = arm.get_ee_pose()
        _drive(teleop, arm, [0, 0, 0.05, 0, 0, 0], 40, frame="hand")
        moved = arm.get_ee_pose()[:3, 3] - start[:3, 3]
        assert moved[2] < -0.01 and np.linalg.norm(moved[:2]) < 0.1 * abs(moved[2])


def test_twist_times_out_without_renewal(robot):
    arm = robot.arms["franka"]
    with robot.session(physics=False) as ctx:
        teleop = TeleopController(arm, ctx)
        teleop.activate()
        teleop.set_target_twist([0.05, 0, 0, 0, 0, 0])
        poses, states = [arm.get_ee_pose()], []
        for _ in range(50):
            states.append(teleop.step())
            poses.append(arm.get_ee_pose())
    v, _ = _speeds(np.asarray(poses), ctx.control_dt)
    moving = np.flatnonzero(v > 1e-9)
    # 0.2 s at 125 Hz is 25 periods; the twist was stamped one period before the first step.
    assert moving.max() in (23, 24, 25)
    assert np.all(v[moving.max() + 1 :] == 0.0)
    assert states[-1] is TeleopState.IDLE and states[10] is TeleopState.TRACKING


def test_physics_speed_caps_within_5_percent_and_90_percent_of_the_displacement(robot):
    arm = robot.arms["franka"]
    sequence = (
        [[0.3, 0.1, 0, 0, 0, 0]] * 90
        + [[0, 0, 0, 0, 0, 3.0]] * 90
        + [[0, -0.05, -0.05, 0, 0, 0]] * 90
        + [[0, 0, 0, 0, 0, 0]] * 40
    )
    with robot.session(physics=True) as ctx:
        teleop = TeleopController(arm, ctx)
        teleop.activate()
        poses = [arm.get_ee_pose()]
        commanded = [arm.forward_kinematics(teleop.q_command)]
        for twist in sequence:
            teleop.set_target_twist(twist)
            teleop.step()
            poses.append(arm.get_ee_pose())
            commanded.append(arm.forward_kinematics(teleop.q_command))
        ctx.advance(0.2)
        final = arm.get_ee_pose()
    v, w = _speeds(np.asarray(poses), ctx.control_dt)
    assert v.max() <= 1.05 * CAP_LIN and w.max() <= 1.05 * CAP_ANG
    assert v.max() > 0.95 * CAP_LIN and w.max() > 0.95 * CAP_ANG
    # The last linear segment: measured displacement vs the commanded one.
    start = np.asarray(commanded)[180][:3, 3]
    cmd = np.asarray(commanded)[-1][:3, 3] - start
    got = final[:3, 3] - np.asarray(poses)[180][:3, 3]
    assert np.linalg.norm(cmd) > 0.05
    assert got @ cmd / (cmd @ cmd) >= 0.9


# ---------------------------------------------------------------------------- pose input
def test_pose_target_is_reached_on_the_nearest_branch(robot):
    arm = robot.arms["franka"]
    with robot.session(physics=False) as ctx:
        teleop = TeleopController(arm, ctx)
        teleop.activate()
        q0 = arm.get_joint_positions()
        T0 = arm.get_ee_pose()
        target = make_pose(
            rotation_about([0, 0, 1], 0.5) @ T0[:3, :3], T0[:3, 3] + [-0.1, 0.1, 0.05]
        )
        teleop.set_target_pose(target)
        poses, states, qs = [T0], [], [q0]
        for _ in range(400):
            states.append(teleop.step())
            poses.append(arm.get_ee_pose())
            qs.append(arm.get_joint_positions())
    dp, dr = pose_error(poses[-1], target)
    assert dp < 1e-5 and dr < 1e-4
    assert set(states) == {TeleopState.TRACKING}
    v, w = _speeds(np.asarray(poses), ctx.control_dt)
    assert v.max() <= CAP_LIN * (1 + 1e-6) and w.max() <= CAP_ANG * (1 + 1e-6)
    # Same branch: a short joint-space move, every step within the joint velocity limits.
    vmax = arm.config.kinematic_limits.velocity
    assert np.all(np.abs(np.diff(qs, axis=0)) <= vmax * ctx.control_dt * (1 + 1e-9))
    assert np.abs(qs[-1] - q0).max() < 0.6


def test_unreachable_pose_holds_the_arm(robot):
    arm = robot.arms["franka"]
    with robot.session(physics=False) as ctx:
        teleop = TeleopController(arm, ctx)
        teleop.activate()
        q0 = arm.get_joint_positions()
        far = make_pose(arm.get_ee_pose()[:3, :3], [2.0, 0.0, 0.5])
        teleop.set_target_pose(far)
        assert teleop.step() is TeleopState.UNREACHABLE
        assert teleop.step() is TeleopState.UNREACHABLE
        np.testing.assert_allclose(arm.get_joint_positions(), q0)
        teleop.set_target_twist([0, 0, 0.05, 0, 0, 0])  # a new input takes over
        assert teleop.step() is TeleopState.TRACKING


# ---------------------------------------------------------------------------- safety modes
@pytest.mark.parametrize("physics", [False, True])
def test_reject_stops_a_held_can_above_the_worktop_and_allow_flags_it(robot, physics):
    arm = robot.arms["franka"]
    worktop = robot.get_worktop_pose().pose[2, 3]
    with robot.session(physics=physics) as ctx:
        assert primitives.pickup(robot, "can").success
        can = robot.holding()
        can_id = robot.env.model.body(can).id
        bottom = lambda: robot.env.data.xpos[can_id][2]  # noqa: E731 - can origin is its base
        assert bottom() > worktop + 0.08
        config = TeleopConfig(safety_mode=SafetyMode.REJECT, collision_avoidance=None)
        teleop = TeleopController(arm, ctx, config=config)  # the gate alone, no clearance rows
        teleop.activate()
        _, states = _drive(teleop, arm, [0, 0, -0.1, 0, 0, 0], 220)
        assert states[-1] is TeleopState.TRACKING_COLLISION
        assert states[:100] == [TeleopState.TRACKING] * 100
        # Stopped with the can resting on the worktop: within the held-object tolerance.
        assert worktop - 0.0025 < bottom() < worktop + 0.003
        q_stop = arm.get_joint_positions()
        _drive(teleop, arm, [0, 0, -0.1, 0, 0, 0], 10)
        assert np.abs(arm.get_joint_positions() - q_stop).max() < 2e-3
        # It is the held can, not the hand, that would collide a few mm further down.
        down = CartesianController(arm).step(np.array([0, 0, -0.5, 0, 0, 0]), 0.008, q=q_stop)
        contacts = teleop.checker.get_contacts(down.q_next, include_allowed=False)
        assert contacts and {c.kind for c in contacts} == {ContactKind.HELD_ENVIRONMENT}
        assert robot.holding() == can
        if physics:
            return
        teleop.safety_mode = SafetyMode.ALLOW
        _, states = _drive(teleop, arm, [0, 0, -0.1, 0, 0, 0], 60)
        assert set(states) == {TeleopState.TRACKING_COLLISION}
        assert bottom() < worktop - 0.015  # ALLOW moved on, into the worktop


def test_reject_lets_an_arm_back_out_of_a_collision(robot):
    arm = robot.arms["franka"]
    with robot.session(physics=False) as ctx:
        teleop = TeleopController(arm, ctx, config=TeleopConfig(collision_avoidance=None))
        teleop.activate()
        _drive(teleop, arm, [0, 0, -0.1, 0, 0, 0], 600)  # ALLOW, no rows: fingers into the worktop
        assert teleop.state is TeleopState.TRACKING_COLLISION
        teleop.safety_mode = SafetyMode.REJECT
        z = arm.get_ee_pose()[2, 3]
        _, deeper = _drive(teleop, arm, [0, 0, -0.1, 0, 0, 0], 10)
        assert arm.get_ee_pose()[2, 3] >= z - 1e-8  # no digging in
        _, states = _drive(teleop, arm, [0, 0, 0.1, 0, 0, 0], 80)
        assert arm.get_ee_pose()[2, 3] > z + 0.02
        assert states[-1] is TeleopState.TRACKING
        assert set(deeper) == {TeleopState.TRACKING_COLLISION}


# ---------------------------------------------------------------------------- ownership
def test_activate_preempts_a_trajectory_and_blocks_servo_motions(robot):
    from mj_manipulator.control.servo import OutcomeKind, servo_to_pose

    arm = robot.arms["franka"]
    with robot.session(physics=False) as ctx:

        def forever():
            while True:
                yield

        handle = ctx.submit(forever(), ["franka"], level=OwnerLevel.TRAJECTORY)
        teleop = TeleopController(arm, ctx)
        teleop.activate()
        assert ctx.ownership.owner("franka").token is teleop
        teleop.set_target_twist([0, 0.05, 0, 0, 0, 0])
        teleop.step()
        assert handle.done and handle.wait(0).status is ExecutionStatus.PREEMPTED
        refused = servo_to_pose(arm, ctx, arm.get_ee_pose())
        assert refused.kind is OutcomeKind.SAFETY_ABORT
        teleop.deactivate()
        assert ctx.ownership.owner("franka") is None and not teleop.is_active
        assert teleop.step() is TeleopState.IDLE


def test_estop_ends_teleop_until_reactivated(robot):
    arm = robot.arms["franka"]
    with robot.session(physics=False) as ctx:
        teleop = TeleopController(arm, ctx)
        teleop.activate()
        teleop.set_target_twist([0, 0.05, 0, 0, 0, 0])
        assert teleop.step() is TeleopState.TRACKING
        ctx.estop("operator")
        t = ctx.time
        assert teleop.step() is TeleopState.IDLE and not teleop.is_active
        assert ctx.time == t  # nothing was commanded
        with pytest.raises(RuntimeError, match="E-stop"):
            teleop.activate()
        ctx.clear_estop()
        teleop.activate()
        teleop.set_target_twist([0, 0.05, 0, 0, 0, 0])
        assert teleop.step() is TeleopState.TRACKING


# ---------------------------------------------------------------------------- gripper
def test_gripper_toggle_grasps_and_releases_through_the_context(make_franka_can_scene):
    env, arm = make_franka_can_scene()
    gm = GraspManager(env.model, env.data)
    with SimContext(env.model, env.data, {"franka": arm}, physics=False, grasp_manager=gm) as ctx:
        teleop = TeleopController(arm, ctx)
        teleop.activate()
        teleop.toggle_gripper()
        teleop.step()
        assert teleop.last_grasped == "can" and gm.is_grasped("can")
        assert arm.gripper.get_position() > 0.1
        assert ctx.ownership.owner("franka").token is teleop  # teleop resumed after the grasp
        z = env.data.xpos[env.model.body("can").id][2]
        _drive(teleop, arm, [0, 0, 0.05, 0, 0, 0], 60)
        assert env.data.xpos[env.model.body("can").id][2] > z + 0.01
        teleop.toggle_gripper()
        teleop.step()
        assert not gm.is_grasped("can") and arm.gripper.get_position() < 0.05
        with pytest.raises(TypeError, match="closed"):
            teleop.set_gripper(1)


def test_hardware_context_teleop_lifts_a_can_on_the_loopback_robot(make_franka_can_scene):
    env, arm = make_franka_can_scene()
    gm = GraspManager(env.model, env.data)
    driver = LoopbackDriver(env.model, {"franka": arm}, world_data=env.data)
    can = env.model.body("can").id
    with HardwareContext(env.model, env.data, {"franka": arm}, driver, grasp_manager=gm) as ctx:
        teleop = TeleopController(arm, ctx)
        teleop.activate()
        teleop.set_gripper(True)
        teleop.step()
        assert teleop.last_grasped == "can"
        z0 = float(driver.data.xpos[can][2])
        start = arm.forward_kinematics(driver.read_joint_state("franka")[0])
        _drive(teleop, arm, [0, 0, 0.05, 0, 0, 0], 125)  # 1 s
        teleop.clear_target()
        for _ in range(25):
            teleop.step()
        measured, _ = driver.read_joint_state("franka")
        np.testing.assert_allclose(arm.get_joint_positions(), measured)  # the mirror follows
        lifted = arm.forward_kinematics(measured)[2, 3] - start[2, 3]
        commanded = arm.forward_kinematics(teleop.q_command)[2, 3] - start[2, 3]
    assert commanded > 0.04 and lifted >= 0.9 * commanded
    assert float(driver.data.xpos[can][2]) - z0 >= 0.9 * lifted  # the real can came along


# ---------------------------------------------------------------------------- threads
def test_concurrent_inputs_from_device_threads(robot):
    arm = robot.arms["franka"]
    with robot.session(physics=False) as ctx:
        teleop = TeleopController(arm, ctx)
        teleop.activate()
        home = arm.get_ee_pose()
        stop = threading.Event()
        errors = []

        def joystick(seed):
            rng = np.random.default_rng(seed)
            while not stop.is_set():
                try:
                    teleop.set_target_twist(rng.uniform(-0.2, 0.2, 6), frame="world")
                    stop.wait(0.0002)
                except Exception as exc:  # pragma: no cover - reported below
                    errors.append(exc)

        def gizmo():
            rng = np.random.default_rng(7)
            while not stop.is_set():
                try:
                    offset = rng.uniform(-0.05, 0.05, 3)
                    teleop.set_target_pose(make_pose(home[:3, :3], home[:3, 3] + offset))
                    teleop.safety_mode = (
                        SafetyMode.REJECT if rng.random() < 0.5 else SafetyMode.ALLOW
                    )
                except Exception as exc:  # pragma: no cover - reported below
                    errors.append(exc)

        threads = [threading.Thread(target=joystick, args=(s,)) for s in (1, 2)]
        threads.append(threading.Thread(target=gizmo))
        for t in threads:
            t.start()
        poses, states = [arm.get_ee_pose()], []
        try:
            for _ in range(250):
                states.append(teleop.step())
                poses.append(arm.get_ee_pose())
        finally:
            stop.set()
            for t in threads:
                t.join()
        assert not errors
        assert all(isinstance(s, TeleopState) for s in states)
        assert TeleopState.TRACKING in states
        v, w = _speeds(np.asarray(poses), ctx.control_dt)
        assert v.max() <= CAP_LIN * (1 + 1e-6) and w.max() <= CAP_ANG * (1 + 1e-6)
        # Once the devices are quiet, the last twist (if it won) times out and the arm rests.
        teleop.clear_target()
        for _ in range(3):
            assert teleop.step() is TeleopState.IDLE


def test_step_with_a_background_loop_integrates_the_elapsed_time(robot):
    arm = robot.arms["franka"]
    with robot.session(physics=False) as ctx:
        teleop = TeleopController(arm, ctx)
        teleop.activate()
        ctx.start_background(realtime=True)
        try:
            t0, p0 = ctx.time, arm.get_ee_pose()[:3, 3]
            for _ in range(40):
                teleop.set_target_twist([0, 0.05, 0, 0, 0, 0])
                teleop.step()
                threading.Event().wait(0.02)  # a 50 Hz device loop, slower than the sim
            elapsed = ctx.time - t0
            moved = arm.get_ee_pose()[:3, 3] - p0
        finally:
            ctx.stop_background()
    assert moved[1] > 0.5 * 0.05 * elapsed  # kept up with sim time despite the slow loop
    assert moved[1] <= 0.05 * elapsed * 1.05 + 0.05 * 0.1


# ---------------------------------------------------------------------------- recording
def test_recording_round_trips_through_an_npz_numpy_can_read(robot, tmp_path):
    arm = robot.arms["franka"]
    with robot.session(physics=False) as ctx:
        teleop = TeleopController(arm, ctx)
        teleop.activate()
        teleop.start_recording()
        assert teleop.is_recording
        _drive(teleop, arm, [0, 0.05, 0, 0, 0, 0.2], 10)
        _drive(teleop, arm, [0, 0.05, 0, 0, 0, 0.2], 10, frame="hand")
        target = make_pose(arm.get_ee_pose()[:3, :3], arm.get_ee_pose()[:3, 3] + [0, 0, 0.03])
        teleop.set_target_pose(target)
        for _ in range(20):
            teleop.step()
        teleop.clear_target()
        teleop.step()
        frames = teleop.stop_recording()
        assert not teleop.is_recording and len(frames) == 41
        path = save_recording(frames, tmp_path / "session", metadata=teleop.recording_metadata())
    assert path.name == "session.npz"
    # ML tools need nothing but numpy: documented arrays, no pickles.
    with np.load(path, allow_pickle=False) as npz:
        assert npz["t"].shape == (41,) and npz["q"].shape == (41, 7)
        assert npz["ee_pose"].shape == (41, 4, 4) and npz["target_pose"].shape == (41, 4, 4)
        assert npz["target_twist"].shape == (41, 6) and npz["gripper"].shape == (41,)
        assert npz["state"].dtype.kind == "i" and npz["q_command"].shape == (41, 7)
        meta = json.loads(str(npz["metadata"]))
        assert (
            np.isnan(npz["target_pose"][:20]).all()
            and not np.isnan(npz["target_pose"][20:40]).any()
        )
        assert np.isnan(npz["target_twist"][20:]).all()
        assert list(npz["twist_in_hand"][8:12]) == [False, False, True, True]
        np.testing.assert_allclose(npz["target_pose"][25], target)
        assert list(npz["state"][:3]) == [int(TeleopState.TRACKING)] * 3
        assert int(npz["state"][-1]) == int(TeleopState.IDLE)
        assert np.all(np.diff(npz["t"]) > 0)
    assert meta["format"] == RECORDING_FORMAT and meta["arm"] == "franka"
    assert meta["state_codes"]["2"] == "TRACKING_COLLISION" and meta["dof"] == 7
    loaded = load_recording(path)
    assert len(loaded) == 41 and loaded.metadata["joint_names"][0] == "joint1"
    for a, b in zip(frames, loaded, strict=True):
        assert a.time == b.time and a.state is b.state
        np.testing.assert_array_equal(a.q, b.q)
        np.testing.assert_array_equal(a.q_command, b.q_command)
        np.testing.assert_array_equal(a.ee_pose, b.ee_pose)
        assert (a.target_pose is None) == (b.target_pose is None)
        assert (a.target_twist is None) == (b.target_twist is None)
        assert a.twist_frame == b.twist_frame
    # The frame's action is the next frame's command source: q_command leads q by one step.
    np.testing.assert_allclose(frames[5].q_command, frames[6].q)


def test_recording_files_are_checked(tmp_path):
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(ValueError, match="not a teleop recording"):
        load_recording(tmp_path / "other.npz")
    with pytest.raises(TypeError, match=r"frames\[0\]"):
        save_recording([{"t": 0.0}], tmp_path / "bad.npz")
    empty = load_recording(save_recording([], tmp_path / "empty.npz"))
    assert len(empty) == 0 and empty.metadata["frames"] == 0
    frame = TeleopFrame(
        0.0, np.zeros(2), np.zeros(2), np.eye(4), np.nan, None, None, TeleopState.IDLE
    )
    with pytest.raises(TypeError, match="JSON"):
        save_recording([frame], tmp_path / "meta.npz", metadata={"bad": object()})


def test_inputs_are_validated(robot):
    arm = robot.arms["franka"]
    with robot.session(physics=False) as ctx:
        teleop = TeleopController(arm, ctx)
        with pytest.raises(ValueError, match="pose"):
            teleop.set_target_pose(np.eye(3))
        with pytest.raises(ValueError, match="twist"):
            teleop.set_target_twist([0, 0, 1])
        with pytest.raises(TypeError, match="twist"):
            teleop.set_target_twist("fast")
        with pytest.raises(ValueError, match="frame"):
            teleop.set_target_twist(np.zeros(6), frame="tool")
        with pytest.raises(TypeError, match="safety_mode"):
            teleop.safety_mode = "reject"
        with pytest.raises(TypeError, match="config"):
            TeleopController(arm, ctx, config={"linear_speed": 0.1})
    with pytest.raises(ValueError, match="linear_speed"):
        TeleopConfig(linear_speed=0.0)
    with pytest.raises(ValueError, match="twist_timeout"):
        TeleopConfig(twist_timeout=-1.0)


def test_public_names_keep_their_import_paths():
    import mj_manipulator.control.teleop as control_teleop
    import mj_manipulator.teleop as facade

    for name in facade.__all__:
        assert getattr(facade, name) is getattr(control_teleop, name)
    assert control_teleop.RECORDING_FORMAT == RECORDING_FORMAT


def test_drift_reference_pulls_back_and_reanchors():
    from mj_manipulator.control.teleop.shaping import DriftReference

    ref = DriftReference()
    T = make_pose(np.eye(3), [0.4, 0.0, 0.3])
    np.testing.assert_array_equal(ref.correction(T), np.zeros(6))  # first call anchors
    ref.advance(np.array([0.1, 0, 0, 0, 0, 0]), 0.01)  # reference 1 mm ahead along x
    pull = ref.correction(T)
    np.testing.assert_allclose(pull, [5.0 * 0.001, 0, 0, 0, 0, 0], atol=1e-12)
    far = make_pose(np.eye(3), [0.5, 0.0, 0.3])
    np.testing.assert_array_equal(ref.correction(far), np.zeros(6))  # too far: re-anchored
    np.testing.assert_array_equal(ref.pose, far)

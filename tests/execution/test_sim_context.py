"""SimContext: trajectories in physics and kinematic mode, holding, tasks, E-stop, threads."""

import threading
import time
from types import SimpleNamespace

import mujoco
import numpy as np
import pytest

from mj_manipulator.arms import (
    add_franka_ee_site,
    add_franka_finger_exclude,
    create_franka_arm,
    create_ur5e_arm,
)
from mj_manipulator.execution.ownership import OwnerLevel
from mj_manipulator.execution.sim_context import ExecutionStatus, SimContext
from mj_manipulator.planning.result import PlanningResult, PlanStatus
from mj_manipulator.trajectory.trajectory import Trajectory
from mj_manipulator.world.environment import Environment


def _line(q0, q1, n=150, dt=0.008, entity="franka"):
    s = np.linspace(0.0, 1.0, n)[:, None]
    positions = q0 + s * (q1 - q0)
    velocities = np.gradient(positions, dt, axis=0)
    return Trajectory(
        timestamps=np.arange(n) * dt,
        positions=positions,
        velocities=velocities,
        accelerations=np.gradient(velocities, dt, axis=0),
        entity=entity,
    )


def test_physics_execution_tracks_the_trajectory(franka_can_scene):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    q1 = q0 + np.array([0.3, -0.2, 0.2, 0.3, -0.2, 0.2, 0.3])
    with SimContext(env.model, env.data, {"franka": arm}, physics=True) as ctx:
        result = ctx.execute(_line(q0, q1))
        assert result.success
        assert result.ticks == 150
        ctx.advance(0.3)
        assert np.abs(arm.get_joint_positions() - q1).max() < 2e-3
        assert ctx.time == pytest.approx((150 + round(0.3 / 0.008)) * 0.008)


def test_kinematic_execution_is_exact(franka_can_scene):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    q1 = q0 + 0.2
    traj = _line(q0, q1, n=40)
    seen = []
    with SimContext(env.model, env.data, {"franka": arm}, physics=False) as ctx:
        ctx.add_tick_hook(lambda c: seen.append(arm.get_joint_positions()))
        assert ctx.execute(traj).success
    np.testing.assert_allclose(np.array(seen), traj.positions, atol=1e-15)


def test_hold_keeps_the_gripper_closed_and_the_arm_still(franka_can_scene):
    env, arm = franka_can_scene
    with SimContext(env.model, env.data, {"franka": arm}, physics=True) as ctx:
        assert ctx.arm("franka").grasp("can") == "can"
        closed = arm.gripper.commanded_fraction()
        q = arm.get_joint_positions()
        ctx.hold()
        ctx.advance(1.0)
        assert arm.gripper.commanded_fraction() == pytest.approx(closed)
        assert arm.gripper.is_holding("can")
        assert np.abs(arm.get_joint_positions() - q).max() < 1e-3


def test_idle_arm_does_not_sag_over_time(franka_can_scene):
    env, arm = franka_can_scene
    q = arm.get_joint_positions()
    with SimContext(env.model, env.data, {"franka": arm}, physics=True) as ctx:
        ctx.advance(2.0)
    assert np.abs(arm.get_joint_positions() - q).max() < 1e-3


def test_estop_from_another_thread_aborts_promptly(franka_can_scene):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    traj = _line(q0, q0 + 0.5, n=2000)
    with SimContext(env.model, env.data, {"franka": arm}, physics=False, realtime=True) as ctx:
        timer = threading.Timer(0.2, ctx.estop, kwargs={"reason": "operator"})
        timer.start()
        start = time.perf_counter()
        result = ctx.execute(traj)
        elapsed = time.perf_counter() - start
        assert result.status is ExecutionStatus.ESTOPPED
        assert "operator" in result.message
        assert elapsed < 2.0  # the trajectory alone would take 16 s of wall time
        refused = ctx.execute(_line(q0, q0 + 0.1, n=20))
        assert refused.status is ExecutionStatus.REFUSED
        ctx.clear_estop()
        ctx.config.realtime = False
        assert ctx.execute(_line(arm.get_joint_positions(), q0, n=100)).success


def test_higher_owner_preempts_a_trajectory(franka_can_scene):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    with SimContext(env.model, env.data, {"franka": arm}, physics=False) as ctx:
        traj_handle = ctx.submit(
            (ctx.set_target("franka", q0 + 0.001 * k) for k in range(1000)), ["franka"]
        )
        for _ in range(5):
            ctx.tick()

        def teleop():
            for _ in range(3):
                yield

        teleop_handle = ctx.submit(teleop(), ["franka"], level=OwnerLevel.TELEOP)
        ctx.run(teleop_handle)
        assert traj_handle.done
        assert traj_handle.wait(0).status is ExecutionStatus.PREEMPTED
        # A lower-level task cannot take an arm a higher level owns.
        hold = ctx.submit((None for _ in range(100)), ["franka"], level=OwnerLevel.GRIPPER)
        low = ctx.submit((None for _ in range(3)), ["franka"])
        assert low.wait(0).status is ExecutionStatus.REFUSED
        hold.cancel()
        ctx.tick()


def test_background_loop_accepts_work_from_other_threads(franka_can_scene):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    with SimContext(env.model, env.data, {"franka": arm}, physics=True) as ctx:
        ctx.start_background(realtime=False)
        assert ctx.background_running
        results = []
        worker = threading.Thread(target=lambda: results.append(ctx.execute(_line(q0, q0 + 0.1))))
        worker.start()
        worker.join(timeout=30)
        assert results and results[0].success
        ctx.stop_background()
        assert not ctx.background_running


def test_reset_state_and_keyframe(franka_can_scene):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    with SimContext(env.model, env.data, {"franka": arm}, physics=False) as ctx:
        ctx.execute(_line(q0, q0 + 0.2, n=40))
        ctx.reset_state()
        np.testing.assert_allclose(arm.get_joint_positions(), q0)
        assert ctx.time == 0.0
        ctx.reset_to_keyframe("home")
        np.testing.assert_allclose(
            arm.get_joint_positions(), env.model.key("home").qpos[:7], atol=1e-12
        )
        with pytest.raises(ValueError, match="no keyframe named 'nope'"):
            ctx.reset_to_keyframe("nope")


def test_step_and_step_cartesian(franka_can_scene):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    with SimContext(env.model, env.data, {"franka": arm}, physics=False) as ctx:
        ctx.step({"franka": q0 + 0.01})
        np.testing.assert_allclose(arm.get_joint_positions(), q0 + 0.01)
        ctx.step_cartesian("franka", q0 + 0.02, np.full(7, 0.5))
        np.testing.assert_allclose(arm.get_joint_velocities(), 0.5)
        with pytest.raises(ValueError, match="unknown arm or entity 'left'"):
            ctx.step({"left": q0})


def test_entities_are_commanded_like_arms():
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.002
    rail = spec.worldbody.add_body(name="carriage", gravcomp=1.0)
    rail.add_joint(name="lift", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1], range=[0, 0.5])
    rail.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.1, 0.1, 0.05], mass=5.0)
    act = spec.add_actuator(name="lift_servo", target="lift")
    act.trntype = mujoco.mjtTrn.mjTRN_JOINT
    act.set_to_position(kp=5000, kv=500)
    model = spec.compile()
    data = mujoco.MjData(model)

    class LinearBase:
        def __init__(self):
            self.joint_qpos_indices = [0]
            self.joint_qvel_indices = [0]
            self.actuator_ids = [0]

    traj = _line(np.zeros(1), np.full(1, 0.3), n=200, entity="base")
    with SimContext(model, data, {}, entities={"base": LinearBase()}, physics=True) as ctx:
        assert ctx.execute(traj).success
        ctx.advance(1.0)
    assert data.qpos[0] == pytest.approx(0.3, abs=5e-3)


def test_bad_arguments(franka_can_scene):
    env, arm = franka_can_scene
    with pytest.raises(TypeError, match=r"model must be a mujoco\.MjModel"):
        SimContext("model", env.data, {"franka": arm})
    with pytest.raises(ValueError, match="viewer must be"):
        SimContext(env.model, env.data, {"franka": arm}, viewer="vr")
    with SimContext(env.model, env.data, {"franka": arm}) as ctx:
        with pytest.raises(ValueError, match="unknown arm 'left'"):
            ctx.arm("left")
        with pytest.raises(TypeError, match="cannot execute"):
            ctx.execute(42)


def test_tick_cost_is_recorded(franka_can_scene):
    env, arm = franka_can_scene
    with SimContext(env.model, env.data, {"franka": arm}, physics=True) as ctx:
        ctx.advance(0.2)
        stats = ctx.tick_cost_percentiles()
    assert 0 < stats["p50"] <= stats["p95"]


def test_concurrent_submissions_from_threads_never_share_an_arm(franka_can_scene):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    active, overlaps = [], []

    def task(k):
        active.append(k)
        if len(active) > 1:
            overlaps.append(tuple(active))
        for _ in range(5):
            yield
        active.remove(k)

    with SimContext(env.model, env.data, {"franka": arm}, physics=False) as ctx:
        ctx.start_background(realtime=False)
        results = [None] * 12

        def worker(k):
            handle = ctx.submit(task(k), ["franka"], level=OwnerLevel.TRAJECTORY)
            results[k] = handle.wait(timeout=30)

        threads = [threading.Thread(target=worker, args=(k,)) for k in range(12)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        ctx.stop_background()
        np.testing.assert_allclose(arm.get_joint_positions(), q0)
    statuses = {r.status for r in results}
    assert statuses <= {ExecutionStatus.SUCCEEDED, ExecutionStatus.REFUSED}
    assert ExecutionStatus.SUCCEEDED in statuses
    assert not overlaps  # the registry never let two tasks command the arm at once


def test_paused_block_runs_inline_while_the_background_loop_waits(franka_can_scene):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    with SimContext(env.model, env.data, {"franka": arm}, physics=True) as ctx:
        ctx.start_background(realtime=False)
        time.sleep(0.05)
        with ctx.paused():
            t = ctx.time
            time.sleep(0.05)
            assert ctx.time == t  # nobody else ticks while we own the loop
            assert ctx.execute(_line(q0, q0 + 0.05, n=20)).success  # runs inline
            assert ctx.time == pytest.approx(t + 20 * 0.008)
        time.sleep(0.05)
        assert ctx.time > t + 20 * 0.008  # the loop resumed
        ctx.stop_background()


def test_mujoco_viewer_without_a_display_falls_back_to_headless(franka_can_scene, monkeypatch):
    env, arm = franka_can_scene
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with SimContext(env.model, env.data, {"franka": arm}, physics=False, viewer="mujoco") as ctx:
        ctx.advance(0.05)
        assert ctx._viewer is None


# ---------------------------------------------------------------------- what execute accepts
def test_execute_runs_lists_and_objects_holding_trajectories(franka_can_scene):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    q1, q2 = q0 + 0.05, q0 + 0.1
    with SimContext(env.model, env.data, {"franka": arm}, physics=False) as ctx:
        result = ctx.execute([_line(q0, q1, n=10), _line(q1, q2, n=20)])
        assert result.success and result.ticks == 20  # the last trajectory's result
        np.testing.assert_allclose(arm.get_joint_positions(), q2)
        plan = SimpleNamespace(
            base_trajectory=None, trajectory=_line(q2, q1, n=10), trajectories=[_line(q1, q0)]
        )
        assert ctx.execute(plan).success
        np.testing.assert_allclose(arm.get_joint_positions(), q0)
        failed = ctx.execute(SimpleNamespace(trajectory=None, success=False))
        assert failed.status is ExecutionStatus.FAILED
        assert failed.message == "nothing to execute"


def test_execute_retimes_a_successful_planning_result(franka_can_scene):
    env, arm = franka_can_scene
    q_goal = arm.get_joint_positions() + np.array([0.3, -0.2, 0.2, 0.3, -0.2, 0.2, 0.3])
    plan = arm.plan_to_configuration(q_goal, seed=0)
    assert isinstance(plan, PlanningResult) and plan.success
    expected = arm.retime(plan, control_dt=0.008)
    with SimContext(env.model, env.data, {"franka": arm}, physics=False) as ctx:
        result = ctx.execute(plan)
        assert result.success
        assert result.ticks == len(expected)  # retimed at the context's control period
        np.testing.assert_allclose(arm.get_joint_positions(), plan.path[-1], atol=1e-12)
        # Anything shaped like a planning result works too, and so does naming the arm.
        back = SimpleNamespace(success=True, path=plan.path[::-1], message="")
        assert ctx.execute(back, arm="franka").success
        np.testing.assert_allclose(arm.get_joint_positions(), plan.path[0], atol=1e-12)


def test_a_failed_planning_result_moves_nothing(franka_can_scene):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    failed = PlanningResult(PlanStatus.NO_IK, message="no IK solution reaches the goal")
    with SimContext(env.model, env.data, {"franka": arm}, physics=True) as ctx:
        result = ctx.execute(failed)
        assert result.status is ExecutionStatus.FAILED
        assert result.message == "no IK solution reaches the goal"
        # In a list, nothing before the failed plan runs either.
        result = ctx.execute([_line(q0, q0 + 0.1, n=10), failed])
        assert result.status is ExecutionStatus.FAILED
        silent = ctx.execute(PlanningResult(PlanStatus.TIMEOUT))
        assert silent.status is ExecutionStatus.FAILED and "TIMEOUT" in silent.message
        assert ctx.tick_count == 0 and ctx.time == 0.0
    np.testing.assert_allclose(arm.get_joint_positions(), q0)


def test_a_planning_result_that_cannot_be_retimed_fails(franka_can_scene):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    into_the_can = q0 + np.array([0.0, 0.3, 0.0, 0.3, 0.0, 0.0, 0.0])
    lie = PlanningResult(PlanStatus.SUCCESS, path=np.array([q0, into_the_can]))
    with SimContext(env.model, env.data, {"franka": arm}, physics=False) as ctx:
        result = ctx.execute(lie)
        assert result.status is ExecutionStatus.FAILED
        assert "is_valid" in result.message
        assert ctx.tick_count == 0
    np.testing.assert_allclose(arm.get_joint_positions(), q0)


def _two_arm_scene(ur5e, panda, right: str):
    """A UR5e ("left") and a UR5e or a Panda ("right") 1.2 m apart, both at home."""
    world = mujoco.MjSpec()
    models = {"ur5e": (ur5e, "ur5e"), "panda": (panda, "panda")}
    for prefix, kind, x in (("left/", "ur5e", 0.0), ("right/", right, 1.2)):
        mount = world.worldbody.add_body(name=prefix + "mount", pos=[x, 0.0, 0.0])
        robot, entry = models[kind]
        child = robot.spec(entry)
        world.attach(child, prefix=prefix, frame=mount.add_frame())
    if right == "panda":
        add_franka_ee_site(world, prefix="right/")
        add_franka_finger_exclude(world, prefix="right/")
    env = Environment(world)
    make_right = create_franka_arm if right == "panda" else create_ur5e_arm
    arms = {
        "left": create_ur5e_arm(env, prefix="left/", with_ik="none"),
        "right": make_right(env, prefix="right/", with_ik="none"),
    }
    for arm in arms.values():
        env.data.qpos[arm.joint_qpos_indices] = arm.config.home
    mujoco.mj_forward(env.model, env.data)
    return env, arms


def _step_path(arm, dq):
    q0 = arm.get_joint_positions()
    return PlanningResult(PlanStatus.SUCCESS, path=np.array([q0, q0 + dq]))


@pytest.mark.filterwarnings("ignore:Attach conflict")  # child <option> is not merged
def test_with_several_arms_the_path_dof_picks_the_arm(builtin_ur5e, builtin_panda):
    env, arms = _two_arm_scene(builtin_ur5e, builtin_panda, right="panda")
    home = {name: arm.get_joint_positions() for name, arm in arms.items()}
    with SimContext(env.model, env.data, arms, physics=False) as ctx:
        assert ctx.execute(_step_path(arms["right"], 0.1)).success  # 7 joints: the Panda
        np.testing.assert_allclose(arms["right"].get_joint_positions(), home["right"] + 0.1)
        np.testing.assert_allclose(arms["left"].get_joint_positions(), home["left"])
        assert ctx.execute(_step_path(arms["left"], 0.1)).success  # 6 joints: the UR5e
        np.testing.assert_allclose(arms["left"].get_joint_positions(), home["left"] + 0.1)
        with pytest.raises(ValueError, match="path has 6 joints, 'right' has 7"):
            ctx.execute(_step_path(arms["left"], 0.1), arm="right")


@pytest.mark.filterwarnings("ignore:Attach conflict")  # child <option> is not merged
def test_with_several_arms_of_one_dof_the_arm_must_be_named(builtin_ur5e, builtin_panda):
    env, arms = _two_arm_scene(builtin_ur5e, builtin_panda, right="ur5e")
    home = {name: arm.get_joint_positions() for name, arm in arms.items()}
    plan = _step_path(arms["right"], 0.2)
    with SimContext(env.model, env.data, arms, physics=False) as ctx:
        with pytest.raises(ValueError, match=r"pass execute\(result, arm=name\)"):
            ctx.execute(plan)
        with pytest.raises(ValueError, match="unknown arm 'middle'"):
            ctx.execute(plan, arm="middle")
        assert ctx.tick_count == 0
        result = ctx.execute(plan, arm="right")
        assert result.success
    np.testing.assert_allclose(arms["right"].get_joint_positions(), home["right"] + 0.2)
    np.testing.assert_allclose(arms["left"].get_joint_positions(), home["left"])

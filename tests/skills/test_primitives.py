"""Primitives with recovery on the bundled Franka: success, and every failure is a result."""

import numpy as np
import pytest

from mj_manipulator.core.transforms import make_pose
from mj_manipulator.planning.result import PlanningResult, PlanStatus
from mj_manipulator.skills import primitives

TWO_CANS = {"objects": {"can": 2}, "fixtures": {"yellow_tote": [[0.0, 0.45, 0.0]]}}


@pytest.fixture(scope="module")
def franka(model_source):
    from mj_manipulator.demos.franka_setup import build_franka_robot

    return build_franka_robot(TWO_CANS, seed=3, model=model_source)


@pytest.fixture
def robot(franka):
    franka.reset(TWO_CANS, seed=3)
    franka.history.clear()
    return franka


def test_pickup_and_place_verified_in_the_tote(robot):
    with robot.session(physics=True):
        result = primitives.pickup(robot, "can")
        assert result.success, result.attempts
        held = robot.holding()
        assert held == result.object_name and robot.gripper_has("franka", held)
        placed = primitives.place(robot, "yellow_tote")
        assert placed.success, placed.attempts
        assert robot.env.object_in_container(held, placed.destination)
        assert robot.holding() is None
        assert held not in robot.find_objects()
        assert primitives.go_home(robot).success


def test_planner_timeouts_are_failed_attempts(robot, monkeypatch):
    arm = robot.arms["franka"]
    calls = []

    def timing_out(*args, **kwargs):
        calls.append(1)
        return PlanningResult(PlanStatus.TIMEOUT, message="budget spent")

    monkeypatch.setattr(arm, "plan_to_configurations", timing_out)
    with robot.session(physics=False):
        result = primitives.pickup(robot, "can")
    assert not result.success
    assert calls
    assert any("timeout" in a.reason for a in result.attempts)
    assert robot.holding() is None


def test_planner_exceptions_do_not_escape(robot, monkeypatch):
    arm = robot.arms["franka"]

    def broken(*args, **kwargs):
        raise RuntimeError("solver exploded")

    monkeypatch.setattr(arm, "plan_to_configurations", broken)
    with robot.session(physics=False):
        result = primitives.pickup(robot, "can_0")
        assert not result.success
        assert any("solver exploded" in a.reason for a in result.attempts)
        home = primitives.go_home(robot)
        assert home.success == bool(np.allclose(arm.get_joint_positions(), arm.config.home))


def test_unreachable_object_fails_with_a_reason(robot):
    env = robot.env
    # Move the worktop's cans out of reach (2 m away, still "on" a surface at the same height).
    name = robot.find_objects("can")[0]
    pose = env.get_object_pose(name)
    far = make_pose(translation=[2.5, 0.0, pose[2, 3]])
    env.set_object_pose(name, far)
    with robot.session(physics=False):
        result = primitives.pickup(robot, name)
    assert not result.success
    assert "no object" in result.reason or result.attempts


def test_dropped_object_fails_the_place(robot):
    with robot.session(physics=True) as ctx:
        assert primitives.pickup(robot, "can").success
        held = robot.holding()
        adr = robot.env.model.jnt_qposadr[robot.env.model.body(held).jntadr[0]]
        drop_at = ctx.tick_count + 20

        def knock_it_away(c):
            if c.tick_count == drop_at:
                robot.env.data.qpos[adr : adr + 3] = [0.2, -0.6, 0.05]

        ctx.add_tick_hook(knock_it_away)
        result = primitives.place(robot, "yellow_tote")
    assert not result.success
    assert "dropped" in result.reason
    assert robot.holding() is None


def test_bad_requests_are_results(robot):
    with robot.session(physics=False):
        assert "not holding" in primitives.place(robot).reason
        assert "unknown target" in primitives.pickup(robot, "mug").reason
        with pytest.raises(ValueError, match="unknown arm 'left'"):
            primitives.pickup(robot, arm="left")


def test_primitive_results_record_timing(robot):
    with robot.session(physics=False):
        result = primitives.pickup(robot)
    assert result.wall_time > 0 and result.sim_time > 0
    assert robot.last_result is result
    assert np.isfinite(result.sim_time)


def test_a_knocked_over_can_is_still_found_and_picked(robot):
    from mj_manipulator.core.transforms import rotation_about

    env = robot.env
    name = robot.find_objects("can")[0]
    pose = env.get_object_pose(name)
    lying = make_pose(rotation_about([1, 0, 0], np.pi / 2), pose[:3, 3] + [0, 0, 0.033])
    env.set_object_pose(name, lying)
    with robot.session(physics=True) as ctx:
        ctx.advance(0.3)
        assert name in robot.find_objects("can")
        result = primitives.pickup(robot, name)
        assert result.success, result.attempts
        assert robot.gripper_has("franka", name)


def test_drops_go_where_the_container_is_empty(robot):
    env = robot.env
    tote = env.get_object_pose("yellow_tote_0")
    occupant, mover = robot.find_objects("can")[:2]
    env.set_object_pose(occupant, tote @ make_pose(translation=[0.0, 0.0, 0.02]))
    with robot.session(physics=True) as ctx:
        ctx.advance(0.5)
        assert primitives.pickup(robot, mover).success
        assert primitives.place(robot, "yellow_tote").success
        ctx.advance(0.5)
    a = env.get_object_pose(occupant)[:2, 3]
    b = env.get_object_pose(mover)[:2, 3]
    assert np.linalg.norm(a - b) > 0.066  # not dropped on top of the first can

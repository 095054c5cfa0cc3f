"""The Franka on a lift: the model, IK and planning after the base moves, and choosing the lift
height so the tote on the high shelf is reachable."""

import mujoco
import numpy as np
import pytest

from mj_manipulator.demos.franka_lift_setup import (
    LIFT_ENTITY,
    LIFT_RANGE,
    SHELF_CENTRE,
    build_franka_lift_robot,
)
from mj_manipulator.planning.arm_planner import planning_context


@pytest.fixture(scope="module")
def lift_robot(panda):
    return build_franka_lift_robot("recycling", seed=3, model=panda.source)


@pytest.fixture
def robot(lift_robot):
    lift_robot.reset(seed=3)
    return lift_robot


def test_the_lift_is_an_entity_under_the_arm(robot):
    lift, arm = robot.lift, robot.arms["franka"]
    assert robot.entities == {LIFT_ENTITY: lift}
    assert (lift.lower, lift.upper) == LIFT_RANGE and lift.get_position() == 0.0
    assert lift.body_id == mujoco.mj_name2id(robot.env.model, mujoco.mjtObj.mjOBJ_BODY, "link0")
    tote = robot.env.get_object_pose("yellow_tote_0")[:3, 3]
    np.testing.assert_allclose(tote, SHELF_CENTRE, atol=5e-3)  # stood on the shelf
    with robot.session(physics=False) as ctx:
        assert ctx.entities == {LIFT_ENTITY: lift}
        z0 = arm.get_ee_pose()[2, 3]
        assert ctx.execute(lift.plan_to(0.3)).success
        assert arm.get_ee_pose()[2, 3] == pytest.approx(z0 + 0.3)


def test_ik_and_planning_follow_the_moved_base(robot):
    arm, lift = robot.arms["franka"], robot.lift
    q = arm.config.home + np.array([0.3, 0.2, -0.1, 0.3, 0.1, -0.2, 0.2])
    lift.set_position(0.35)
    pose = arm.forward_kinematics(q)
    assert pose[2, 3] > 0.35
    solutions = arm.inverse_kinematics(pose)
    assert solutions
    for sol in solutions[:4]:
        np.testing.assert_allclose(arm.forward_kinematics(sol), pose, atol=1e-6)
    # the planning fork copies the live state, base joint included
    result = arm.plan_to_configuration(q, seed=0, timeout=5.0)
    assert result.success
    fork = planning_context(arm).fork
    assert fork.data.qpos[lift.joint_qpos_indices[0]] == pytest.approx(0.35)
    # IK for another base height without moving the base (the chooser's shift)
    lift.set_position(0.55)
    pose_high = arm.forward_kinematics(q)
    lift.set_position(0.35)
    q_high = robot.base_chooser.ik_at(0.55, pose_high, q)
    assert q_high is not None
    lift.set_position(0.55)
    np.testing.assert_allclose(arm.forward_kinematics(q_high), pose_high, atol=1e-6)
    lift.set_position(0.0)


def test_pick_on_the_worktop_and_place_on_the_shelf(robot):
    chooser = robot.base_chooser
    with robot.session(physics=False):
        assert robot.pickup("can"), robot.last_result.reason
        assert robot.lift.get_position() == pytest.approx(0.0)  # the worktop is in reach
        held = robot.holding()
        goals = chooser.place_goals(robot, held, "yellow_tote_0")
        assert chooser.reachable(0.0, goals) == 0  # the shelf is out of reach from below
        choice = chooser.choose(goals)
        assert choice.position >= 0.25 and choice.reachable >= 0.75 * max(choice.counts.values())
        assert robot.place("yellow_tote"), robot.last_result.reason
        assert robot.lift.get_position() >= 0.25  # the hook raised the lift first
        assert robot.env.object_in_container(held, "yellow_tote_0")
        # TSRs work as goals too: the cans' grasp regions are reachable from here
        can = robot.find_objects("can")[0]
        tsrs = [c.tsr for c in robot.grasp_source.get_grasps(can, "franka")]
        assert robot.choose_base_height(tsrs) == pytest.approx(robot.lift.get_position())


def test_shelf_variant_moves_the_container_onto_the_shelf():
    from mj_manipulator.demos.franka_lift_setup import FRANKA_WORKTOP_CENTRE, shelf_variant
    from mj_manipulator.scenarios import ScenarioSpec

    spec = ScenarioSpec.from_dict(
        {"objects": {"can": 2}, "fixtures": {"yellow_tote": [[0.0, 0.45, 0.0]]}, "seed": 4}
    )
    moved = shelf_variant(spec)
    assert dict(moved.objects) == {"can": 2} and moved.seed == 4
    expected = np.array(SHELF_CENTRE) - np.array(FRANKA_WORKTOP_CENTRE)
    np.testing.assert_allclose(moved.fixtures["yellow_tote"][0][:3, 3], expected)
    two = ScenarioSpec.from_dict({"fixtures": {"yellow_tote": [[0, 0.4, 0], [0, -0.4, 0]]}})
    with pytest.raises(ValueError, match="one container"):
        shelf_variant(two)

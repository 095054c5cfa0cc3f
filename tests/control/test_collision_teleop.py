"""Teleop and the servo primitives keep clearance by default on the bundled Franka."""

from __future__ import annotations

import numpy as np
import pytest

from mj_manipulator.collision.checker import CollisionChecker
from mj_manipulator.collision.proximity import ProximityQuery
from mj_manipulator.control.cartesian import LIMIT_COLLISION, CollisionAvoidance
from mj_manipulator.control.servo import (
    ForceThresholds,
    OutcomeKind,
    SpeedProfile,
    ft_guarded_move,
    safe_retract,
    servo_to_pose,
)
from mj_manipulator.control.teleop import TeleopConfig, TeleopController, TeleopState
from mj_manipulator.core.transforms import make_pose

SCENE = {"objects": {"can": 1}, "fixtures": {"yellow_tote": [[0.0, 0.45, 0.0]]}}
TOP_DOWN = np.diag([1.0, -1.0, -1.0])
FINGERTIPS = 0.0463  # below the EE site
D_SAFE = CollisionAvoidance().d_safe


@pytest.fixture(scope="module")
def franka(panda_dir):
    from mj_manipulator.demos.franka_setup import build_franka_robot

    return build_franka_robot(SCENE, seed=0)


@pytest.fixture
def robot(franka):
    gm = franka.grasp_manager
    if gm.is_attached("can_0"):
        gm.detach_object("can_0")
    if "can_0" in gm.grasped_objects:
        gm.mark_released("can_0")
    franka.home_now()
    model, data = franka.env.model, franka.env.data
    adr = model.jnt_qposadr[model.body("can_0").jntadr[0]]
    data.qpos[adr : adr + 7] = [2.0, 2.0, 0.1, 1, 0, 0, 0]  # out of reach
    return franka


def _start(robot, position):
    arm = robot.arms["franka"]
    q = arm.inverse_kinematics(make_pose(TOP_DOWN, position), arm.config.home)[0]
    arm.set_joint_positions(q)
    robot.env.data.ctrl[arm.actuator_ids] = q
    return q


def _closest(checker, q):
    pairs = ProximityQuery(checker, skin=0.0).near_pairs(q, 0.05)
    return float(pairs.distance.min()) if len(pairs) else 0.05


def _top(robot):
    return float(robot.get_worktop_pose().pose[2, 3])


@pytest.mark.parametrize("physics", [False, True])
def test_teleop_twist_into_the_worktop_slides_along_it(robot, physics):
    arm = robot.arms["franka"]
    _start(robot, [0.45, -0.2, _top(robot) + FINGERTIPS + 0.03])
    with robot.session(physics=physics) as ctx:
        teleop = TeleopController(arm, ctx)  # default config: clearance on
        teleop.activate()
        y0 = arm.get_ee_pose()[1, 3]
        states, closest = [], []
        for _ in range(200):
            teleop.set_target_twist([0.0, 0.05, -0.1, 0.0, 0.0, 0.0])
            states.append(teleop.step())
            closest.append(_closest(teleop.checker, teleop.q_command))
        assert teleop.limiting_factor == LIMIT_COLLISION
        assert TeleopState.TRACKING_COLLISION not in states  # never touched
        assert min(closest) >= D_SAFE - 3e-4
        assert teleop.checker.is_valid(arm.get_joint_positions())
        # the tangential part is followed: 1.6 s at up to 5 cm/s (after the ramp)
        assert arm.get_ee_pose()[1, 3] - y0 > 0.06
        teleop.deactivate()


def test_teleop_held_can_into_the_tote_wall_and_pose_input_below_the_worktop(robot):
    arm = robot.arms["franka"]
    model, data = robot.env.model, robot.env.data
    tote = data.xpos[model.body("yellow_tote_0").id].copy()
    q = _start(robot, [tote[0], tote[1] - 0.05, 0.46])  # the can low enough to hit the wall
    T = arm.forward_kinematics(q)
    adr = model.jnt_qposadr[model.body("can_0").jntadr[0]]
    data.qpos[adr : adr + 3] = T[:3, 3] + T[:3, 2] * (FINGERTIPS + 0.0365)
    data.qpos[adr + 3 : adr + 7] = [1, 0, 0, 0]
    gm = robot.grasp_manager
    with robot.session(physics=False) as ctx:
        ctx.sync()
        gm.mark_grasped("can_0", "franka")
        gm.attach_object("can_0", "hand")
        teleop = TeleopController(arm, ctx)
        teleop.activate()
        can = model.geom("can_0/body").id
        probe = ProximityQuery(teleop.checker, skin=0.0)
        gaps = []
        for _ in range(150):  # toward the tote's near wall (-y), from inside
            teleop.set_target_twist([0.02, -0.1, 0.0, 0.0, 0.0, 0.0])
            assert teleop.step() is not TeleopState.TRACKING_COLLISION
            pairs = probe.near_pairs(teleop.q_command, 0.05)
            gaps.extend(pairs.distance[pairs.geom1 == can].tolist())
        assert gaps and min(gaps) >= D_SAFE - 3e-4
        assert min(gaps) < D_SAFE + 1e-3  # the can is what stopped at the wall
        assert teleop.limiting_factor == LIMIT_COLLISION
        teleop.deactivate()
        gm.detach_object("can_0")
        gm.mark_released("can_0")
        data.qpos[adr : adr + 7] = [2.0, 2.0, 0.1, 1, 0, 0, 0]
        q = _start(robot, [0.45, 0.0, _top(robot) + FINGERTIPS + 0.04])
        ctx.hold()
        teleop.activate()
        below = arm.forward_kinematics(q)
        below[2, 3] -= 0.08  # the fingertips 4 cm into the worktop
        teleop.set_target_pose(below)
        for _ in range(150):
            teleop.step()
        assert teleop.limiting_factor == LIMIT_COLLISION
        assert _closest(teleop.checker, teleop.q_command) >= D_SAFE - 3e-4
        assert arm.get_ee_pose()[2, 3] > below[2, 3] + 0.03
        teleop.deactivate()


def test_teleop_without_collision_avoidance_goes_into_the_worktop(robot):
    arm = robot.arms["franka"]
    _start(robot, [0.45, -0.2, _top(robot) + FINGERTIPS + 0.03])
    with robot.session(physics=False) as ctx:
        teleop = TeleopController(arm, ctx, config=TeleopConfig(collision_avoidance=None))
        teleop.activate()
        for _ in range(120):
            teleop.set_target_twist([0.0, 0.0, -0.1, 0.0, 0.0, 0.0])
            state = teleop.step()
        assert state is TeleopState.TRACKING_COLLISION  # ALLOW mode: it went in
        teleop.deactivate()


def test_servo_primitives_stop_in_front_of_the_worktop(robot):
    arm = robot.arms["franka"]
    top = _top(robot)
    q = _start(robot, [0.45, 0.0, top + FINGERTIPS + 0.05])
    checker = CollisionChecker.for_arm(arm, robot.grasp_manager)
    with robot.session(physics=False) as ctx:
        below = arm.forward_kinematics(q)
        below[2, 3] = top  # unreachable without a collision
        outcome = servo_to_pose(arm, ctx, below, speed=SpeedProfile(linear=0.1), timeout=3.0)
        assert outcome.kind is OutcomeKind.NO_PROGRESS and "collision" in outcome.message
        assert _closest(checker, arm.get_joint_positions()) >= D_SAFE - 3e-4
        out = safe_retract(arm, ctx, [0, 0, -0.1, 0, 0, 0], 0.2, speed=SpeedProfile(0.1))
        assert out.kind is OutcomeKind.NO_PROGRESS and "collision" in out.message
        assert out.distance < 0.05
        assert _closest(checker, arm.get_joint_positions()) >= D_SAFE - 3e-4


def test_guarded_approach_may_touch_and_a_guarded_transit_may_not(robot):
    arm = robot.arms["franka"]
    top = _top(robot)
    _start(robot, [0.45, 0.0, top + FINGERTIPS + 0.03])
    checker = CollisionChecker.for_arm(arm, robot.grasp_manager)

    def wrench():  # 20 N up once the fingers touch anything they may not
        q = arm.get_joint_positions()
        return np.array([0, 0, 20.0, 0, 0, 0]) if not checker.is_valid(q) else np.zeros(6)

    down = [0, 0, -0.05, 0, 0, 0]
    thresholds = ForceThresholds(force=5.0)
    with robot.session(physics=False) as ctx:
        touch = ft_guarded_move(
            arm, ctx, down, max_distance=0.1, thresholds=thresholds, wrench_fn=wrench
        )
        assert touch.kind is OutcomeKind.CONTACT  # the hand may touch: contact is the goal
        _start(robot, [0.45, 0.0, top + FINGERTIPS + 0.03])
        ctx.hold()
        transit = ft_guarded_move(
            arm,
            ctx,
            down,
            max_distance=0.1,
            thresholds=thresholds,
            wrench_fn=wrench,
            expect_contact=False,
        )
        assert transit.kind is OutcomeKind.NO_PROGRESS and "collision" in transit.message
        assert checker.is_valid(arm.get_joint_positions())

"""Entities beside arms: a LinearBase moved by SimContext and HardwareContext, and PlanResults
(base first, then the arms, stopping at the first failure)."""

from dataclasses import replace
from types import SimpleNamespace

import mujoco
import numpy as np
import pytest

from mj_manipulator.core.config import ArmConfig, KinematicLimits
from mj_manipulator.execution.hardware import HardwareContext, LoopbackDriver
from mj_manipulator.execution.sim_context import ExecutionStatus, SimContext
from mj_manipulator.model.arm import Arm
from mj_manipulator.model.linear_base import LinearBase
from mj_manipulator.trajectory.plan_result import PlanResult
from mj_manipulator.trajectory.trajectory import retime_path

LIFT_ARM_XML = """
<mujoco>
  <compiler angle="radian"/>
  <option timestep="0.002" gravity="0 0 -9.81" integrator="implicitfast"/>
  <worldbody>
    <body name="carriage" pos="0 0 0.2" gravcomp="1">
      <joint name="lift" type="slide" axis="0 0 1" range="0 0.6" damping="1"/>
      <geom type="box" size="0.1 0.1 0.05" mass="5" contype="0" conaffinity="0"/>
      <body name="link1" pos="0 0 0.1" gravcomp="1">
        <joint name="j1" type="hinge" axis="0 0 1" range="-2.5 2.5" armature="0.1"/>
        <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="1"
              contype="0" conaffinity="0"/>
        <body name="link2" pos="0.3 0 0" gravcomp="1">
          <joint name="j2" type="hinge" axis="0 0 1" range="-2.5 2.5" armature="0.1"/>
          <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.025" mass="0.5"
                contype="0" conaffinity="0"/>
          <site name="tip" pos="0.25 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <general name="lift_servo" joint="lift" gainprm="20000" biastype="affine"
             biasprm="0 -20000 -2000" forcerange="-2000 2000"/>
    <general name="a1" joint="j1" gainprm="400" biastype="affine" biasprm="0 -400 -40"/>
    <general name="a2" joint="j2" gainprm="200" biastype="affine" biasprm="0 -200 -20"/>
  </actuator>
</mujoco>
"""


@pytest.fixture
def lift_robot():
    model = mujoco.MjModel.from_xml_string(LIFT_ARM_XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    env = SimpleNamespace(model=model, data=data)
    limits = KinematicLimits(np.array([2.0, 2.0]), np.array([8.0, 8.0]))
    arm = Arm(env, ArmConfig("arm", ["j1", "j2"], limits, ee_site="tip"))
    base = LinearBase.from_joint(env, "lift", "lift", velocity=0.3, acceleration=1.0)
    return env, arm, base


def _arm_move(arm, q1, q0=None):
    q0 = arm.get_joint_positions() if q0 is None else q0
    return retime_path(np.array([q0, q1]), arm.config.kinematic_limits, entity="arm")


# ---------------------------------------------------------------------- LinearBase
def test_linear_base_exposes_the_entity_interface(lift_robot):
    env, _, base = lift_robot
    assert base.name == "lift" and base.dof == 1
    assert list(base.joint_qpos_indices) == [env.model.jnt_qposadr[0]]
    assert list(base.actuator_ids) == [0]
    lower, upper = base.get_joint_limits()
    assert (lower[0], upper[0]) == (0.0, 0.6)
    np.testing.assert_allclose(base.axis(), [0, 0, 1])
    assert base.get_position() == 0.0 == base.position


def test_plan_to_is_a_trapezoid_inside_the_limits(lift_robot):
    _, _, base = lift_robot
    traj = base.plan_to(0.5)
    assert traj.entity == "lift" and traj.joint_names == ["lift"]
    assert traj.positions[0, 0] == 0.0 and traj.positions[-1, 0] == pytest.approx(0.5)
    assert np.abs(traj.velocities).max() <= 0.3 + 1e-9
    assert np.abs(traj.accelerations).max() <= 1.0 + 1e-9
    # trapezoid: accelerate 0.3 s over 0.045 m, cruise, decelerate -> 0.5/0.3 + 0.3 s
    assert traj.duration == pytest.approx(0.5 / 0.3 + 0.3, abs=0.02)
    slow = base.plan_to(0.5, speed_scale=0.5)
    assert slow.duration > 1.8 * traj.duration
    assert base.plan_to(0.0).positions.shape == (1, 1)  # already there


@pytest.mark.parametrize("bad", [-0.01, 0.61, float("nan")])
def test_plan_to_refuses_targets_outside_the_joint_limits(lift_robot, bad):
    _, _, base = lift_robot
    with pytest.raises(ValueError, match="position"):
        base.plan_to(bad)
    with pytest.raises(TypeError, match="position"):
        base.plan_to("high")


def test_plan_to_checks_every_sample_with_is_valid(lift_robot):
    from mj_manipulator.trajectory.retiming import RetimingError

    _, _, base = lift_robot
    with pytest.raises(RetimingError):
        base.plan_to(0.5, is_valid=lambda q: q[0] < 0.3)


# ---------------------------------------------------------------------- SimContext
@pytest.mark.parametrize("physics", [True, False])
def test_base_trajectory_runs_through_the_entity_path(lift_robot, physics):
    env, arm, base = lift_robot
    entities = {"lift": base}
    with SimContext(env.model, env.data, {"arm": arm}, entities=entities, physics=physics) as ctx:
        q_arm = arm.get_joint_positions()
        result = ctx.execute(base.plan_to(0.3))
        assert result.success, result.message
        ctx.advance(0.2)
        assert base.get_position() == pytest.approx(0.3, abs=2e-3 if physics else 1e-12)
        # the arm was commanded (held) every step meanwhile, the site rode up with the base
        assert np.abs(arm.get_joint_positions() - q_arm).max() < 1e-3
        assert arm.get_ee_pose()[2, 3] == pytest.approx(0.6, abs=3e-3)


def test_plan_result_runs_the_base_first_then_the_arms(lift_robot):
    env, arm, base = lift_robot
    order = []
    plan = PlanResult(
        base_trajectory=base.plan_to(0.4),
        arm_trajectories={"arm": replace(_arm_move(arm, [0.8, -0.5]), entity=None)},
    )
    assert plan.arm_trajectories["arm"].entity == "arm"  # named by its key
    assert [t.entity for t in plan.trajectories()] == ["lift", "arm"]
    with SimContext(env.model, env.data, {"arm": arm}, entities={"lift": base}) as ctx:
        ctx.add_trajectory_listener(lambda name, traj: order.append(name))
        result = ctx.execute(plan)
        assert result.success, result.message
        ctx.advance(0.3)
    assert order == ["lift", "arm"]
    assert base.get_position() == pytest.approx(0.4, abs=2e-3)
    np.testing.assert_allclose(arm.get_joint_positions(), [0.8, -0.5], atol=3e-3)


def test_plan_result_stops_at_the_first_failure(lift_robot):
    env, arm, base = lift_robot
    stale = _arm_move(arm, [0.5, 0.5], q0=np.array([1.0, 1.0]))  # starts away from the arm
    plan = PlanResult(base_trajectory=base.plan_to(0.2), arm_trajectories={"arm": stale})
    with SimContext(env.model, env.data, {"arm": arm}, entities={"lift": base}) as ctx:
        result = ctx.execute(plan)
        assert result.status is ExecutionStatus.FAILED
        assert "starts" in result.message
    assert base.get_position() == pytest.approx(0.2, abs=5e-3)  # the base part ran
    assert np.abs(arm.get_joint_positions()).max() < 1e-3  # the arm part never moved


def test_failed_plan_result_moves_nothing(lift_robot):
    env, arm, base = lift_robot
    with SimContext(env.model, env.data, {"arm": arm}, entities={"lift": base}) as ctx:
        result = ctx.execute(PlanResult.failure("no base height reaches the shelf"))
        assert result.status is ExecutionStatus.FAILED
        assert result.message == "no base height reaches the shelf"
        assert not ctx.execute(PlanResult()).success  # nothing to execute
    assert base.get_position() == 0.0


def test_base_trajectories_are_validated_like_arm_ones(lift_robot):
    env, arm, base = lift_robot
    fast = base.plan_to(0.5)
    fast.velocities = fast.velocities * 3  # over the base's speed limit
    with (
        SimContext(env.model, env.data, {"arm": arm}, entities={"lift": base}) as ctx,
        pytest.raises(ValueError, match="velocity limit"),
    ):
        ctx.execute(fast)
    with pytest.raises(ValueError, match="trajectory of"):
        PlanResult(arm_trajectories={"other": _arm_move(arm, [0.1, 0.1])})


def test_estop_holds_the_base(lift_robot):
    env, arm, base = lift_robot
    with SimContext(env.model, env.data, {"arm": arm}, entities={"lift": base}) as ctx:
        ctx.estop("test")
        result = ctx.execute(base.plan_to(0.3))
        assert result.status is ExecutionStatus.REFUSED
        ctx.advance(0.1)
    assert base.get_position() == pytest.approx(0.0, abs=1e-3)


# ---------------------------------------------------------------------- hardware
def test_plan_result_on_loopback_hardware(lift_robot):
    env, arm, base = lift_robot
    driver = LoopbackDriver(env.model, {"arm": arm}, entities={"lift": base}, world_data=env.data)
    plan = PlanResult(
        base_trajectory=base.plan_to(0.25), arm_trajectories={"arm": _arm_move(arm, [0.4, 0.3])}
    )
    with HardwareContext(env.model, env.data, {"arm": arm}, driver, entities={"lift": base}) as ctx:
        result = ctx.execute(plan)
        assert result.success, result.message
        ctx.advance(0.3)
        assert ctx.fault is None
    # the local mirror reads the loopback robot back
    assert base.get_position() == pytest.approx(0.25, abs=3e-3)
    assert driver.read_joint_state("lift")[0][0] == pytest.approx(0.25, abs=3e-3)
    np.testing.assert_allclose(arm.get_joint_positions(), [0.4, 0.3], atol=5e-3)

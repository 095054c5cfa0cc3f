"""ParallelGripper mechanics: table validation, position mapping, stiff finger contacts."""

import mujoco
import numpy as np
import pytest

from mj_manipulator.grippers.base import ParallelGripper, stiffen_finger_contacts
from mj_manipulator.grippers.franka import FrankaGripper


def test_position_maps_through_the_kinematic_table(franka_can_scene):
    env, arm = franka_can_scene
    g = arm.gripper
    assert isinstance(g, FrankaGripper) and g.hand_type == "franka"
    for f in (0.0, 0.25, 0.5, 1.0):
        g.set_kinematic_position(f)
        assert g.get_position() == pytest.approx(f)
        np.testing.assert_allclose(env.data.qpos[g.mechanism_qpos], 0.04 * (1 - f))
        assert g.commanded_fraction() == pytest.approx(f)
    with pytest.raises(ValueError, match="fraction must be in"):
        g.command(1.5)


def test_rebind_acts_on_another_copy(franka_can_scene):
    env, arm = franka_can_scene
    data2 = mujoco.MjData(env.model)
    twin = arm.gripper.rebind(env.model, data2)
    twin.set_kinematic_position(1.0)
    assert twin.get_position() == pytest.approx(1.0)
    assert arm.gripper.get_position() == pytest.approx(0.0, abs=1e-6)


def test_bad_tables_and_names_are_rejected(franka_can_scene):
    env, _ = franka_can_scene
    kwargs = dict(
        hand_type="x",
        actuator="actuator8",
        ctrl_open=255,
        ctrl_closed=0,
        mechanism_joints=["finger_joint1", "finger_joint2"],
        left_finger_bodies=["left_finger"],
        right_finger_bodies=["right_finger"],
        attach_body="hand",
    )
    with pytest.raises(ValueError, match="kinematic_table must be"):
        ParallelGripper(env.model, env.data, kinematic_table=np.zeros((2, 2)), **kwargs)
    with pytest.raises(ValueError, match="increase strictly from 0 to 1"):
        ParallelGripper(
            env.model, env.data, kinematic_table=np.array([[0, 0, 0], [0.5, 0, 0]]), **kwargs
        )
    with pytest.raises(ValueError, match="no actuator named 'motor'"):
        ParallelGripper(
            env.model,
            env.data,
            kinematic_table=np.array([[0, 0, 0], [1, 0, 0]]),
            **{**kwargs, "actuator": "motor"},
        )


@pytest.mark.parametrize("stiff", [False, True])
def test_stiff_contacts_keep_the_pads_from_sinking(make_franka_can_scene, stiff):
    from mj_manipulator.arms.franka import fix_franka_grip_force
    from mj_manipulator.execution.sim_context import SimContext

    env, arm = make_franka_can_scene(stiffen=stiff)
    fix_franka_grip_force(env.model, 70.0)
    with SimContext(env.model, env.data, {"franka": arm}, physics=True) as ctx:
        assert ctx.arm("franka").grasp("can") == "can"
        ctx.advance(0.3)
        sink = max(-c.dist for c in env.data.contact[: env.data.ncon])
    if stiff:
        assert sink < 1.5e-3
    else:
        assert sink > 3e-3  # why stiffen_finger_contacts exists


def test_stiffen_counts_colliding_geoms(panda):
    spec = panda.spec("panda")
    n = stiffen_finger_contacts(spec, ["left_finger", "right_finger"])
    assert n >= 2
    with pytest.raises(ValueError, match="no body named 'thumb'"):
        stiffen_finger_contacts(spec, ["thumb"])

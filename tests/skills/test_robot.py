"""RobotBase on the bundled robots: object queries, scopes, sessions, resets."""

from pathlib import Path

import numpy as np
import pytest

from mj_manipulator.core.transforms import make_pose
from mj_manipulator.skills.robot import ArmScope, RobotBase

SCENE = {"objects": {"can": 3}, "fixtures": {"yellow_tote": [[0.0, 0.45, 0.0]]}}


@pytest.fixture(scope="module")
def franka(model_source):
    from mj_manipulator.demos.franka_setup import build_franka_robot

    return build_franka_robot(SCENE, seed=0, model=model_source)


def test_find_objects_lists_only_cans_on_the_worktop(franka):
    franka.reset(SCENE, seed=0)
    env = franka.env
    cans = franka.find_objects("can")
    assert sorted(cans) == ["can_0", "can_1", "can_2"]
    # Nearest to the hand's home position first.
    home = franka.arms["franka"].forward_kinematics(franka.home_configuration("franka"))[:3, 3]
    dists = [np.linalg.norm(env.get_object_pose(n)[:3, 3] - home) for n in cans]
    assert dists == sorted(dists)
    tote = env.get_object_pose("yellow_tote_0")
    env.set_object_pose(cans[0], tote @ make_pose(translation=[0, 0, 0.03]))
    env.set_object_pose(cans[1], make_pose(translation=[1.5, 1.5, 0.0]))  # on the floor
    assert franka.find_objects("can") == [cans[2]]
    assert franka.find_objects("can_2") == ["can_2"] or cans[2] != "can_2"
    with pytest.raises(ValueError, match="unknown target 'mug'"):
        franka.find_objects("mug")


def test_reset_same_seed_gives_same_layout(franka):
    a = franka.reset(SCENE, seed=5)
    poses_a = {n: franka.env.get_object_pose(n) for n in a.objects}
    b = franka.reset(SCENE, seed=5)
    for n in b.objects:
        np.testing.assert_allclose(franka.env.get_object_pose(n), poses_a[n], atol=1e-9)
    np.testing.assert_allclose(
        franka.arms["franka"].get_joint_positions(), franka.home_configuration("franka")
    )


def test_scopes_holding_and_errors(franka):
    franka.reset(SCENE, seed=0)
    scope = franka["franka"]
    assert isinstance(scope, ArmScope) and scope.arm is franka.arms["franka"]
    assert scope.holding() is None and franka.holding() is None
    with pytest.raises(KeyError, match="unknown arm 'left'"):
        franka["left"]
    with pytest.raises(ValueError, match="unknown arm 'left'"):
        franka.holding("left")
    with pytest.raises(RuntimeError, match="no execution context"):
        franka.pickup()


def test_session_binds_and_unbinds_a_context(franka):
    with franka.session(physics=False) as ctx:
        assert franka.ctx is ctx
        assert ctx.control_dt == pytest.approx(0.008)
        franka.estop("test")
        assert ctx.is_estopped
        franka.clear_estop()
        assert not ctx.is_estopped
    assert franka.ctx is None


def test_destinations_and_worktop(franka):
    franka.reset(SCENE, seed=0)
    worktop = franka.get_worktop_pose()
    assert worktop.height == pytest.approx(0.10)
    assert franka.grasp_source.list_destinations() == ["yellow_tote_0", "worktop"]


def test_base_class_requires_worktop_and_reset(franka):
    bare = RobotBase(franka.env, franka.arms, grasp_manager=franka.grasp_manager)
    with pytest.raises(NotImplementedError, match="get_worktop_pose"):
        bare.get_worktop_pose()
    with pytest.raises(NotImplementedError, match="reset"):
        bare.reset()
    with pytest.raises(ValueError, match="at least one Arm"):
        RobotBase(franka.env, {}, grasp_manager=franka.grasp_manager)


PAIR = str(Path(__file__).parents[1] / "data" / "recycling_pair.py")


@pytest.mark.parametrize("robot", ["franka", "iiwa14", "ur5e"])
def test_short_recycling_run_on_each_robot(robot, model_source):
    from mj_manipulator.apps.cli import run_scenario

    report = run_scenario(robot, PAIR, "sort_all", physics=True, seed=1, model=model_source)
    assert report.error is None
    assert report.placed == report.total == 2, report.to_text()


def test_result_listeners_hear_every_finished_primitive(franka):
    franka.reset(SCENE, seed=0)
    heard = []

    def broken(result):
        raise RuntimeError("listener bug")

    franka.add_result_listener(broken)
    franka.add_result_listener(heard.append)
    try:
        with franka.session(physics=False):
            assert franka.go_home()
    finally:
        franka.remove_result_listener(broken)
        franka.remove_result_listener(heard.append)
    assert [r.primitive for r in heard] == ["go_home"]
    assert heard[0] is franka.last_result is franka.history[-1]
    franka.remove_result_listener(heard.append)  # removing twice is fine
    with pytest.raises(TypeError, match="listener"):
        franka.add_result_listener("print")


def test_position_base_hook_runs_before_pickup_and_place(franka, monkeypatch):
    from mj_manipulator.skills import primitives
    from mj_manipulator.skills.primitive_types import PrimitiveResult

    calls = []
    monkeypatch.setattr(
        franka, "position_base", lambda *args: calls.append(("hook", *args)), raising=False
    )
    for name in ("pickup", "place"):
        monkeypatch.setattr(
            primitives,
            name,
            lambda robot, target, *, arm, n=name: (
                calls.append((n, target, arm)) or PrimitiveResult(True, n)
            ),
        )
    with franka.session(physics=False) as ctx:
        assert ctx.entities == franka.entities == {}  # a fixed base has no entities
        assert franka.pickup("can") and franka.place("yellow_tote", arm="franka")
    assert calls == [
        ("hook", "pickup", "can", None),
        ("pickup", "can", None),
        ("hook", "place", "yellow_tote", "franka"),
        ("place", "yellow_tote", "franka"),
    ]
    RobotBase.position_base(franka, "pickup", None, None)  # the default does nothing

"""CatalogGraspSource: grasps by instance or type name, honest destinations, placements."""

import mujoco
import numpy as np
import pytest

from mj_manipulator.core.transforms import make_pose
from mj_manipulator.skills.grasp_sources import CatalogGraspSource, Surface
from mj_manipulator.tsr.hands import get_hand
from mj_manipulator.world.environment import Environment


def _floor_spec():
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1])
    return spec


@pytest.fixture
def env():
    env = Environment.from_spec(
        _floor_spec(), objects={"can": 3, "cracker_box": 1}, fixtures={"yellow_tote": [[0.6, 0, 0]]}
    )
    env.activate("can", make_pose(translation=[0.0, 0.0, 0.0]))
    env.activate("can", make_pose(translation=[0.2, 0.1, 0.0]))
    env.activate("cracker_box", make_pose(translation=[-0.3, 0.0, 0.0]))
    return env


@pytest.fixture
def source(env):
    return CatalogGraspSource(
        env, surfaces=[Surface("worktop", make_pose(translation=[0, 0, 0.0]), (0.4, 0.3))]
    )


def test_resolves_instance_and_type_names(source):
    assert source.resolve_objects("can") == ["can_0", "can_1"]
    assert source.resolve_objects("can_1") == ["can_1"]
    assert source.resolve_objects("can_2") == []  # hidden instance
    assert sorted(source.resolve_objects(None)) == ["can_0", "can_1", "cracker_box_0"]
    with pytest.raises(ValueError, match="unknown target 'mug'"):
        source.resolve_objects("mug")
    with pytest.raises(ValueError, match="container"):
        source.resolve_objects("yellow_tote_0")


def test_destinations_are_containers_and_surfaces(source):
    assert source.list_destinations() == ["yellow_tote_0", "worktop"]
    assert "can_0" in source.list_destinations(include_objects=True)


@pytest.mark.parametrize("hand_type", ["franka", "robotiq_2f85"])
def test_can_grasps_put_the_pads_around_the_can(env, source, hand_type):
    hand = get_hand(hand_type)
    rng = np.random.default_rng(0)
    grasps = source.get_grasps("can_1", hand_type)
    assert grasps and {g.object_name for g in grasps} == {"can_1"}
    axis_point = env.get_object_pose("can_1")[:3, 3]
    for g in grasps:
        for _ in range(20):
            T = g.tsr.sample(rng)
            left, right = hand.pad_positions(T)
            mid = 0.5 * (left + right)
            # Pads straddle the can: the midpoint is on its axis, inside its height.
            assert np.linalg.norm(mid[:2] - axis_point[:2]) < 0.034
            assert axis_point[2] - 0.01 <= mid[2] <= axis_point[2] + 0.133


def test_type_name_gives_grasps_for_every_instance(source):
    grasps = source.get_grasps("can", "franka")
    assert {g.object_name for g in grasps} == {"can_0", "can_1"}


def test_drop_zone_keeps_the_object_over_the_opening(env, source):
    rng = np.random.default_rng(1)
    (place,) = source.get_placements("yellow_tote_0", "can_0")
    tote = env.get_object_pose("yellow_tote_0")
    opening = env.object_type("yellow_tote_0").opening
    for _ in range(100):
        T = place.tsr.sample(rng)
        local = np.linalg.inv(tote) @ T
        assert abs(local[0, 3]) <= opening.inner_half_extents[0] - 0.033
        assert abs(local[1, 3]) <= opening.inner_half_extents[1] - 0.033
        assert local[2, 3] > opening.rim_height


def test_surface_placements_and_errors(source):
    (place,) = source.get_placements("worktop", "can_0")
    assert place.kind == "surface"
    with pytest.raises(ValueError, match="not a container"):
        source.get_placements("can_1", "can_0")
    with pytest.raises(ValueError, match="unknown destination 'shelf'"):
        source.get_placements("shelf", "can_0")


def test_destination_names_resolve_to_one_instance(source):
    assert source.resolve_destination(None) == "yellow_tote_0"
    assert source.resolve_destination("yellow_tote") == "yellow_tote_0"
    assert source.resolve_destination("yellow_tote_0") == "yellow_tote_0"
    assert source.resolve_destination("worktop") == "worktop"
    with pytest.raises(ValueError, match="unknown destination 'bin'; destinations: "):
        source.resolve_destination("bin")


def test_no_destination_in_an_empty_scene():
    env = Environment.from_spec(_floor_spec(), objects={"can": 1})
    with pytest.raises(ValueError, match="no destination in the scene"):
        CatalogGraspSource(env).resolve_destination(None)

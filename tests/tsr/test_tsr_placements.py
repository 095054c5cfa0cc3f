"""Placement regions: resting on surfaces, dropping into containers, object → end-effector TSRs."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from mj_manipulator.core.transforms import (
    make_pose,
    pose_from_pos_quat,
    pose_inverse,
    rotation_about,
)
from mj_manipulator.tsr import (
    TSR,
    FrankaHand,
    RestingPose,
    box_resting_poses,
    cylinder_resting_poses,
    drop_zone,
    object_tsr_to_ee_tsr,
    sphere_resting_poses,
    stable_placements,
)

BOX = np.array([0.04, 0.03, 0.02])
CAN_RADIUS, CAN_HEIGHT = 0.033, 0.123
BOX_CORNERS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * BOX


def can_rim_points(n: int = 64) -> np.ndarray:
    """Points on the top and bottom rims of the can, object frame (origin at its centre)."""
    angles = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.stack([CAN_RADIUS * np.cos(angles), CAN_RADIUS * np.sin(angles)], axis=1)
    top = np.hstack([ring, np.full((n, 1), CAN_HEIGHT / 2)])
    return np.vstack([top, top * [1, 1, -1]])


def in_frame(T_world_frame: np.ndarray, T_world_object: np.ndarray, points: np.ndarray):
    """Object points (object frame) expressed in another frame."""
    T = pose_inverse(T_world_frame) @ T_world_object
    return points @ T[:3, :3].T + T[:3, 3]


# ---------------------------------------------------------------------------------- resting poses


def test_box_resting_poses_put_each_face_down():
    poses = box_resting_poses(BOX)
    assert len(poses) == 6
    downs = set()
    for rest in poses:
        corners = BOX_CORNERS @ rest.rotation.T
        assert corners[:, 2].min() == pytest.approx(-rest.height)
        assert np.hypot(corners[:, 0], corners[:, 1]).max() == pytest.approx(rest.radius)
        downs.add(tuple(np.round(rest.rotation.T @ [0, 0, -1]).astype(int)))  # object axis down
    assert downs == {(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)}


def test_cylinder_and_sphere_resting_poses():
    upright, flipped = cylinder_resting_poses(CAN_RADIUS, CAN_HEIGHT)
    np.testing.assert_allclose(upright.rotation, np.eye(3))
    np.testing.assert_allclose(flipped.rotation @ [0, 0, 1], [0, 0, -1], atol=1e-12)
    assert upright.height == pytest.approx(CAN_HEIGHT / 2) and upright.radius == CAN_RADIUS
    (ball,) = sphere_resting_poses(0.05)
    assert ball.height == ball.radius == 0.05
    with pytest.raises(ValueError, match="rotation"):
        RestingPose(2 * np.eye(3), 0.1, 0.1)
    with pytest.raises(ValueError, match="height"):
        RestingPose(np.eye(3), -0.1, 0.1)


# ---------------------------------------------------------------------------------- surfaces


TABLE = make_pose(rotation_about([0, 0, 1], 0.6), [0.6, -0.1, 0.75])
TABLE_HALF = np.array([0.3, 0.2])


class TestStablePlacements:
    def test_sampled_boxes_rest_on_the_surface_inside_the_margin(self):
        margin = 0.02
        tsrs = stable_placements(TABLE, TABLE_HALF, box_resting_poses(BOX), margin=margin)
        assert len(tsrs) == 6
        rng = np.random.default_rng(0)
        for tsr in tsrs:
            for T_world_box in tsr.sample_batch(rng, 50):
                corners = in_frame(TABLE, T_world_box, BOX_CORNERS)
                assert corners[:, 2].min() == pytest.approx(0.0, abs=1e-12)  # resting on it
                assert np.all(np.abs(corners[:, 0]) <= TABLE_HALF[0] - margin + 1e-12)
                assert np.all(np.abs(corners[:, 1]) <= TABLE_HALF[1] - margin + 1e-12)

    def test_yaw_and_position_are_free(self):
        (tsr, _) = stable_placements(TABLE, TABLE_HALF, cylinder_resting_poses(0.03, 0.1))
        poses = tsr.sample_batch(np.random.default_rng(1), 500)
        local = pose_inverse(TABLE) @ poses
        yaw = np.arctan2(local[:, 1, 0], local[:, 0, 0])
        assert yaw.max() - yaw.min() > 6.0
        assert np.ptp(local[:, 0, 3]) > 0.4 and np.ptp(local[:, 1, 3]) > 0.25
        np.testing.assert_allclose(local[:, 2, 2], 1.0)  # upright

    def test_clearance_range_lifts_the_object(self):
        (tsr,) = stable_placements(
            TABLE,
            TABLE_HALF,
            cylinder_resting_poses(CAN_RADIUS, CAN_HEIGHT)[:1],
            clearance=(0.005, 0.01),
        )
        for T in tsr.sample_batch(np.random.default_rng(2), 100):
            bottom = in_frame(TABLE, T, can_rim_points())[:, 2].min()
            assert 0.005 - 1e-12 <= bottom <= 0.01 + 1e-12

    def test_objects_that_do_not_fit_are_skipped(self):
        big = cylinder_resting_poses(0.25, 0.1)
        assert stable_placements(TABLE, TABLE_HALF, big) == []
        # A long box fits lying flat only if its footprint circle fits the narrow side.
        long_box = np.array([0.21, 0.02, 0.02])
        names = [
            r.name for r in box_resting_poses(long_box) if stable_placements(TABLE, TABLE_HALF, r)
        ]
        assert names == ["-x_down", "+x_down"]  # standing on its end

    def test_bad_arguments(self):
        rest = cylinder_resting_poses(0.03, 0.1)
        with pytest.raises(ValueError, match="surface_half_extents"):
            stable_placements(TABLE, [0.3], rest)
        with pytest.raises(ValueError, match="margin"):
            stable_placements(TABLE, TABLE_HALF, rest, margin=-0.1)
        with pytest.raises(ValueError, match="surface_pose"):
            stable_placements(np.eye(3), TABLE_HALF, rest)
        with pytest.raises(TypeError, match="RestingPose"):
            stable_placements(TABLE, TABLE_HALF, [np.eye(3)])


# ---------------------------------------------------------------------------------- containers


TOTE = make_pose(rotation_about([0, 0, 1], -0.9), [-0.4, 0.3, 0.0])
TOTE_INNER = np.array([0.15, 0.1])
TOTE_RIM = 0.12


class TestDropZone:
    def test_released_cans_are_above_the_opening(self):
        (tsr,) = drop_zone(
            TOTE,
            TOTE_INNER,
            TOTE_RIM,
            object_radius=CAN_RADIUS,
            object_bottom=CAN_HEIGHT / 2,
            clearance=(0.02, 0.05),
            margin=0.01,
        )
        for T in tsr.sample_batch(np.random.default_rng(3), 200):
            rim_points = in_frame(TOTE, T, can_rim_points())
            assert np.all(np.abs(rim_points[:, 0]) <= TOTE_INNER[0] - 0.01 + 1e-9)
            assert np.all(np.abs(rim_points[:, 1]) <= TOTE_INNER[1] - 0.01 + 1e-9)
            bottom = rim_points[:, 2].min()
            assert TOTE_RIM + 0.02 - 1e-12 <= bottom <= TOTE_RIM + 0.05 + 1e-12

    def test_lying_object_orientation(self):
        lying = rotation_about([1, 0, 0], np.pi / 2)  # can axis horizontal
        (tsr,) = drop_zone(
            TOTE,
            TOTE_INNER,
            TOTE_RIM,
            object_radius=CAN_HEIGHT / 2 + 1e-3,
            object_bottom=CAN_RADIUS,
            object_rotation=lying,
        )
        T = tsr.sample(4)
        axis = (pose_inverse(TOTE) @ T)[:3, 2]
        assert abs(axis[2]) < 1e-12

    def test_too_wide_objects_get_no_zone(self):
        assert drop_zone(TOTE, TOTE_INNER, TOTE_RIM, object_radius=0.11) == []
        assert drop_zone(TOTE, TOTE_INNER, TOTE_RIM, object_radius=0.095, margin=0.01) == []
        with pytest.raises(ValueError, match="clearance"):
            drop_zone(TOTE, TOTE_INNER, TOTE_RIM, object_radius=0.03, clearance=(0.05, 0.02))

    def test_cans_dropped_from_the_zone_land_inside_a_simulated_tote(self):
        wall, floor = 0.01, 0.01
        spec = mujoco.MjSpec()
        spec.option.timestep = 0.002
        spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2, 2, 0.1])
        tote = spec.worldbody.add_body(name="tote", pos=TOTE[:3, 3].tolist())
        tote.quat = [np.cos(-0.45), 0, 0, np.sin(-0.45)]
        hx, hy = TOTE_INNER + wall
        half_h = TOTE_RIM / 2
        box = mujoco.mjtGeom.mjGEOM_BOX
        tote.add_geom(type=box, size=[hx, hy, floor / 2], pos=[0, 0, floor / 2])
        for sx in (-1, 1):
            tote.add_geom(
                type=box, size=[wall / 2, hy, half_h], pos=[sx * (hx - wall / 2), 0, half_h]
            )
        for sy in (-1, 1):
            tote.add_geom(
                type=box, size=[hx, wall / 2, half_h], pos=[0, sy * (hy - wall / 2), half_h]
            )
        can = spec.worldbody.add_body(name="can")
        can.add_freejoint(name="can_free")
        can.add_geom(
            type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[CAN_RADIUS, CAN_HEIGHT / 2, 0], mass=0.1
        )
        model = spec.compile()
        data = mujoco.MjData(model)
        (tsr,) = drop_zone(
            TOTE,
            TOTE_INNER,
            TOTE_RIM,
            object_radius=CAN_RADIUS,
            object_bottom=CAN_HEIGHT / 2,
            margin=0.005,
        )
        tote_pose = pose_from_pos_quat(TOTE[:3, 3], tote.quat)
        np.testing.assert_allclose(tote_pose, TOTE, atol=1e-9)
        for T in tsr.sample_batch(np.random.default_rng(5), 3):
            mujoco.mj_resetData(model, data)
            data.qpos[:3] = T[:3, 3]
            q = np.zeros(4)
            mujoco.mju_mat2Quat(q, T[:3, :3].ravel())
            data.qpos[3:7] = q
            for _ in range(600):
                mujoco.mj_step(model, data)
            centre = (pose_inverse(TOTE) @ np.append(data.qpos[:3], 1.0))[:3]
            assert np.all(np.abs(centre[:2]) < TOTE_INNER)
            assert floor < centre[2] < TOTE_RIM


# ---------------------------------------------------------------------------------- held objects


class TestObjectToEndEffector:
    def test_end_effector_tsr_carries_the_object_tsr(self):
        rng = np.random.default_rng(6)
        (object_tsr,) = drop_zone(
            TOTE, TOTE_INNER, TOTE_RIM, object_radius=CAN_RADIUS, object_bottom=CAN_HEIGHT / 2
        )
        T_object_ee = make_pose(rotation_about([0, 1, 0], np.pi / 2), [0.04, 0.0, 0.01])
        ee_tsr = object_tsr_to_ee_tsr(object_tsr, T_object_ee)
        for seed in range(5):
            np.testing.assert_allclose(
                ee_tsr.sample(seed), object_tsr.sample(seed) @ T_object_ee, atol=1e-12
            )
        for T_ee in ee_tsr.sample_batch(rng, 20):
            assert object_tsr.contains(T_ee @ pose_inverse(T_object_ee))
        query_object = make_pose(rotation_about([1, 1, 0], 0.4), [0.0, 0.2, 0.5])
        d_object = object_tsr.distance(query_object)[0]
        d_ee = ee_tsr.distance(query_object @ T_object_ee)[0]
        assert d_ee == pytest.approx(d_object)

    def test_franka_side_grasp_then_drop(self):
        hand = FrankaHand()
        template = hand.grasp_cylinder_side(CAN_RADIUS, CAN_HEIGHT)[0]
        T_object_palm = template.in_object_frame().sample(7)  # the grasp actually taken
        (zone,) = drop_zone(
            TOTE,
            TOTE_INNER,
            TOTE_RIM,
            object_radius=CAN_RADIUS,
            object_bottom=CAN_HEIGHT / 2,
            margin=0.005,
        )
        ee_zone = object_tsr_to_ee_tsr(zone, T_object_palm)
        for T_palm in ee_zone.sample_batch(np.random.default_rng(8), 50):
            T_can = T_palm @ pose_inverse(T_object_palm)
            centre = (pose_inverse(TOTE) @ T_can)[:3, 3]
            assert np.all(np.abs(centre[:2]) <= TOTE_INNER - CAN_RADIUS - 0.005 + 1e-9)

    def test_type_errors(self):
        with pytest.raises(TypeError, match="object_tsr"):
            object_tsr_to_ee_tsr(np.eye(4), np.eye(4))
        with pytest.raises(ValueError, match="T_object_ee"):
            object_tsr_to_ee_tsr(TSR(), np.zeros((4, 4)))

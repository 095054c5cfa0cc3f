"""Parallel-jaw grasp templates: geometry of sampled grasps, rejection of wide objects, the hand
registry, hand constants re-measured from Menagerie, and a MuJoCo collision check."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from mj_manipulator.core.transforms import make_pose, pose_inverse, pose_to_pos_quat, rotation_about
from mj_manipulator.grippers import franka, robotiq
from mj_manipulator.tsr import (
    FrankaHand,
    ParallelJawGripper,
    Robotiq2F85,
    Robotiq2F140,
    TSRTemplate,
    get_hand,
    hand_types,
    register_hand,
)

HANDS = ["franka", "robotiq_2f85", "robotiq_2f140"]
CAN_RADIUS, CAN_HEIGHT = 0.033, 0.123
N = 60  # samples per template


def samples_in_object_frame(template: TSRTemplate, n: int = N, seed: int = 0) -> np.ndarray:
    """Palm poses of a template with the object at the identity."""
    return template.in_object_frame().sample_batch(np.random.default_rng(seed), n)


def axes(T: np.ndarray):
    """(position, x, y = opening, z = approach) of a palm pose."""
    return T[:3, 3], T[:3, 0], T[:3, 1], T[:3, 2]


# ---------------------------------------------------------------------------------- cylinders


@pytest.mark.parametrize("hand_type", HANDS)
class TestCylinderGrasps:
    def test_side_grasps_straddle_the_can_from_outside(self, hand_type):
        hand = get_hand(hand_type)
        templates = hand.grasp_cylinder_side(CAN_RADIUS, CAN_HEIGHT)
        assert len(templates) == 2  # both finger orientations
        for template in templates:
            depth = template.info["depth"]
            assert depth >= CAN_RADIUS + hand.palm_clearance
            assert abs(depth - hand.finger_length) <= hand.pad_half_length  # axis on the pads
            for T in samples_in_object_frame(template):
                p, x, y, z = axes(T)
                assert np.hypot(p[0], p[1]) == pytest.approx(depth)  # palm stands off the axis
                assert abs(z[2]) < 1e-12 and abs(abs(x[2]) - 1.0) < 1e-12  # horizontal approach
                np.testing.assert_allclose(p[:2] + depth * z[:2], 0.0, atol=1e-12)  # aims at axis
                assert abs(p[2]) <= CAN_HEIGHT / 2 - hand.pad_width / 2 + 1e-12
                axis_point = np.array([0.0, 0.0, p[2]])
                pads = hand.pad_positions(T)
                sides = (pads - axis_point) @ y
                assert sides[0] > CAN_RADIUS and sides[1] < -CAN_RADIUS  # opposite sides, clear
                np.testing.assert_allclose(np.cross(pads[0] - pads[1], [0, 0, 1])[2], 0, atol=1e-9)

    def test_side_grasps_cover_every_direction_around_the_axis(self, hand_type):
        template = get_hand(hand_type).grasp_cylinder_side(CAN_RADIUS, CAN_HEIGHT)[0]
        T = samples_in_object_frame(template, 400)
        azimuth = np.arctan2(T[:, 1, 3], T[:, 0, 3])
        assert np.histogram(azimuth, bins=8, range=(-np.pi, np.pi))[0].min() > 0

    def test_top_and_bottom_grasps_come_down_and_up_the_axis(self, hand_type):
        hand = get_hand(hand_type)
        for templates, sign in (
            (hand.grasp_cylinder_top(CAN_RADIUS, CAN_HEIGHT), 1.0),
            (hand.grasp_cylinder_bottom(CAN_RADIUS, CAN_HEIGHT), -1.0),
        ):
            assert len(templates) == 1
            lo, hi = templates[0].info["depth_range"]
            for T in samples_in_object_frame(templates[0]):
                p, _, y, z = axes(T)
                np.testing.assert_allclose(z, [0, 0, -sign], atol=1e-12)
                np.testing.assert_allclose(p[:2], 0.0, atol=1e-12)
                assert lo - 1e-12 <= sign * p[2] <= hi + 1e-12
                assert sign * p[2] >= CAN_HEIGHT / 2 + hand.palm_clearance - 1e-12
                pad_height = sign * (p[2] - sign * hand.finger_length)
                assert abs(pad_height) <= CAN_HEIGHT / 2 - hand.pad_half_length + 1e-12
                pads = hand.pad_positions(T)
                assert abs(y[2]) < 1e-12
                assert np.hypot(*pads[0][:2]) > CAN_RADIUS and np.hypot(*pads[1][:2]) > CAN_RADIUS
                assert (pads[0][:2] @ pads[1][:2]) < 0  # opposite sides of the axis

    def test_too_wide_cylinders_get_no_templates(self, hand_type):
        hand = get_hand(hand_type)
        radius = hand.max_aperture / 2  # exactly the open gap: no room to approach
        assert hand.grasp_cylinder_side(radius, 0.1) == []
        assert hand.grasp_cylinder_top(radius, 0.1) == []
        assert hand.grasp_cylinder_bottom(radius, 0.1) == []
        assert hand.grasp_sphere(radius) == []


def test_fat_cylinder_the_pads_cannot_reach_is_rejected():
    hand = ParallelJawGripper(finger_length=0.03, max_aperture=0.2, pad_half_length=0.005)
    assert hand.grasp_cylinder_side(0.06, 0.1) == []  # palm would stop 3.5 cm short of centre
    assert hand.grasp_cylinder_side(0.02, 0.1) != []


def test_explicit_depth_must_keep_the_palm_outside():
    hand = FrankaHand()
    (template, _) = hand.grasp_cylinder_side(0.02, 0.1, depth=0.03)
    assert template.info["depth"] == 0.03
    with pytest.raises(ValueError, match="depth"):
        hand.grasp_cylinder_side(0.02, 0.1, depth=0.021)


# ---------------------------------------------------------------------------------- boxes


BOX = np.array([0.03, 0.025, 0.08])


def check_box_grasp(hand: ParallelJawGripper, template: TSRTemplate, h: np.ndarray) -> None:
    """Approach normal to a face, palm outside it, pads on the squeezed faces from outside."""
    lo, hi = template.info["depth_range"]
    for T in samples_in_object_frame(template):
        p, _, y, z = axes(T)
        a = int(np.argmax(np.abs(z)))  # approach axis
        s = int(np.argmax(np.abs(y)))  # squeeze axis
        third = 3 - a - s
        assert abs(abs(z[a]) - 1) < 1e-12 and abs(abs(y[s]) - 1) < 1e-12
        outward = -np.sign(z[a])  # the face the palm is in front of
        gap = outward * p[a] - h[a]
        assert gap >= hand.palm_clearance - 1e-12
        assert lo - 1e-12 <= outward * p[a] <= hi + 1e-12
        pad_centre = p + hand.finger_length * z
        assert abs(pad_centre[a]) <= h[a] - min(hand.pad_half_length, h[a]) + 1e-12
        assert abs(pad_centre[third]) <= h[third] - hand.pad_width / 2 + 1e-12
        pads = hand.pad_positions(T)
        assert sorted(pads[:, s] * np.sign(y[s]))[0] <= -h[s]
        assert (pads[0, s] - pads[1, s]) * np.sign(y[s]) >= 2 * h[s]


@pytest.mark.parametrize("hand_type", HANDS)
def test_box_grasps_have_the_right_geometry(hand_type):
    hand = get_hand(hand_type)
    groups = {
        "face_x": hand.grasp_box_face_x(BOX),
        "face_y": hand.grasp_box_face_y(BOX),
        "top": hand.grasp_box_top(BOX),
        "bottom": hand.grasp_box_bottom(BOX),
    }
    assert {k: len(v) for k, v in groups.items()} == {
        "face_x": 4,
        "face_y": 4,
        "top": 4,
        "bottom": 4,
    }
    for templates in groups.values():
        for template in templates:
            check_box_grasp(hand, template, BOX)
    approaches = {
        tuple(np.round(samples_in_object_frame(t, 1)[0][:3, 2])) for t in groups["face_x"]
    }
    assert approaches == {(-1.0, 0.0, 0.0), (1.0, 0.0, 0.0)}
    assert all(samples_in_object_frame(t, 1)[0][2, 2] == pytest.approx(-1) for t in groups["top"])


def test_box_squeeze_direction_must_fit():
    hand = FrankaHand()
    h = np.array([0.05, 0.02, 0.1])  # 10 cm along x, 4 cm along y
    assert len(hand.grasp_box_face_x(h)) == 4  # squeezes y: fits
    assert hand.grasp_box_face_y(h) == []  # squeezes x: too wide
    top = hand.grasp_box_top(h)
    assert len(top) == 2 and all("across_y" in t.name for t in top)
    with pytest.raises(ValueError, match="half_extents"):
        hand.grasp_box_top([0.1, 0.1])


# ---------------------------------------------------------------------------------- spheres


@pytest.mark.parametrize("hand_type", HANDS)
def test_sphere_grasps_aim_at_the_centre_within_the_elevation_band(hand_type):
    hand = get_hand(hand_type)
    radius = 0.03
    (template,) = hand.grasp_sphere(radius, elevation=(0.2, 1.2))
    depth = template.info["depth"]
    elevations = []
    for T in samples_in_object_frame(template, 300):
        p, _, _, z = axes(T)
        assert np.linalg.norm(p) == pytest.approx(depth)
        np.testing.assert_allclose(p + depth * z, 0.0, atol=1e-12)
        elevations.append(np.arcsin(-z[2]))
        pads = hand.pad_positions(T)
        assert np.linalg.norm(pads, axis=1).min() > radius
    assert min(elevations) >= 0.2 - 1e-9 and max(elevations) <= 1.2 + 1e-9
    assert max(elevations) - min(elevations) > 0.8
    with pytest.raises(ValueError, match="elevation"):
        hand.grasp_sphere(radius, elevation=(0.0, 2.0))


def test_templates_instantiate_on_a_moved_object():
    hand = FrankaHand()
    T_world_can = make_pose(rotation_about([0, 0, 1], 0.7), [0.5, -0.2, 0.8])
    template = hand.grasp_cylinder_side(CAN_RADIUS, CAN_HEIGHT)[0]
    pose = template.instantiate(T_world_can).sample(np.random.default_rng(0))
    local = pose_inverse(T_world_can) @ pose
    assert np.hypot(local[0, 3], local[1, 3]) == pytest.approx(template.info["depth"])


# ---------------------------------------------------------------------------------- registry


class TestRegistry:
    def test_known_hands(self):
        assert set(HANDS) <= set(hand_types())
        assert isinstance(get_hand("franka"), FrankaHand)
        assert isinstance(get_hand("robotiq_2f85"), Robotiq2F85)
        assert isinstance(get_hand("robotiq_2f140"), Robotiq2F140)
        assert get_hand("robotiq_2f140").max_aperture == pytest.approx(0.140)

    def test_unknown_hand_lists_the_known_keys(self):
        with pytest.raises(ValueError, match="robotiq_2f85"):
            get_hand("barrett")

    def test_overrides_reach_the_constructor(self):
        hand = get_hand("franka", palm_clearance=0.01)
        assert hand.palm_clearance == 0.01
        assert hand.finger_length == FrankaHand.FINGER_LENGTH

    def test_register_custom_hand(self):
        register_hand(
            "test_long_fingers",
            lambda **kw: ParallelJawGripper(finger_length=0.08, max_aperture=0.1, **kw),
        )
        assert get_hand("test_long_fingers").finger_length == 0.08
        with pytest.raises(ValueError, match="already registered"):
            register_hand("test_long_fingers", FrankaHand)
        register_hand("test_long_fingers", FrankaHand, replace=True)
        assert isinstance(get_hand("test_long_fingers"), FrankaHand)
        with pytest.raises(TypeError):
            register_hand("bad", 3)

    def test_constants_come_from_the_grippers_modules(self):
        assert FrankaHand.FINGER_LENGTH == franka.FRANKA_FINGER_LENGTH
        assert FrankaHand.PALM_OFFSET_FROM_MOUNT == franka.FRANKA_PALM_OFFSET_FROM_HAND
        assert Robotiq2F85.MAX_APERTURE == robotiq.ROBOTIQ_2F85_MAX_APERTURE
        assert Robotiq2F85.PALM_OFFSET_FROM_MOUNT == robotiq.ROBOTIQ_2F85_PALM_OFFSET_FROM_MOUNT

    def test_generic_gripper_validation(self):
        with pytest.raises(TypeError, match="finger_length"):
            ParallelJawGripper()
        with pytest.raises(ValueError, match="max_aperture"):
            ParallelJawGripper(finger_length=0.04, max_aperture=-0.1)
        with pytest.raises(TypeError, match="finger_length"):
            ParallelJawGripper(finger_length="long", max_aperture=0.1)


# ---------------------------------------------------------------------------------- MuJoCo


def hand_with_can(hand_xml, mount_body: str, radius: float, height: float):
    """A bare gripper as a mocap body plus a free can at the origin."""
    spec = mujoco.MjSpec.from_file(str(hand_xml))
    spec.body(mount_body).mocap = True
    can = spec.worldbody.add_body(name="can")
    can.add_freejoint(name="can_free")
    can.add_geom(name="can", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[radius, height / 2, 0])
    spec.option.gravity = [0, 0, 0]
    model = spec.compile()
    return model, mujoco.MjData(model)


def place_palm(model, data, hand: ParallelJawGripper, T_world_palm: np.ndarray) -> None:
    pos, quat = pose_to_pos_quat(T_world_palm @ pose_inverse(hand.T_mount_palm()))
    data.mocap_pos[0] = pos
    data.mocap_quat[0] = quat
    mujoco.mj_forward(model, data)


def can_contacts(model, data) -> list[str]:
    """Names of the gripper bodies touching the can."""
    can = model.geom("can").id
    touching = []
    for c in data.contact[: data.ncon]:
        if can in (c.geom1, c.geom2):
            other = c.geom2 if c.geom1 == can else c.geom1
            touching.append(model.body(model.geom_bodyid[other]).name)
    return touching


def probe_hits(model, data, mount_body: str, point_in_mount) -> bool:
    """Whether a 0.5 mm free sphere at a point of the mount frame touches the gripper."""
    adr = model.jnt_qposadr[model.joint("probe_free").id]
    mujoco.mj_forward(model, data)
    R = data.xmat[model.body(mount_body).id].reshape(3, 3)
    data.qpos[adr : adr + 3] = data.xpos[model.body(mount_body).id] + R @ point_in_mount
    data.qpos[adr + 3 : adr + 7] = [1, 0, 0, 0]
    mujoco.mj_forward(model, data)
    probe = model.geom("probe").id
    return any(probe in (c.geom1, c.geom2) for c in data.contact[: data.ncon])


def with_probe(hand_xml):
    spec = mujoco.MjSpec.from_file(str(hand_xml))
    body = spec.worldbody.add_body(name="probe")
    body.add_freejoint(name="probe_free")
    body.add_geom(name="probe", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.0005, 0, 0])
    model = spec.compile()
    return model, mujoco.MjData(model)


def geom_box_in_mount(model, data, geom: str | int, mount_body: str):
    """(lower, upper) corners of a box geom in the mount frame (axis-aligned there)."""
    g = model.geom(geom).id
    b = model.body(mount_body).id
    R_mount = data.xmat[b].reshape(3, 3)
    R = data.geom_xmat[g].reshape(3, 3)
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    world = data.geom_xpos[g] + (corners * model.geom_size[g]) @ R.T
    local = (world - data.xpos[b]) @ R_mount
    return local.min(axis=0), local.max(axis=0)


class TestFrankaHandInMuJoCo:
    def test_constants_match_the_menagerie_model(self, panda_dir):
        model, data = with_probe(panda_dir / "hand.xml")
        data.qpos[model.jnt_qposadr[model.joint("finger_joint1").id]] = 0.04
        data.qpos[model.jnt_qposadr[model.joint("finger_joint2").id]] = 0.04
        mujoco.mj_forward(model, data)
        boxes = [
            g
            for g in range(model.ngeom)
            if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX
            and model.body(model.geom_bodyid[g]).name == "left_finger"
        ]
        # Inner face: the innermost of the finger's pad boxes; pad centre: the largest box.
        inner = min(geom_box_in_mount(model, data, g, "hand")[0][1] for g in boxes)
        assert 2 * inner == pytest.approx(franka.FRANKA_MAX_APERTURE, abs=2e-4)
        main_pad = max(boxes, key=lambda g: np.prod(model.geom_size[g]))
        lo, hi = geom_box_in_mount(model, data, main_pad, "hand")
        palm = franka.FRANKA_PALM_OFFSET_FROM_HAND
        assert 0.5 * (lo[2] + hi[2]) - palm == pytest.approx(franka.FRANKA_FINGER_LENGTH, abs=2e-4)
        assert hi[0] - lo[0] == pytest.approx(franka.FRANKA_PAD_WIDTH, abs=2e-4)
        assert 0.5 * (hi[2] - lo[2]) == pytest.approx(franka.FRANKA_PAD_HALF_LENGTH, abs=2e-4)
        for y in (0.0, 0.02, 0.035):
            assert probe_hits(model, data, "hand", [0, y, palm - 0.001])
            assert not probe_hits(model, data, "hand", [0, y, palm + 0.0015])

    def test_open_hand_at_sampled_grasps_does_not_touch_the_can(self, panda_dir):
        hand = FrankaHand()
        model, data = hand_with_can(panda_dir / "hand.xml", "hand", CAN_RADIUS, CAN_HEIGHT)
        fingers = [model.jnt_qposadr[model.joint(f"finger_joint{i}").id] for i in (1, 2)]
        templates = hand.grasp_cylinder_side(CAN_RADIUS, CAN_HEIGHT)
        templates += hand.grasp_cylinder_top(CAN_RADIUS, CAN_HEIGHT)
        for template in templates:
            for T in samples_in_object_frame(template, 25, seed=1):
                data.qpos[fingers] = 0.04
                place_palm(model, data, hand, T)
                assert can_contacts(model, data) == [], template.name
                data.qpos[fingers] = 0.01  # closing: the pads, not the housing, meet the can
                place_palm(model, data, hand, T)
                touching = set(can_contacts(model, data))
                assert touching == {"left_finger", "right_finger"}, template.name

    def test_pushing_the_palm_into_the_can_hits_the_housing(self, panda_dir):
        hand = FrankaHand()
        model, data = hand_with_can(panda_dir / "hand.xml", "hand", CAN_RADIUS, CAN_HEIGHT)
        template = hand.grasp_cylinder_side(CAN_RADIUS, CAN_HEIGHT)[0]
        T = template.in_object_frame().sample(0)
        gap = template.info["depth"] - CAN_RADIUS
        T_pushed = T @ make_pose(translation=[0, 0, gap + 0.003])
        place_palm(model, data, hand, T_pushed)
        assert "hand" in can_contacts(model, data)


class TestRobotiq2F85InMuJoCo:
    def test_constants_match_the_menagerie_model(self, robotiq_2f85_dir):
        model, data = with_probe(robotiq_2f85_dir / "2f85.xml")
        mujoco.mj_forward(model, data)
        right = geom_box_in_mount(model, data, "right_pad1", "base_mount")
        right2 = geom_box_in_mount(model, data, "right_pad2", "base_mount")
        left = geom_box_in_mount(model, data, "left_pad1", "base_mount")
        assert right[0][0] - left[1][0] == pytest.approx(
            robotiq.ROBOTIQ_2F85_MAX_APERTURE, abs=2e-4
        )
        palm = robotiq.ROBOTIQ_2F85_PALM_OFFSET_FROM_MOUNT
        pad_centre = 0.5 * (right2[0][2] + right[1][2])
        assert pad_centre - palm == pytest.approx(robotiq.ROBOTIQ_2F85_FINGER_LENGTH, abs=5e-4)
        assert right[1][1] - right[0][1] == pytest.approx(robotiq.ROBOTIQ_2F85_PAD_WIDTH, abs=2e-4)
        for x in (0.0, 0.01, 0.03):
            assert probe_hits(model, data, "base_mount", [x, 0.0, palm - 0.001])
        assert not probe_hits(model, data, "base_mount", [0.0, 0.0, palm + 0.0015])

    def test_open_gripper_at_sampled_grasps_does_not_touch_the_can(self, robotiq_2f85_dir):
        hand = Robotiq2F85()
        model, data = hand_with_can(
            robotiq_2f85_dir / "2f85.xml", "base_mount", CAN_RADIUS, CAN_HEIGHT
        )
        templates = hand.grasp_cylinder_side(CAN_RADIUS, CAN_HEIGHT)
        templates += hand.grasp_cylinder_top(CAN_RADIUS, CAN_HEIGHT)
        for template in templates:
            for T in samples_in_object_frame(template, 25, seed=2):
                place_palm(model, data, hand, T)
                assert can_contacts(model, data) == [], template.name
            # Moving the fingers 1 cm inwards (the can 1 cm off-centre) makes a pad touch it.
            T = samples_in_object_frame(template, 1, seed=3)[0]
            shift = hand.max_aperture / 2 - CAN_RADIUS + 0.002
            place_palm(model, data, hand, T @ make_pose(translation=[0, shift, 0]))
            assert any("pad" in name for name in can_contacts(model, data)), template.name

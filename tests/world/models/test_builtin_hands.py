"""The built-in Franka hand and 2F-85 fit the ``franka`` / ``robotiq_2f85`` TSR hand templates.

The same measurements ``tests/tsr/test_tsr_hands.py`` makes on the Menagerie models: palm
plane, pad centre, width, length and aperture against the constants in ``grippers``, and
open hands at sampled template grasps clear of the can, closing hands touching it with the
pads.
"""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np
import pytest

from mj_manipulator.core.transforms import make_pose, pose_inverse, pose_to_pos_quat
from mj_manipulator.grippers import franka, robotiq
from mj_manipulator.tsr import FrankaHand, ParallelJawGripper, Robotiq2F85, TSRTemplate
from mj_manipulator.world.models import BUILTIN_2F85_TRAJECTORY, robotiq_2f85_spec
from mj_manipulator.world.models.panda import LINKS as PANDA_LINKS
from mj_manipulator.world.models.panda import PANDA_PALETTE
from mj_manipulator.world.models.parts import add_chain

CAN_RADIUS, CAN_HEIGHT = 0.033, 0.123


def _hand_spec() -> mujoco.MjSpec:
    """The built-in Panda hand and fingers alone, the hand at the world origin."""
    spec = mujoco.MjSpec()
    hand, left, right = PANDA_LINKS[-3:]
    add_chain(
        spec, spec.worldbody, [replace(hand, pos=(0, 0, 0), quat=(1, 0, 0, 0))], PANDA_PALETTE
    )
    add_chain(spec, spec.worldbody, [left, right], PANDA_PALETTE)
    return spec


def _with_can_and_probe(spec: mujoco.MjSpec, mount: str):
    spec.body(mount).mocap = True
    can = spec.worldbody.add_body(name="can", pos=[1.0, 0.0, 0.0])
    can.add_freejoint(name="can_free")
    can.add_geom(
        name="can", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[CAN_RADIUS, CAN_HEIGHT / 2, 0]
    )
    probe = spec.worldbody.add_body(name="probe", pos=[-1.0, 0.0, 0.0])
    probe.add_freejoint(name="probe_free")
    probe.add_geom(name="probe", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.0005, 0, 0])
    spec.option.gravity = [0, 0, 0]
    model = spec.compile()
    return model, mujoco.MjData(model)


def _box_in_mount(model, data, geom: str | int, mount: str):
    """(lower, upper) corners of a box geom in the mount frame (axis-aligned there)."""
    g, b = model.geom(geom).id, model.body(mount).id
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    world = data.geom_xpos[g] + (corners * model.geom_size[g]) @ data.geom_xmat[g].reshape(3, 3).T
    local = (world - data.xpos[b]) @ data.xmat[b].reshape(3, 3)
    return local.min(axis=0), local.max(axis=0)


def _touching(model, data, geom: str) -> set[str]:
    gid = model.geom(geom).id
    out = set()
    for c in data.contact[: data.ncon]:
        if gid in (c.geom1, c.geom2):
            other = c.geom2 if c.geom1 == gid else c.geom1
            out.add(model.body(model.geom_bodyid[other]).name)
    return out


def _probe_hits(model, data, mount: str, point) -> bool:
    adr = model.jnt_qposadr[model.joint("probe_free").id]
    b = model.body(mount).id
    mujoco.mj_kinematics(model, data)
    data.qpos[adr : adr + 3] = data.xpos[b] + data.xmat[b].reshape(3, 3) @ np.asarray(point)
    data.qpos[adr + 3 : adr + 7] = [1, 0, 0, 0]
    mujoco.mj_forward(model, data)
    return bool(_touching(model, data, "probe"))


def _place_palm(model, data, hand: ParallelJawGripper, T_palm: np.ndarray) -> None:
    pos, quat = pose_to_pos_quat(T_palm @ pose_inverse(hand.T_mount_palm()))
    data.mocap_pos[0], data.mocap_quat[0] = pos, quat
    mujoco.mj_forward(model, data)


def _samples(template: TSRTemplate, n: int, seed: int) -> np.ndarray:
    return template.in_object_frame().sample_batch(np.random.default_rng(seed), n)


class TestFrankaHand:
    def test_palm_pads_and_aperture_match_the_constants(self):
        model, data = _with_can_and_probe(_hand_spec(), "hand")
        for j in ("finger_joint1", "finger_joint2"):
            data.qpos[model.jnt_qposadr[model.joint(j).id]] = 0.04
        mujoco.mj_forward(model, data)
        boxes = [
            g
            for g in range(model.ngeom)
            if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX
            and model.geom_contype[g]
            and model.body(model.geom_bodyid[g]).name == "left_finger"
        ]
        inner = min(_box_in_mount(model, data, g, "hand")[0][1] for g in boxes)
        assert 2 * inner == pytest.approx(franka.FRANKA_MAX_APERTURE, abs=2e-4)
        lo, hi = _box_in_mount(model, data, "left_finger_pad1", "hand")
        palm = franka.FRANKA_PALM_OFFSET_FROM_HAND
        assert 0.5 * (lo[2] + hi[2]) - palm == pytest.approx(franka.FRANKA_FINGER_LENGTH, abs=2e-4)
        assert hi[0] - lo[0] == pytest.approx(franka.FRANKA_PAD_WIDTH, abs=2e-4)
        for y in (0.0, 0.02, 0.035):
            assert _probe_hits(model, data, "hand", [0, y, palm - 0.001])
            assert not _probe_hits(model, data, "hand", [0, y, palm + 0.0015])

    def test_open_hand_clears_the_can_and_closing_meets_it_with_the_fingers(self):
        hand = FrankaHand()
        model, data = _with_can_and_probe(_hand_spec(), "hand")
        fingers = [model.jnt_qposadr[model.joint(f"finger_joint{i}").id] for i in (1, 2)]
        adr = model.jnt_qposadr[model.joint("can_free").id]
        data.qpos[adr : adr + 7] = [0, 0, 0, 1, 0, 0, 0]
        templates = hand.grasp_cylinder_side(CAN_RADIUS, CAN_HEIGHT)
        templates += hand.grasp_cylinder_top(CAN_RADIUS, CAN_HEIGHT)
        for template in templates:
            for T in _samples(template, 20, seed=1):
                data.qpos[fingers] = 0.04
                _place_palm(model, data, hand, T)
                assert _touching(model, data, "can") == set(), template.name
                data.qpos[fingers] = 0.01
                _place_palm(model, data, hand, T)
                assert _touching(model, data, "can") == {"left_finger", "right_finger"}


class TestBuiltin2F85:
    def test_palm_pads_and_aperture_match_the_constants(self):
        model, data = _with_can_and_probe(robotiq_2f85_spec(), "base_mount")
        mujoco.mj_forward(model, data)
        right = _box_in_mount(model, data, "right_pad1", "base_mount")
        right2 = _box_in_mount(model, data, "right_pad2", "base_mount")
        left = _box_in_mount(model, data, "left_pad1", "base_mount")
        assert right[0][0] - left[1][0] == pytest.approx(
            robotiq.ROBOTIQ_2F85_MAX_APERTURE, abs=3e-4
        )
        palm = robotiq.ROBOTIQ_2F85_PALM_OFFSET_FROM_MOUNT
        pad_centre = 0.5 * (right2[0][2] + right[1][2])
        assert pad_centre - palm == pytest.approx(robotiq.ROBOTIQ_2F85_FINGER_LENGTH, abs=5e-4)
        assert right[1][1] - right[0][1] == pytest.approx(robotiq.ROBOTIQ_2F85_PAD_WIDTH, abs=2e-4)
        assert 0.5 * (right[1][2] - right2[0][2]) == pytest.approx(
            robotiq.ROBOTIQ_2F85_PAD_HALF_LENGTH, abs=2e-4
        )
        for x in (0.0, 0.01, 0.03):
            assert _probe_hits(model, data, "base_mount", [x, 0.0, palm - 0.001])
        assert not _probe_hits(model, data, "base_mount", [0.0, 0.0, palm + 0.0015])
        site = model.site("grasp_site").id
        np.testing.assert_allclose(
            data.site_xpos[site], data.xpos[model.body("base_mount").id] + [0, 0, palm]
        )
        # palm frame: z approach, y along the opening (base_mount x)
        np.testing.assert_allclose(data.site_xmat[site].reshape(3, 3)[:, 1], [1, 0, 0], atol=1e-12)

    def test_closing_advances_the_pads_like_the_2f85(self):
        model, data = _with_can_and_probe(robotiq_2f85_spec(), "base_mount")
        mujoco.mj_forward(model, data)
        open_z = _box_in_mount(model, data, "right_pad1", "base_mount")[1][2]
        joints = [
            "right_driver_joint",
            "right_follower_joint",
            "left_driver_joint",
            "left_follower_joint",
        ]
        for j, v in zip(joints, BUILTIN_2F85_TRAJECTORY[-1, 1:], strict=True):
            data.qpos[model.jnt_qposadr[model.joint(j).id]] = v
        mujoco.mj_forward(model, data)
        right = _box_in_mount(model, data, "right_pad1", "base_mount")
        left = _box_in_mount(model, data, "left_pad1", "base_mount")
        assert 0.0 < right[0][0] - left[1][0] < 0.002  # closed: the pads (nearly) meet
        assert right[1][2] - open_z == pytest.approx(
            robotiq.ROBOTIQ_2F85_PAD_FORWARD_TRAVEL, abs=1e-3
        )

    def test_open_gripper_clears_the_can_at_sampled_grasps(self):
        hand = Robotiq2F85()
        model, data = _with_can_and_probe(robotiq_2f85_spec(), "base_mount")
        adr = model.jnt_qposadr[model.joint("can_free").id]
        data.qpos[adr : adr + 7] = [0, 0, 0, 1, 0, 0, 0]
        templates = hand.grasp_cylinder_side(CAN_RADIUS, CAN_HEIGHT)
        templates += hand.grasp_cylinder_top(CAN_RADIUS, CAN_HEIGHT)
        for template in templates:
            for T in _samples(template, 20, seed=2):
                _place_palm(model, data, hand, T)
                assert _touching(model, data, "can") == set(), template.name
            T = _samples(template, 1, seed=3)[0]
            shift = hand.max_aperture / 2 - CAN_RADIUS + 0.002
            _place_palm(model, data, hand, T @ make_pose(translation=[0, shift, 0]))
            assert any("pad" in n for n in _touching(model, data, "can")), template.name

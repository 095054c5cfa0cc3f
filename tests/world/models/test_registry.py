"""Built-in models: registry, the names the library resolves, keyframes, scenes, geom layout."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from mj_manipulator.arms.franka import (
    FRANKA_ACTUATOR_NAMES,
    FRANKA_HOME,
    FRANKA_JOINT_NAMES,
    add_franka_gravcomp,
)
from mj_manipulator.arms.iiwa14 import (
    IIWA14_ACTUATOR_NAMES,
    IIWA14_HOME,
    IIWA14_JOINT_NAMES,
    add_iiwa14_gravcomp,
)
from mj_manipulator.arms.ur5e import (
    UR5E_ACTUATOR_NAMES,
    UR5E_HOME,
    UR5E_JOINT_NAMES,
    add_ur5e_gravcomp,
)
from mj_manipulator.world.models import (
    attach_builtin_2f85,
    builtin_model_names,
    builtin_model_spec,
    builtin_scene_spec,
)
from mj_manipulator.world.models.parts import COLLISION_GROUP, VISUAL_GROUP, quat_about

ARMS = {
    "franka_emika_panda": (
        FRANKA_JOINT_NAMES,
        (*FRANKA_ACTUATOR_NAMES, "actuator8"),
        ("link0", *(f"link{i}" for i in range(1, 8)), "hand", "left_finger", "right_finger"),
        FRANKA_HOME,
    ),
    "kuka_iiwa_14": (
        IIWA14_JOINT_NAMES,
        IIWA14_ACTUATOR_NAMES,
        ("base", *(f"link{i}" for i in range(1, 8))),
        IIWA14_HOME,
    ),
    "universal_robots_ur5e": (
        UR5E_JOINT_NAMES,
        UR5E_ACTUATOR_NAMES,
        (
            "base",
            "shoulder_link",
            "upper_arm_link",
            "forearm_link",
            "wrist_1_link",
            "wrist_2_link",
            "wrist_3_link",
        ),
        UR5E_HOME,
    ),
}


def _names(model: mujoco.MjModel, obj: mujoco.mjtObj, count: int) -> set[str]:
    return {mujoco.mj_id2name(model, obj, i) for i in range(count)}


def test_registry_lists_the_menagerie_folder_names():
    assert builtin_model_names() == (
        "franka_emika_panda",
        "kuka_iiwa_14",
        "universal_robots_ur5e",
        "robotiq_2f85",
    )
    with pytest.raises(ValueError, match="built-in models"):
        builtin_model_spec("franka")
    with pytest.raises(ValueError, match="built-in models"):
        builtin_scene_spec(None)  # type: ignore[arg-type]


def test_every_call_returns_a_fresh_spec():
    a, b = builtin_model_spec("kuka_iiwa_14"), builtin_model_spec("kuka_iiwa_14")
    assert a is not b
    a.body("link7").add_site(name="extra")
    assert b.site("extra") is None


@pytest.mark.parametrize("name", list(ARMS))
def test_arm_names_and_home_keyframe(name):
    joints, actuators, bodies, home = ARMS[name]
    model = builtin_model_spec(name).compile()
    assert set(joints) <= _names(model, mujoco.mjtObj.mjOBJ_JOINT, model.njnt)
    assert [model.actuator(i).name for i in range(model.nu)] == list(actuators)
    assert set(bodies) <= _names(model, mujoco.mjtObj.mjOBJ_BODY, model.nbody)
    key = model.key("home")
    np.testing.assert_array_equal(key.qpos[: len(home)], home)
    np.testing.assert_array_equal(key.ctrl[: len(home)], home)
    if name != "franka_emika_panda":  # the Panda gets its grasp site from add_franka_ee_site
        assert model.site("attachment_site").bodyid == model.body(bodies[-1]).id


def test_panda_hand_drive_has_the_menagerie_tendon_and_coupling():
    model = builtin_model_spec("franka_emika_panda").compile()
    assert model.nsite == 0  # like the Menagerie: setups call add_franka_ee_site
    act = model.actuator("actuator8")
    assert model.actuator_trntype[act.id] == mujoco.mjtTrn.mjTRN_TENDON
    assert model.tendon(model.actuator_trnid[act.id, 0]).name == "split"
    np.testing.assert_array_equal(model.key("home").ctrl[7], 255.0)
    assert model.eq_type[0] == mujoco.mjtEq.mjEQ_JOINT


def test_scene_has_floor_lights_sky_and_ground():
    for name in builtin_model_names():
        model = builtin_scene_spec(name).compile()
        floor = model.geom("floor")
        assert model.geom_type[floor.id] == mujoco.mjtGeom.mjGEOM_PLANE
        assert model.nlight >= 2 and model.ntex == 2
        assert model.mat_texid[model.material("groundplane").id].max() >= 0


@pytest.mark.parametrize("name", builtin_model_names())
def test_geoms_are_primitives_split_into_collision_and_visual_groups(name):
    model = builtin_model_spec(name).compile()
    primitives = {
        int(t)
        for t in (
            mujoco.mjtGeom.mjGEOM_SPHERE,
            mujoco.mjtGeom.mjGEOM_CAPSULE,
            mujoco.mjtGeom.mjGEOM_CYLINDER,
            mujoco.mjtGeom.mjGEOM_BOX,
        )
    }
    assert model.nmesh == 0
    groups = set()
    for g in range(model.ngeom):
        assert int(model.geom_type[g]) in primitives
        collides = bool(model.geom_contype[g] or model.geom_conaffinity[g])
        groups.add((int(model.geom_group[g]), collides))
        if not collides:
            assert model.geom_rgba[g][3] == 1.0
    assert groups == {(COLLISION_GROUP, True), (VISUAL_GROUP, False)}


def test_quarter_turns_have_exact_entries():
    assert quat_about("x", -90) == (math.sqrt(0.5), -math.sqrt(0.5), 0.0, 0.0)
    assert quat_about("z", 180) == (0.0, 0.0, 0.0, 1.0)
    assert quat_about("y", 0) == (1.0, 0.0, 0.0, 0.0)
    w, _, _, z = quat_about("z", -45)
    assert (w, z) == pytest.approx((math.cos(math.pi / 8), -math.sin(math.pi / 8)))


def test_gripper_attaches_at_a_flange_site_with_a_prefix():
    arm = builtin_model_spec("kuka_iiwa_14")
    site = attach_builtin_2f85(arm, "attachment_site", prefix="left/")
    assert site == "left/grasp_site"
    model = arm.compile()
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC and model.opt.impratio == 10.0
    assert model.body("left/base_mount").parentid == model.body("link7").id
    assert model.actuator("left/fingers_actuator").id == 7
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    flange, grasp = model.site("attachment_site").id, model.site(site).id
    # the palm is 0.1008 m out along the flange z (7 mm mount offset + 93.8 mm)
    offset = data.site_xmat[flange].reshape(3, 3).T @ (
        data.site_xpos[grasp] - data.site_xpos[flange]
    )
    np.testing.assert_allclose(offset, [0.0, 0.0, 0.1008], atol=1e-12)
    with pytest.raises(ValueError, match="flange_site"):
        attach_builtin_2f85(builtin_model_spec("kuka_iiwa_14"), "flange")


def test_gravity_compensation_helpers_walk_the_builtin_body_trees():
    assert add_franka_gravcomp(builtin_scene_spec("franka_emika_panda")) == 11
    assert add_ur5e_gravcomp(builtin_scene_spec("universal_robots_ur5e")) == 7
    spec = builtin_scene_spec("kuka_iiwa_14")
    attach_builtin_2f85(spec, "attachment_site")
    assert add_iiwa14_gravcomp(spec) == 8 + 8  # base, 7 links, 8 gripper bodies
    model = spec.compile()
    assert (model.body_gravcomp[1:] == 1.0).all()

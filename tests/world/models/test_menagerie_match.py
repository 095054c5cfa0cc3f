"""Built-in models against the Menagerie ones (skipped without MENAGERIE_ROOT).

Kinematics to 1e-6 m / 1e-6 rad at 1000 random configurations, identical joint, actuator,
inertia and keyframe data, collision primitives that cover the Menagerie link meshes, and
the gripper's pad path.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from mj_manipulator.core.transforms import rotation_log
from mj_manipulator.grippers._robotiq_2f85_trajectory import (
    ROBOTIQ_2F85_TRAJECTORY,
    ROBOTIQ_2F85_TRAJECTORY_JOINTS,
)
from mj_manipulator.world.models import (
    BUILTIN_2F85_TRAJECTORY,
    BUILTIN_2F85_TRAJECTORY_JOINTS,
    builtin_model_spec,
)
from mj_manipulator.world.models.envelope import collidable_mesh_spec, compare_body, compare_posed

#: Every test here compares against the Menagerie models (deselected where they are absent).
pytestmark = pytest.mark.menagerie()

#: (fixture, Menagerie file, built-in name, bodies whose frames are compared, mesh group).
ROBOTS = {
    "panda": ("panda_dir", "panda.xml", "franka_emika_panda", ("link7", "hand"), 3),
    "iiwa14": ("iiwa14_dir", "iiwa14.xml", "kuka_iiwa_14", ("link7",), 2),
    "ur5e": ("ur5e_dir", "ur5e.xml", "universal_robots_ur5e", ("wrist_3_link",), 2),
}
#: Links whose envelope is compared (the Menagerie collision meshes of the Panda; the visual
#: meshes of the iiwa and UR5e, which the Menagerie collides through coarse primitives).
LINKS = {
    "panda": [*(f"link{i}" for i in range(8)), "hand", "left_finger", "right_finger"],
    "iiwa14": ["base", *(f"link{i}" for i in range(1, 8))],
    "ur5e": [
        "base",
        "shoulder_link",
        "upper_arm_link",
        "forearm_link",
        "wrist_1_link",
        "wrist_2_link",
        "wrist_3_link",
    ],
}


def _pair(request, robot: str) -> tuple[mujoco.MjSpec, mujoco.MjModel, mujoco.MjModel]:
    fixture, filename, name, _, _ = ROBOTS[robot]
    folder = request.getfixturevalue(fixture)
    reference = mujoco.MjSpec.from_file(str(folder / filename))
    return reference, reference.compile(), builtin_model_spec(name).compile()


def _poses(model: mujoco.MjModel, data: mujoco.MjData, bodies, sites):
    ids = [model.body(b).id for b in bodies]
    sids = [model.site(s).id for s in sites]
    pos = [data.xpos[i] for i in ids] + [data.site_xpos[i] for i in sids]
    rot = [data.xmat[i] for i in ids] + [data.site_xmat[i] for i in sids]
    return np.array(pos), np.array(rot).reshape(-1, 3, 3)


@pytest.mark.parametrize("robot", list(ROBOTS))
def test_forward_kinematics_match_at_random_configurations(request, robot):
    _, reference, mine = _pair(request, robot)
    bodies = ROBOTS[robot][3]
    sites = [] if robot == "panda" else ["attachment_site"]
    assert mine.njnt == reference.njnt
    d_ref, d_mine = mujoco.MjData(reference), mujoco.MjData(mine)
    lo, hi = reference.jnt_range.T
    worst_p = worst_r = 0.0
    for q in np.random.default_rng(0).uniform(lo, hi, size=(1000, reference.njnt)):
        d_ref.qpos[:] = q
        d_mine.qpos[:] = q
        mujoco.mj_kinematics(reference, d_ref)
        mujoco.mj_kinematics(mine, d_mine)
        p_ref, r_ref = _poses(reference, d_ref, bodies, sites)
        p_mine, r_mine = _poses(mine, d_mine, bodies, sites)
        worst_p = max(worst_p, float(np.abs(p_ref - p_mine).max()))
        for a, b in zip(r_ref, r_mine, strict=True):
            worst_r = max(worst_r, float(np.linalg.norm(rotation_log(a.T @ b))))
    assert worst_p <= 1e-6 and worst_r <= 1e-6, (worst_p, worst_r)


@pytest.mark.parametrize("robot", list(ROBOTS))
def test_joints_actuators_inertias_and_keyframes_match(request, robot):
    _, ref, mine = _pair(request, robot)
    for j in range(ref.njnt):
        name = ref.joint(j).name
        k = mine.joint(name).id
        assert mine.jnt_type[k] == ref.jnt_type[j], name
        np.testing.assert_allclose(mine.jnt_range[k], ref.jnt_range[j], err_msg=name)
        assert mine.jnt_actfrclimited[k] == ref.jnt_actfrclimited[j], name
        np.testing.assert_allclose(mine.jnt_actfrcrange[k], ref.jnt_actfrcrange[j], err_msg=name)
        assert mine.jnt_stiffness[k] == pytest.approx(ref.jnt_stiffness[j]), name
        for field in ("dof_armature", "dof_damping", "dof_frictionloss"):
            got = getattr(mine, field)[mine.jnt_dofadr[k]]
            assert got == pytest.approx(getattr(ref, field)[ref.jnt_dofadr[j]]), (name, field)
    assert [mine.actuator(i).name for i in range(mine.nu)] == [
        ref.actuator(i).name for i in range(ref.nu)
    ]
    for field in ("actuator_gainprm", "actuator_biasprm", "actuator_ctrlrange"):
        np.testing.assert_allclose(getattr(mine, field), getattr(ref, field), err_msg=field)
    np.testing.assert_array_equal(mine.actuator_forcelimited, ref.actuator_forcelimited)
    np.testing.assert_allclose(mine.actuator_forcerange, ref.actuator_forcerange)
    for b in range(1, ref.nbody):
        name = ref.body(b).name
        k = mine.body(name).id
        assert mine.body_mass[k] == pytest.approx(ref.body_mass[b]), name
        np.testing.assert_allclose(mine.body_ipos[k], ref.body_ipos[b], atol=1e-12)
        np.testing.assert_allclose(mine.body_inertia[k], ref.body_inertia[b], rtol=1e-9)
    np.testing.assert_allclose(mine.key_qpos, ref.key_qpos)
    np.testing.assert_allclose(mine.key_ctrl, ref.key_ctrl)


@pytest.mark.parametrize("robot", list(ROBOTS))
def test_collision_primitives_cover_the_menagerie_link_meshes(request, robot):
    reference_spec, _, mine = _pair(request, robot)
    group = ROBOTS[robot][4]
    reference = collidable_mesh_spec(reference_spec, (group,)).compile()
    for link in LINKS[robot]:
        result = compare_body(reference, mine, link, reference_groups=(group,), samples=5_000)
        assert result.coverage >= 0.99, (link, result)
        assert result.excess_ratio <= 0.8, (link, result)


def _pad_centres(model, data, table, joints, prefix=""):
    """Pad-box centres (right, left) in the mount frame along a kinematic table."""
    adrs = [model.jnt_qposadr[model.joint(prefix + j).id] for j in joints]
    mount = model.body(prefix + "base_mount").id
    out = []
    for row in table:
        data.qpos[adrs] = row[1:]
        mujoco.mj_kinematics(model, data)
        R, p = data.xmat[mount].reshape(3, 3), data.xpos[mount]
        out.append([
            R.T @ (0.5 * (data.geom_xpos[model.geom(f"{s}_pad1").id]
                          + data.geom_xpos[model.geom(f"{s}_pad2").id]) - p)
            for s in ("right", "left")
        ])  # fmt: skip
    return np.array(out)


def test_gripper_pads_follow_the_menagerie_pad_path(robotiq_2f85_dir):
    ref = mujoco.MjModel.from_xml_path(str(robotiq_2f85_dir / "2f85.xml"))
    mine = builtin_model_spec("robotiq_2f85").compile()
    fractions = np.linspace(0.0, 1.0, 21)
    ref_table = np.array([
        [f, *(np.interp(f, ROBOTIQ_2F85_TRAJECTORY[:, 0], ROBOTIQ_2F85_TRAJECTORY[:, 1 + i])
              for i in range(len(ROBOTIQ_2F85_TRAJECTORY_JOINTS)))]
        for f in fractions
    ])  # fmt: skip
    ours = np.array([
        [f, *(np.interp(f, BUILTIN_2F85_TRAJECTORY[:, 0], BUILTIN_2F85_TRAJECTORY[:, 1 + i])
              for i in range(len(BUILTIN_2F85_TRAJECTORY_JOINTS)))]
        for f in fractions
    ])  # fmt: skip
    a = _pad_centres(ref, mujoco.MjData(ref), ref_table, ROBOTIQ_2F85_TRAJECTORY_JOINTS)
    b = _pad_centres(mine, mujoco.MjData(mine), ours, BUILTIN_2F85_TRAJECTORY_JOINTS)
    # same path to 0.5 mm at the open end, within 2 mm along the stroke (the Menagerie
    # closes slightly faster in the middle of its ramp)
    np.testing.assert_allclose(a[0], b[0], atol=5e-4)
    np.testing.assert_allclose(a[-1], b[-1], atol=5e-4)
    assert np.abs(a - b).max() < 2e-3
    assert mine.body_mass.sum() == pytest.approx(ref.body_mass.sum(), rel=1e-4)


def _pose(model, data, table, joints, fraction):
    for i, joint in enumerate(joints):
        adr = model.jnt_qposadr[model.joint(joint).id]
        data.qpos[adr] = np.interp(fraction, table[:, 0], table[:, 1 + i])
    mujoco.mj_kinematics(model, data)


def test_gripper_primitives_cover_the_menagerie_linkage_through_the_stroke(robotiq_2f85_dir):
    spec = mujoco.MjSpec.from_file(str(robotiq_2f85_dir / "2f85.xml"))
    ref = collidable_mesh_spec(spec, (3,)).compile()
    mine = builtin_model_spec("robotiq_2f85").compile()
    d_ref, d_mine = mujoco.MjData(ref), mujoco.MjData(mine)
    real = ("driver", "coupler", "spring_link", "follower")
    groups = [(["base_mount", "base"], ["base_mount", "base"])] + [
        ([f"{s}_{p}" for p in real], [f"{s}_{p}" for p in ("driver", "follower", "pad")])
        for s in ("left", "right")
    ]
    for fraction in (0.0, 0.5, 1.0):
        _pose(ref, d_ref, ROBOTIQ_2F85_TRAJECTORY, ROBOTIQ_2F85_TRAJECTORY_JOINTS, fraction)
        _pose(mine, d_mine, BUILTIN_2F85_TRAJECTORY, BUILTIN_2F85_TRAJECTORY_JOINTS, fraction)
        for ref_bodies, my_bodies in groups:
            result = compare_posed(
                (ref, d_ref), (mine, d_mine), ref_bodies, my_bodies,
                reference_groups=(3,), samples=5_000,
            )  # fmt: skip
            assert result.coverage >= 0.99, (fraction, result)

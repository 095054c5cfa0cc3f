"""Robot factories and model helpers: Arms, IK modes, prefixes, sites, gravcomp, grip force."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from helpers import RobotModel
from mj_manipulator.arms import (
    FRANKA_HOME,
    GEN3_HOME,
    IIWA14_HOME,
    UR5E_HOME,
    UR5E_JOINT_NAMES,
    XARM7_HOME,
    KinematicsNotDecomposableError,
    MuJoCoEAIKSolver,
    NumericalIKSolver,
    add_franka_ee_site,
    add_franka_finger_exclude,
    add_franka_gravcomp,
    add_franka_pad_friction,
    add_iiwa14_ee_site,
    add_iiwa14_gravcomp,
    add_ur5e_gravcomp,
    create_franka_arm,
    create_gen3_arm,
    create_iiwa14_arm,
    create_ur5e_arm,
    create_xarm7_arm,
    fix_franka_grip_force,
)
from mj_manipulator.arms.franka import (
    FRANKA_VELOCITY_LIMITS,
    FRANKA_WRIST_SERVO_KD,
    set_franka_wrist_damping,
)
from mj_manipulator.grippers.franka import FRANKA_FINGER_LENGTH, FRANKA_PALM_OFFSET_FROM_HAND
from mj_manipulator.model.arm import Arm
from mj_manipulator.world.environment import Environment


def _panda_spec(panda, with_site=True):
    spec = panda.spec()
    if with_site:
        add_franka_ee_site(spec)
    return spec


def _round_trip(arm, q):
    target = arm.forward_kinematics(q)
    sols = arm.inverse_kinematics(target, q_init=q)
    assert sols, "no IK solution for a reachable pose"
    T = arm.forward_kinematics(sols[0])
    assert np.linalg.norm(T[:3, 3] - target[:3, 3]) < 1e-6
    return sols


# ---------------------------------------------------------------------- factories
@pytest.mark.parametrize(
    "name,entry,home",
    [
        ("universal_robots_ur5e", "ur5e", UR5E_HOME),
        ("franka_emika_panda", "panda", FRANKA_HOME),
        ("kuka_iiwa_14", "iiwa14", IIWA14_HOME),
    ],
)
def test_home_matches_menagerie_keyframe(model_source, name, entry, home):
    model = RobotModel(name, model_source).model(entry)
    np.testing.assert_allclose(model.key("home").qpos[: len(home)], home)


@pytest.mark.parametrize(
    "fixture,file,home",
    [
        pytest.param("gen3_dir", "gen3.xml", GEN3_HOME, marks=pytest.mark.menagerie("kinova_gen3")),
        pytest.param(
            "xarm7_dir", "xarm7.xml", XARM7_HOME, marks=pytest.mark.menagerie("ufactory_xarm7")
        ),
    ],
)
def test_home_matches_menagerie_keyframe_without_builtin(request, fixture, file, home):
    model = mujoco.MjModel.from_xml_path(str(request.getfixturevalue(fixture) / file))
    np.testing.assert_allclose(model.key("home").qpos[: len(home)], home)


class TestUR5eFactory:
    def test_creates_arm_with_analytic_ik(self, ur5e):
        arm = create_ur5e_arm(Environment(ur5e.spec()))
        assert isinstance(arm, Arm) and arm.dof == 6 and arm.name == "ur5e"
        assert arm.config.joint_names == list(UR5E_JOINT_NAMES)
        assert len(arm.actuator_ids) == 6
        assert isinstance(arm.ik_solver, MuJoCoEAIKSolver)
        np.testing.assert_allclose(arm.config.home, UR5E_HOME)
        np.testing.assert_allclose(arm.config.kinematic_limits.velocity, np.pi / 2)
        _round_trip(arm, UR5E_HOME + 0.1)

    def test_unknown_site_is_a_clear_error(self, ur5e):
        with pytest.raises(ValueError, match="no site named 'nope'"):
            create_ur5e_arm(Environment(ur5e.spec()), ee_site="nope")


class TestFrankaFactory:
    def test_creates_arm_after_adding_the_site(self, panda):
        arm = create_franka_arm(Environment(_panda_spec(panda)))
        assert arm.dof == 7 and arm.config.ee_site == "grasp_site"
        assert isinstance(arm.ik_solver, MuJoCoEAIKSolver)
        assert arm.ik_solver.fixed_joint_index == 6
        np.testing.assert_allclose(arm.config.kinematic_limits.velocity, FRANKA_VELOCITY_LIMITS)
        q = FRANKA_HOME + np.array([0.1, 0.2, -0.1, 0.3, 0.1, -0.2, 0.3])
        for s in _round_trip(arm, q)[:5]:
            assert arm.within_limits(s)

    def test_without_site_fails_clearly(self, panda):
        with pytest.raises(ValueError, match="add_franka_ee_site"):
            create_franka_arm(Environment(_panda_spec(panda, with_site=False)))

    def test_site_sits_on_the_palm(self, panda):
        env = Environment(_panda_spec(panda))
        model = env.model
        sid = model.site("grasp_site").id
        assert model.site_bodyid[sid] == model.body("hand").id
        np.testing.assert_allclose(model.site_pos[sid], [0, 0, FRANKA_PALM_OFFSET_FROM_HAND])
        np.testing.assert_allclose(model.site_quat[sid], [1, 0, 0, 0])
        # z is the approach axis and y the opening axis: the fingers lie ahead of the site
        # along z and on opposite sides along y
        d = env.data
        R = d.site_xmat[sid].reshape(3, 3)
        left = R.T @ (d.xpos[model.body("left_finger").id] - d.site_xpos[sid])
        right = R.T @ (d.xpos[model.body("right_finger").id] - d.site_xpos[sid])
        assert left[2] < 0 < FRANKA_FINGER_LENGTH  # finger bodies start behind the palm
        np.testing.assert_allclose(left[[0, 2]], right[[0, 2]], atol=1e-9)

    def test_site_helper_errors(self, panda):
        spec = _panda_spec(panda)
        with pytest.raises(ValueError, match="already has a site"):
            add_franka_ee_site(spec)
        with pytest.raises(ValueError, match="no body named 'left/hand'"):
            add_franka_ee_site(spec, site_name="other", prefix="left/")


class TestIIWA14Factory:
    def test_creates_arm(self, iiwa14):
        arm = create_iiwa14_arm(Environment(iiwa14.spec()))
        assert arm.dof == 7 and arm.config.ee_site == "attachment_site"
        assert arm.ik_solver.fixed_joint_index == 4
        _round_trip(arm, IIWA14_HOME + 0.2)

    def test_ee_site_offset_along_flange_z(self, iiwa14):
        spec = iiwa14.spec()
        add_iiwa14_ee_site(spec, offset=0.15)
        env = Environment(spec)
        arm = create_iiwa14_arm(env, ee_site="grasp_site")
        model, data = env.model, env.data
        sid, flange = model.site("grasp_site").id, model.site("attachment_site").id
        assert model.site_bodyid[sid] == model.body("link7").id
        z = data.site_xmat[flange].reshape(3, 3)[:, 2]
        np.testing.assert_allclose(
            data.site_xpos[sid] - data.site_xpos[flange], 0.15 * z, atol=1e-12
        )
        _round_trip(arm, IIWA14_HOME - 0.2)


class TestFallbackFactories:
    def test_gen3_auto_is_numerical(self, gen3_dir):
        arm = create_gen3_arm(Environment(gen3_dir / "scene.xml"))
        assert isinstance(arm.ik_solver, NumericalIKSolver)
        _round_trip(arm, np.array([0.1, 0.4, 0.2, 1.5, -0.1, 0.7, 0.3]))

    def test_gen3_eaik_refuses(self, gen3_dir):
        with pytest.raises(KinematicsNotDecomposableError):
            create_gen3_arm(Environment(gen3_dir / "scene.xml"), with_ik="eaik")

    def test_xarm7_auto_is_analytic_numerical_on_request(self, xarm7_dir):
        env = Environment(xarm7_dir / "scene.xml")
        assert isinstance(create_xarm7_arm(env).ik_solver, MuJoCoEAIKSolver)
        arm = create_xarm7_arm(env, with_ik="numerical")
        assert isinstance(arm.ik_solver, NumericalIKSolver)
        _round_trip(arm, np.array([0.2, -0.2, 0.1, 1.0, 0.1, 1.1, 0.2]))


class TestWithIkModes:
    @pytest.mark.parametrize("mode", ["none", False, None])
    def test_none(self, ur5e, mode):
        arm = create_ur5e_arm(Environment(ur5e.spec()), with_ik=mode)
        assert arm.ik_solver is None
        with pytest.raises(RuntimeError, match="no IK solver"):
            arm.inverse_kinematics(arm.get_ee_pose())

    @pytest.mark.parametrize(
        "mode,cls",
        [(True, MuJoCoEAIKSolver), ("eaik", MuJoCoEAIKSolver), ("numerical", NumericalIKSolver)],
    )
    def test_solver_kinds(self, ur5e, mode, cls):
        arm = create_ur5e_arm(Environment(ur5e.spec()), with_ik=mode)
        assert isinstance(arm.ik_solver, cls)
        _round_trip(arm, UR5E_HOME + 0.1)

    def test_bad_modes(self, ur5e):
        env = Environment(ur5e.spec())
        with pytest.raises(ValueError, match="with_ik"):
            create_ur5e_arm(env, with_ik="analytic")
        with pytest.raises(TypeError, match="with_ik"):
            create_ur5e_arm(env, with_ik=3)

    def test_ik_kwargs_reach_the_solver(self, iiwa14):
        env = Environment(iiwa14.spec())
        arm = create_iiwa14_arm(env, ik_kwargs={"n_lock_samples": 8})
        assert arm.ik_solver.n_lock_samples == 8


class TestPrefix:
    @pytest.mark.filterwarnings("ignore:Attach conflict")  # child <option> is not merged
    def test_attached_ur5e_on_an_offset_mount(self, ur5e):
        world = mujoco.MjSpec()
        mount = world.worldbody.add_body(name="mount", pos=[0.5, -0.3, 0.7])
        mount.quat = [np.cos(0.3), 0.0, np.sin(0.3), 0.0]
        frame = mount.add_frame()
        child = ur5e.spec("ur5e")
        world.attach(child, prefix="left/", frame=frame)
        env = Environment(world)
        arm = create_ur5e_arm(env, prefix="left/")
        assert arm.name == "left"
        assert arm.config.joint_names[0] == "left/shoulder_pan_joint"
        assert len(arm.actuator_ids) == 6
        sols = _round_trip(arm, np.array([0.4, -1.1, 1.2, -0.3, 0.9, 0.2]))
        assert len(sols) == 8  # one per IK branch (aliases=True would list 256)

    def test_wrong_prefix(self, ur5e):
        with pytest.raises(ValueError, match="no joint named 'right/shoulder_pan_joint'"):
            create_ur5e_arm(Environment(ur5e.spec()), prefix="right/")


# ---------------------------------------------------------------------- model helpers
class TestModelHelpers:
    @pytest.mark.parametrize(
        "name,helper,root",
        [
            ("universal_robots_ur5e", add_ur5e_gravcomp, "base"),
            ("franka_emika_panda", add_franka_gravcomp, "link0"),
            ("kuka_iiwa_14", add_iiwa14_gravcomp, "base"),
        ],
    )
    def test_gravcomp_covers_the_subtree(self, model_source, name, helper, root):
        spec = RobotModel(name, model_source).spec()
        count = helper(spec)
        model = spec.compile()
        rootid = model.body(root).id
        subtree = [b for b in range(model.nbody) if _is_descendant(model, b, rootid)]
        assert count == len(subtree) > 6
        assert np.all(model.body_gravcomp[subtree] == 1.0)
        assert model.body_gravcomp[0] == 0.0

    def test_finger_exclude(self, panda):
        spec = _panda_spec(panda)
        add_franka_finger_exclude(spec)
        model = spec.compile()
        left, right = model.body("left_finger").id, model.body("right_finger").id
        signature = (min(left, right) << 16) + max(left, right)
        assert signature in set(model.exclude_signature)

    def test_pad_friction(self, panda):
        spec = _panda_spec(panda)
        count = add_franka_pad_friction(spec, sliding=1.7, torsional=0.04)
        model = spec.compile()
        changed = 0
        for body in ("left_finger", "right_finger"):
            bid = model.body(body).id
            geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == bid]
            colliding = [g for g in geoms if model.geom_contype[g] or model.geom_conaffinity[g]]
            assert len(colliding) >= 6  # the finger and its pads
            expected = [[1.7, 0.04]] * len(colliding)
            np.testing.assert_allclose(model.geom_friction[colliding, :2], expected)
            changed += len(colliding)
        assert count == changed
        with pytest.raises(ValueError, match="sliding"):
            add_franka_pad_friction(spec, sliding=0.0)

    def test_wrist_damping_sets_only_the_wrist_servos(self, panda):
        before = panda.spec().compile()
        spec = panda.spec()
        set_franka_wrist_damping(spec)
        model = spec.compile()
        kd = -model.actuator_biasprm[:7, 2]
        np.testing.assert_allclose(kd[4:], FRANKA_WRIST_SERVO_KD)
        np.testing.assert_allclose(kd[:4], -before.actuator_biasprm[:4, 2])
        np.testing.assert_allclose(model.actuator_gainprm[:7, 0], before.actuator_gainprm[:7, 0])
        with pytest.raises(ValueError, match="kd"):
            set_franka_wrist_damping(spec, kd=0.0)
        with pytest.raises(ValueError, match="no actuator named 'left/actuator5'"):
            set_franka_wrist_damping(spec, prefix="left/")


def _is_descendant(model, body, root):
    while body != 0:
        if body == root:
            return True
        body = model.body_parentid[body]
    return root == 0


# ---------------------------------------------------------------------- grip force
def _squeeze(panda, radius, fix, target=70.0, seconds=1.0):
    """Close the hand on a free cylinder (gravity off); per-pad normal forces and the model."""
    spec = _panda_spec(panda)
    add_franka_finger_exclude(spec)
    spec.option.gravity = [0.0, 0.0, 0.0]
    body = spec.worldbody.add_body(name="cylinder")
    body.add_freejoint()
    geom = body.add_geom(name="cylinder", type=mujoco.mjtGeom.mjGEOM_CYLINDER)
    geom.size = [radius, 0.03, 0.0]
    geom.mass = 0.2
    geom.solref = [0.004, 1.0]  # stiff enough that 70 N does not sink the pads in
    model = spec.compile()
    if fix:
        fix_franka_grip_force(model, target)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    hand = model.body("hand").id
    R = data.xmat[hand].reshape(3, 3)
    centre = data.xpos[hand] + R @ [0, 0, FRANKA_PALM_OFFSET_FROM_HAND + FRANKA_FINGER_LENGTH]
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.column_stack([R[:, 1], R[:, 2], R[:, 0]]).ravel())
    adr = model.jnt_qposadr[model.body("cylinder").jntadr[0]]
    data.qpos[adr : adr + 3] = centre
    data.qpos[adr + 3 : adr + 7] = quat
    data.ctrl[:7] = data.qpos[:7]
    data.ctrl[7] = 0.0  # close
    for _ in range(int(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
    return _pad_forces(model, data), model, data


def _pad_forces(model, data):
    cyl = model.body("cylinder").id
    fingers = [model.body("left_finger").id, model.body("right_finger").id]
    totals = [0.0, 0.0]
    f = np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        bodies = {model.geom_bodyid[c.geom[0]], model.geom_bodyid[c.geom[1]]}
        for k, fb in enumerate(fingers):
            if bodies == {cyl, fb}:
                mujoco.mj_contactForce(model, data, i, f)
                totals[k] += f[0]
    return totals


class TestFrankaGripForce:
    @pytest.mark.parametrize("radius", [0.01, 0.035])
    def test_constant_force_at_any_gap(self, panda, radius):
        forces, _, _ = _squeeze(panda, radius, fix=True)
        np.testing.assert_allclose(forces, [70.0, 70.0], rtol=0.05)

    def test_menagerie_actuator_is_weak(self, panda):
        forces, _, _ = _squeeze(panda, 0.01, fix=False)
        assert max(forces) < 5.0

    def test_other_target_and_reopening(self, panda):
        forces, model, data = _squeeze(panda, 0.02, fix=True, target=30.0, seconds=0.4)
        np.testing.assert_allclose(forces, [30.0, 30.0], rtol=0.05)
        data.ctrl[7] = 255.0  # still the Menagerie "open" value
        for _ in range(300):
            mujoco.mj_step(model, data)
        np.testing.assert_allclose(data.qpos[7:9], [0.04, 0.04], atol=2e-3)

    def test_bad_arguments(self, panda):
        model = _panda_spec(panda).compile()
        with pytest.raises(ValueError, match="target_force"):
            fix_franka_grip_force(model, 0.0)
        with pytest.raises(ValueError, match="no actuator"):
            fix_franka_grip_force(model, prefix="left/")

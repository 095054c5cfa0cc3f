"""The generic Arm on a real robot model (the built-in iiwa 14): names, indices, kinematics, F/T."""

import mujoco
import numpy as np
import pytest

from mj_manipulator.core.config import ArmConfig, KinematicLimits
from mj_manipulator.core.transforms import make_pose, rotation_log
from mj_manipulator.model.arm import Arm, add_subtree_gravcomp
from mj_manipulator.world.environment import Environment

IIWA_JOINTS = [f"joint{i}" for i in range(1, 8)]


def _iiwa_spec(iiwa14, with_ft=False):
    spec = iiwa14.spec()
    if with_ft:
        site = spec.site("attachment_site")
        for kind, name in (("force", "ft_force"), ("torque", "ft_torque")):
            sensor = spec.add_sensor()
            sensor.name = name
            sensor.type = (
                mujoco.mjtSensor.mjSENS_FORCE if kind == "force" else mujoco.mjtSensor.mjSENS_TORQUE
            )
            sensor.objtype = mujoco.mjtObj.mjOBJ_SITE
            sensor.objname = site.name
    return spec


def _config(**kw):
    return ArmConfig(
        name="iiwa",
        joint_names=IIWA_JOINTS,
        kinematic_limits=KinematicLimits(np.ones(7), np.ones(7)),
        ee_site="attachment_site",
        **kw,
    )


@pytest.fixture
def arm(builtin_iiwa14):
    return Arm(Environment(_iiwa_spec(builtin_iiwa14)), _config())


def test_arm_resolves_names_to_indices(arm):
    model = arm.model
    assert arm.dof == 7
    assert [model.joint(int(j)).name for j in arm.joint_ids] == IIWA_JOINTS
    assert [model.actuator(int(a)).name for a in arm.actuator_ids] == [
        f"actuator{i}" for i in range(1, 8)
    ]
    assert model.site(arm.ee_site_id).name == "attachment_site"


def test_unknown_names_are_reported(builtin_iiwa14):
    env = Environment(_iiwa_spec(builtin_iiwa14))
    cfg = ArmConfig(
        name="iiwa",
        joint_names=[*IIWA_JOINTS[:6], "elbow"],
        kinematic_limits=KinematicLimits(np.ones(7), np.ones(7)),
        ee_site="attachment_site",
    )
    with pytest.raises(ValueError, match="no joint named 'elbow'"):
        Arm(env, cfg)
    with pytest.raises(ValueError, match="no site named 'tool'"):
        Arm(env, _config().__class__(**{**_config().__dict__, "ee_site": "tool"}))


def test_forward_kinematics_leaves_live_data_untouched(arm):
    arm.set_joint_positions(np.zeros(7))
    before = arm.data.qpos.copy()
    site_before = arm.data.site_xpos.copy()
    q = np.array([0.3, 0.5, -0.2, -1.2, 0.4, 0.6, -0.3])
    T = arm.forward_kinematics(q)
    np.testing.assert_array_equal(arm.data.qpos, before)
    np.testing.assert_array_equal(arm.data.site_xpos, site_before)
    arm.set_joint_positions(q)
    np.testing.assert_allclose(arm.get_ee_pose(), T, atol=1e-12)
    np.testing.assert_allclose(arm.data.site_xpos[arm.ee_site_id], T[:3, 3], atol=1e-12)


def test_jacobian_matches_finite_differences(arm):
    rng = np.random.default_rng(1)
    lower, upper = arm.get_joint_limits()
    for _ in range(5):
        q = rng.uniform(lower * 0.8, upper * 0.8)
        J = arm.get_jacobian(q)
        T = arm.forward_kinematics(q)
        eps = 1e-6
        Jn = np.zeros((6, 7))
        for i in range(7):
            dq = q.copy()
            dq[i] += eps
            T2 = arm.forward_kinematics(dq)
            Jn[:3, i] = (T2[:3, 3] - T[:3, 3]) / eps
            Jn[3:, i] = rotation_log(T2[:3, :3] @ T[:3, :3].T) / eps
        np.testing.assert_allclose(J, Jn, atol=2e-5)


def test_tcp_offset_shifts_ee_pose(builtin_iiwa14):
    env = Environment(_iiwa_spec(builtin_iiwa14))
    offset = make_pose(translation=[0, 0, 0.1])
    plain = Arm(env, _config())
    tcp = Arm(env, _config(tcp_offset=offset))
    q = np.array([0.1, 0.4, 0.0, -1.0, 0.0, 0.5, 0.0])
    np.testing.assert_allclose(tcp.forward_kinematics(q), plain.forward_kinematics(q) @ offset)
    np.testing.assert_allclose(tcp.get_site_pose(), plain.get_ee_pose(), atol=1e-12)


def test_joint_limits_and_checks(arm):
    _, upper = arm.get_joint_limits()
    np.testing.assert_allclose(upper[:2], [2.96706, 2.0944])
    assert not arm.is_continuous.any()
    assert arm.within_limits(np.zeros(7))
    assert not arm.within_limits(upper + 0.1)
    np.testing.assert_allclose(arm.clip_to_limits(upper + 1.0), upper)
    with pytest.raises(ValueError, match=r"q must have shape \(7,\)"):
        arm.forward_kinematics(np.zeros(6))
    with pytest.raises(ValueError, match="NaN"):
        arm.set_joint_positions(np.full(7, np.nan))


def test_unlimited_joints_get_nominal_range():
    spec = mujoco.MjSpec()
    body = spec.worldbody.add_body(name="link")
    joint = body.add_joint(name="spin", type=mujoco.mjtJoint.mjJNT_HINGE)
    joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE
    body.add_geom(size=[0.05, 0, 0])
    body.add_site(name="tip", pos=[0.2, 0, 0])
    env = Environment(spec)
    arm = Arm(
        env,
        ArmConfig(
            name="spinner",
            joint_names=["spin"],
            kinematic_limits=KinematicLimits([1.0], [1.0]),
            ee_site="tip",
        ),
    )
    lower, upper = arm.get_joint_limits()
    assert arm.is_continuous.all()
    np.testing.assert_allclose([lower[0], upper[0]], [-2 * np.pi, 2 * np.pi])
    assert len(arm.actuator_ids) == 0


def test_ft_sensor_wrench_and_tare(builtin_iiwa14):
    spec = _iiwa_spec(builtin_iiwa14, with_ft=True)
    env = Environment(spec)
    arm = Arm(env, _config(ft_force_sensor="ft_force", ft_torque_sensor="ft_torque"))
    assert arm.has_ft_sensor
    mujoco.mj_forward(env.model, env.data)
    wrench = arm.get_ft_wrench()
    assert wrench.shape == (6,)
    arm.tare_ft()
    np.testing.assert_allclose(arm.get_ft_wrench(), 0.0, atol=1e-12)
    without = Arm(env, _config())
    with pytest.raises(RuntimeError, match="no F/T sensor"):
        without.get_ft_wrench()


def test_inverse_kinematics_requires_solver(arm):
    with pytest.raises(RuntimeError, match="no IK solver"):
        arm.inverse_kinematics(np.eye(4))


def test_add_subtree_gravcomp(builtin_iiwa14):
    spec = _iiwa_spec(builtin_iiwa14)
    assert add_subtree_gravcomp(spec, "link5") == 3
    model = spec.compile()
    assert model.body_gravcomp[model.body("link6").id] == 1.0
    assert model.body_gravcomp[model.body("link4").id] == 0.0
    with pytest.raises(ValueError, match="root_body: no body named 'nope'"):
        add_subtree_gravcomp(spec, "nope")


def test_ft_wrench_says_it_is_unavailable_in_kinematic_mode(builtin_iiwa14):
    from mj_manipulator.execution.sim_context import SimContext

    env = Environment(_iiwa_spec(builtin_iiwa14, with_ft=True))
    arm = Arm(env, _config(ft_force_sensor="ft_force", ft_torque_sensor="ft_torque"))
    with (
        SimContext(env.model, env.data, {"iiwa": arm}, physics=False),
        pytest.raises(RuntimeError, match="unavailable in kinematic mode"),
    ):
        arm.get_ft_wrench()
    with SimContext(env.model, env.data, {"iiwa": arm}, physics=True) as ctx:
        ctx.advance(0.05)
        assert np.all(np.isfinite(arm.get_ft_wrench()))

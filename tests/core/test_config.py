"""ArmConfig, KinematicLimits and PlanningDefaults: construction and validation."""

import numpy as np
import pytest

from mj_manipulator.core.config import ArmConfig, EntityConfig, KinematicLimits, PlanningDefaults


def _limits(n=3):
    return KinematicLimits(velocity=np.ones(n), acceleration=2 * np.ones(n))


def test_kinematic_limits_are_float_vectors():
    lim = KinematicLimits(velocity=[1, 2, 3], acceleration=[4, 5, 6])
    assert lim.velocity.dtype == float
    assert lim.dof == 3


@pytest.mark.parametrize(
    ("velocity", "acceleration", "match"),
    [
        ([1, 2], [1, 2, 3], r"acceleration must have shape \(2,\)"),
        ([1, 0], [1, 1], "velocity must hold numbers > 0"),
        ([1, 1], [1, -1], "acceleration must hold numbers > 0"),
        ([1, np.nan], [1, 1], "velocity contains NaN or inf"),
        ([[1, 1]], [1, 1], r"velocity must have shape \(N,\)"),
    ],
)
def test_kinematic_limits_reject_bad_values(velocity, acceleration, match):
    with pytest.raises(ValueError, match=match):
        KinematicLimits(velocity=velocity, acceleration=acceleration)


def test_scaled_limits():
    lim = _limits().scaled(0.5, 0.25)
    np.testing.assert_allclose(lim.velocity, 0.5)
    np.testing.assert_allclose(lim.acceleration, 0.5)
    with pytest.raises(ValueError, match="velocity_scale"):
        _limits().scaled(0.0)


def test_planning_defaults_presets_differ():
    fast, thorough = PlanningDefaults.fast(), PlanningDefaults.thorough()
    assert fast.timeout < PlanningDefaults().timeout < thorough.timeout
    assert fast.shortcut_iterations < thorough.shortcut_iterations
    with pytest.raises(ValueError, match="timeout"):
        PlanningDefaults(timeout=0)
    with pytest.raises(ValueError, match="goal_bias"):
        PlanningDefaults(goal_bias=1.5)


def test_arm_config_validates_consistency():
    cfg = ArmConfig(
        name="a", joint_names=["j1", "j2", "j3"], kinematic_limits=_limits(), ee_site="s"
    )
    assert cfg.dof == 3
    assert cfg.entity_type == "arm"
    with pytest.raises(ValueError, match="kinematic_limits has 3 joints"):
        ArmConfig(name="a", joint_names=["j1"], kinematic_limits=_limits(), ee_site="s")
    with pytest.raises(ValueError, match="duplicates"):
        ArmConfig(name="a", joint_names=["j", "j", "k"], kinematic_limits=_limits(), ee_site="s")
    with pytest.raises(ValueError, match="tcp_offset"):
        ArmConfig(
            name="a",
            joint_names=["1", "2", "3"],
            kinematic_limits=_limits(),
            ee_site="s",
            tcp_offset=np.eye(3),
        )
    with pytest.raises(ValueError, match="given together"):
        ArmConfig(
            name="a",
            joint_names=["1", "2", "3"],
            kinematic_limits=_limits(),
            ee_site="s",
            ft_force_sensor="f",
        )
    with pytest.raises(ValueError, match=r"home must have shape \(3,\)"):
        ArmConfig(
            name="a",
            joint_names=["1", "2", "3"],
            kinematic_limits=_limits(),
            ee_site="s",
            home=[0, 0],
        )


def test_entity_config():
    ent = EntityConfig(name="base", joint_names=["slide"], kinematic_limits=_limits(1))
    assert ent.entity_type == "base"
    with pytest.raises(ValueError, match="joint_names"):
        EntityConfig(name="base", joint_names=[], kinematic_limits=_limits(1))

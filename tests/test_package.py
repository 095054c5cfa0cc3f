"""The top-level package: every advertised name imports."""

import mj_manipulator


def test_every_exported_name_resolves():
    for name in mj_manipulator.__all__:
        assert getattr(mj_manipulator, name) is not None, name


def test_unknown_name_is_an_attribute_error():
    import pytest

    with pytest.raises(AttributeError, match="no attribute 'Nope'"):
        mj_manipulator.Nope  # noqa: B018


def test_documented_import_paths():
    """Every import path the documentation and earlier examples use still resolves."""
    import importlib

    from mj_environment import Environment as CompatEnvironment
    from mj_manipulator import (
        CartesianController,
        CollisionChecker,
        Environment,
        GraspManager,
        RobotBase,
        SimContext,
    )
    from mj_manipulator.arm import Arm, add_subtree_gravcomp
    from mj_manipulator.arms.eaik_solver import (
        MuJoCoEAIKSolver,
        _extract_hp,
        find_locked_joint_index,
    )
    from mj_manipulator.config import ArmConfig, KinematicLimits, PlanningDefaults
    from mj_manipulator.grippers import RobotiqGripper
    from mj_manipulator.scenarios import WorktopPose
    from mj_manipulator.teleop import SafetyMode, TeleopController

    for module in ("franka", "ur5e", "iiwa14", "eaik_solver"):
        importlib.import_module(f"mj_manipulator.arms.{module}")
    primitives = importlib.import_module("mj_manipulator.primitives")
    assert callable(primitives.pickup) and callable(primitives.place)
    assert CompatEnvironment is Environment
    assert callable(add_subtree_gravcomp) and callable(_extract_hp)
    assert callable(find_locked_joint_index)
    names = (
        CartesianController, CollisionChecker, GraspManager, RobotBase, SimContext, Arm,
        MuJoCoEAIKSolver, ArmConfig, KinematicLimits, PlanningDefaults, RobotiqGripper,
        WorktopPose, SafetyMode, TeleopController,
    )  # fmt: skip
    assert all(isinstance(name, type) for name in names)


def test_documented_behaviour_tree_import():
    """``from mj_manipulator.bt import pickup`` works when the optional py_trees is installed."""
    import pytest

    pytest.importorskip("py_trees")
    from mj_manipulator.bt import pickup

    assert callable(pickup)

"""mj_manipulator: planning, execution, grasping and Cartesian control for any arm in MuJoCo.

Top-level names are imported lazily so ``import mj_manipulator`` stays cheap and optional
extras (py_trees, viser, IPython) are only needed by the parts that use them.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_EXPORTS: dict[str, str] = {
    "Arm": "mj_manipulator.model.arm",
    "add_subtree_gravcomp": "mj_manipulator.core.mujoco_model",
    "ArmConfig": "mj_manipulator.core.config",
    "EntityConfig": "mj_manipulator.core.config",
    "KinematicLimits": "mj_manipulator.core.config",
    "PlanningDefaults": "mj_manipulator.core.config",
    "Environment": "mj_manipulator.world.environment",
    "LinearBase": "mj_manipulator.model.linear_base",
    "PlanResult": "mj_manipulator.trajectory.plan_result",
    "IKSolver": "mj_manipulator.core.protocols",
    "Gripper": "mj_manipulator.core.protocols",
    "ExecutionContext": "mj_manipulator.core.protocols",
    "ArmController": "mj_manipulator.core.protocols",
    "GraspSource": "mj_manipulator.core.protocols",
    "GraspManager": "mj_manipulator.collision.grasp_manager",
    "CollisionChecker": "mj_manipulator.collision.checker",
    "Trajectory": "mj_manipulator.trajectory.trajectory",
    "CartesianController": "mj_manipulator.control.cartesian",
    "CartesianControllerConfig": "mj_manipulator.control.cartesian",
    "CartesianTermination": "mj_manipulator.control.cartesian",
    "plan_cartesian_path": "mj_manipulator.planning.cartesian_path",
    "translational_waypoints": "mj_manipulator.planning.cartesian_path",
    "ExecutionResult": "mj_manipulator.core.results",
    "ExecutionStatus": "mj_manipulator.core.results",
    "LoopbackDriver": "mj_manipulator.execution.hardware",
    "RobotDriver": "mj_manipulator.execution.hardware",
    "GraspState": "mj_manipulator.execution.grasp_verifier",
    "PlanningResult": "mj_manipulator.planning.result",
    "PlanStatus": "mj_manipulator.planning.result",
    "TSR": "mj_manipulator.tsr",
    "TSRChain": "mj_manipulator.tsr",
    "CatalogGraspSource": "mj_manipulator.skills.grasp_sources",
    "PrimitiveResult": "mj_manipulator.skills.primitive_types",
    "PrimitiveConfig": "mj_manipulator.skills.primitive_types",
    "SimContext": "mj_manipulator.execution.sim_context",
    "HardwareContext": "mj_manipulator.execution.hardware",
    "GraspVerifier": "mj_manipulator.execution.grasp_verifier",
    "RobotBase": "mj_manipulator.skills.robot",
    "TeleopController": "mj_manipulator.control.teleop",
    "TeleopState": "mj_manipulator.control.teleop",
    "SafetyMode": "mj_manipulator.control.teleop",
    "servo_to_pose": "mj_manipulator.control.servo",
    "ft_guarded_move": "mj_manipulator.control.servo",
    "safe_retract": "mj_manipulator.control.servo",
    "Outcome": "mj_manipulator.control.servo",
}

__all__ = [*sorted(_EXPORTS), "__version__"]


def __getattr__(name: str) -> Any:
    """Import a public name from its module on first use."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'mj_manipulator' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))

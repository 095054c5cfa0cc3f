"""Joint-space motion planning: CBiRRT with TSR goals and constraints, certified edges.

Main entry points: :class:`CBiRRT` (planner over any validity function) and
:func:`plan_for_arm` (the glue the ``Arm.plan_to_*`` methods use: fork, collision checker,
IK, lever arms). Results are :class:`PlanningResult` objects with a :class:`PlanStatus`.

Guarantees of a returned path (a polyline of waypoints):

* edge resolution: between two checked configurations no point of the robot or of a held
  object travels more than ``max_displacement`` (5 mm by default); the bound uses per-joint
  lever arms from the model geometry (:mod:`~mj_manipulator.planning.lever_arms`), not a
  fixed joint step;
* certification (with a clearance function or a pair certifier, as ``Arm`` planning has):
  every straight segment is continuous-collision-free — if every sample has clearance at
  least half the displacement bound to its neighbours, nothing touches in between
  (:mod:`~mj_manipulator.planning.certify`, :mod:`~mj_manipulator.planning.pair_certifier`);
* path constraints hold at every waypoint (``constraint_tolerance``), and waypoints are at
  most ``constrained_step_size`` apart in joint space;
* reproducibility: one ``numpy.random.Generator`` (``seed``), no time-dependent branching
  except the timeout.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from mj_manipulator.planning.cbirrt import CBiRRT, CBiRRTConfig
from mj_manipulator.planning.certify import ClearanceCertifier
from mj_manipulator.planning.constraints import ConstraintProjector, world_pose_error
from mj_manipulator.planning.joint_space import JointSpace
from mj_manipulator.planning.lever_arms import EdgeResolution, compute_lever_arms, geom_lever_arms
from mj_manipulator.planning.motion_validator import MotionValidator
from mj_manipulator.planning.pair_certifier import PairwiseCertifier
from mj_manipulator.planning.result import PlanningResult, PlanStatus

if TYPE_CHECKING:  # pragma: no cover - imported lazily at run time (see __getattr__)
    from mj_manipulator.planning.arm_planner import plan_for_arm

_LAZY = {"plan_for_arm": "mj_manipulator.planning.arm_planner"}

__all__ = [
    "CBiRRT",
    "CBiRRTConfig",
    "ClearanceCertifier",
    "ConstraintProjector",
    "EdgeResolution",
    "JointSpace",
    "MotionValidator",
    "PairwiseCertifier",
    "PlanStatus",
    "PlanningResult",
    "compute_lever_arms",
    "geom_lever_arms",
    "plan_for_arm",
    "world_pose_error",
]


def __getattr__(name: str) -> Any:
    """Import the arm glue on first use (it pulls in the collision module)."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'mj_manipulator.planning' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)

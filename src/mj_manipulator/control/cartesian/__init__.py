"""Cartesian (twist) control: a box-constrained damped least-squares QP per control step.

Each :meth:`CartesianController.step` solves::

    min_qd  ||S (J qd - v)||² + λ ||qd||²     s.t.  lb <= qd <= ub

where ``S = diag(1, 1, 1, L, L, L)`` weighs rotation against translation with the length
scale ``L`` and the box ``[lb, ub]`` combines the joint velocity limits with the joint
position limits turned into velocity limits for the step ``dt``. See
``docs/cartesian-control.md`` for the derivation.

With ``collision_avoidance`` the QP also keeps every near geom pair apart with a velocity
damper ``ḋ >= -gain (d - d_safe) / dt`` (solved with OSQP; the box QP when nothing is near).

- :mod:`.types`: the configuration, the step and motion results, the twist frames;
- :mod:`.step`: one control step (kinematics, bounds, QP solve);
- :mod:`.clearance`: the clearance rows (near pairs, distance-rate Jacobians) and solver;
- :mod:`.motions`: :class:`CartesianController` with the multi-step motions ``move``,
  ``move_until_contact`` and ``move_to``.
"""

from mj_manipulator.control.cartesian.clearance import AvoidanceOption
from mj_manipulator.control.cartesian.motions import CartesianController
from mj_manipulator.control.cartesian.step import CartesianStepper
from mj_manipulator.control.cartesian.types import (
    FRAMES,
    LIMIT_COLLISION,
    LIMIT_JOINT,
    LIMIT_VELOCITY,
    CartesianControllerConfig,
    CartesianMoveResult,
    CartesianStepResult,
    CartesianTermination,
    CollisionAvoidance,
    Executor,
    steps_within,
)
from mj_manipulator.control.cartesian_qp import (
    SOLVER_NAMES,
    OsqpSettings,
    ProjectedGradientSettings,
)

__all__ = [
    "FRAMES",
    "LIMIT_COLLISION",
    "LIMIT_JOINT",
    "LIMIT_VELOCITY",
    "SOLVER_NAMES",
    "AvoidanceOption",
    "CartesianController",
    "CartesianControllerConfig",
    "CartesianMoveResult",
    "CartesianStepResult",
    "CartesianStepper",
    "CartesianTermination",
    "CollisionAvoidance",
    "Executor",
    "OsqpSettings",
    "ProjectedGradientSettings",
    "steps_within",
]

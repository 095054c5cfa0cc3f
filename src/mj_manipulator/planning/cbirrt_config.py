"""Tuning of the CBiRRT planner, with the arm-level defaults taken from ``PlanningDefaults``.

The knobs an arm exposes (:class:`~mj_manipulator.core.config.PlanningDefaults`: timeout,
iteration cap, step size, goal bias, shortcut iterations, smoothing, IK samples) have their
default values there and only there; :class:`CBiRRTConfig` reads them from it, so a planner
built with ``CBiRRTConfig()`` plans like ``Arm.plan_*`` with default ``planning_defaults``.
The other knobs are the planner's own and are defined here.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

from mj_manipulator.core.config import PlanningDefaults
from mj_manipulator.planning.search import SearchSettings

#: Where the arm-level defaults come from (read once; the dataclass is not modified).
_ARM = PlanningDefaults()


@dataclass
class CBiRRTConfig:
    """Tuning of the planner. Joint-space distances are Euclidean (rad); displacements in m.

    ``max_displacement``: final edge resolution — no robot point moves farther between two
    checked configurations of the returned path. ``search_displacement``: the (coarser,
    lazy) spacing used while growing trees and shortening; set it equal to
    ``max_displacement`` for a strict search. ``step_size``: RRT extension step.
    Smoothing (``smoothing=True``) first keeps only the waypoints that are needed (from each
    kept waypoint, the farthest later one reachable in a straight line; with
    ``greedy_certify`` and ``shortcut_certify_budget`` > 0 such a jump must also certify
    within that many certificate samples, which keeps paths from grazing obstacles; the
    default 0 leaves certification to the final pass, which re-plans any segment that fails:
    on the MotionBenchMaker problems that is 1.2-1.8x faster with no more repairs), then
    tries up to
    ``shortcut_iterations`` random shortcuts (same acceptance), stopping after
    ``shortcut_patience`` failures in a row. ``certify``: certify the final path when the
    planner has a clearance function or certifier; ``certify_max_distance`` caps scalar
    clearance queries. Failing final segments are re-planned strictly, ``max_repair_depth``
    levels deep. ``direct_connect_goals``: straight connections tried from each start to
    its nearest goals before any tree growth. ``start_limit_tolerance``: how far (rad or m)
    a measured start may sit outside a joint limit (it is clipped). ``balance_trees``: the
    trees take turns, except that a tree more than twice the size of the other waits for
    it - the small tree is usually the one stuck in a narrow region (a grasp inside a box),
    and growing it is what gets out: on the three hardest MotionBenchMaker problems the
    median time fell from 0.6-1.1 s to 0.15-0.25 s. ``retreat_distance`` (m): before the
    trees grow, every root backs its end effector out along the approach axis (``z`` of the
    EE frame) this far, in ``retreat_step`` steps, while the steps are free
    (:class:`~mj_manipulator.planning.retreat.Retreat`; plans with ``fk`` and ``jacobian``;
    in constrained plans every step must satisfy the constraint; 0 turns it off): the way
    out of a shelf or a box is a thin tube in joint space that random extensions rarely
    find (on the narrow-passage benchmark the median search time halved).

    The defaults of ``timeout``, ``max_iterations``, ``step_size``, ``goal_bias``,
    ``shortcut_iterations``, ``smoothing`` and ``ik_samples`` are those of
    :class:`~mj_manipulator.core.config.PlanningDefaults`.
    """

    timeout: float = _ARM.timeout
    max_iterations: int = _ARM.max_iterations
    step_size: float = _ARM.step_size
    goal_bias: float = _ARM.goal_bias
    shortcut_iterations: int = _ARM.shortcut_iterations
    smoothing: bool = _ARM.smoothing
    ik_samples: int = _ARM.ik_samples
    max_displacement: float = 0.005
    search_displacement: float = 0.04
    certify: bool = True
    certify_max_distance: float = 0.2
    constraint_tolerance: float = 1e-3
    constrained_step_size: float = 0.05
    projection_max_iterations: int = 60
    direct_connect_goals: int = 4
    start_limit_tolerance: float = 1e-3
    max_repair_depth: int = 2
    shortcut_certify_budget: int = 0
    shortcut_patience: int = 2
    greedy_certify: bool = True
    balance_trees: bool = True
    retreat_distance: float = 0.3
    retreat_step: float = 0.02

    def __post_init__(self) -> None:
        positive = (
            "timeout",
            "max_iterations",
            "step_size",
            "max_displacement",
            "search_displacement",
            "certify_max_distance",
            "constraint_tolerance",
            "constrained_step_size",
            "projection_max_iterations",
            "ik_samples",
        )
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and value > 0):
                raise ValueError(f"{name} must be > 0, got {value!r}")
        if not 0.0 <= self.goal_bias <= 1.0:
            raise ValueError(f"goal_bias must be in [0, 1], got {self.goal_bias}")
        if self.shortcut_iterations < 0:
            raise ValueError(f"shortcut_iterations must be >= 0, got {self.shortcut_iterations}")
        if self.retreat_distance < 0 or not self.retreat_step > 0:
            raise ValueError(
                f"retreat_distance must be >= 0 and retreat_step > 0, got "
                f"{self.retreat_distance} and {self.retreat_step}"
            )
        if self.search_displacement < self.max_displacement:
            raise ValueError(
                f"search_displacement ({self.search_displacement}) must be >= max_displacement "
                f"({self.max_displacement})"
            )

    @classmethod
    def field_names(cls) -> set[str]:
        """Names of every option (the keyword arguments ``plan`` accepts as overrides)."""
        return {f.name for f in fields(cls)}

    @classmethod
    def from_planning_defaults(cls, defaults: Any, **overrides: Any) -> CBiRRTConfig:
        """Config from an ``ArmConfig.planning_defaults`` object plus keyword overrides.

        Attributes of ``defaults`` named like a field are used; ``None`` overrides are
        ignored; an unknown override raises TypeError.
        """
        names = cls.field_names()
        values = {n: getattr(defaults, n) for n in names if hasattr(defaults, n)}
        unknown = set(overrides) - names
        if unknown:
            raise TypeError(f"unknown planner options {sorted(unknown)}; known: {sorted(names)}")
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**values)

    def search_settings(self, *, strict: bool = False) -> SearchSettings:
        """Settings of a tree search (``strict``: check edges at the final resolution)."""
        return SearchSettings(
            step_size=self.step_size,
            goal_bias=self.goal_bias,
            max_iterations=self.max_iterations,
            check_displacement=self.max_displacement if strict else self.search_displacement,
            constrained_step_size=self.constrained_step_size,
            direct_connect_goals=self.direct_connect_goals,
            balance_trees=self.balance_trees,
        )

"""CBiRRT: bidirectional RRT-Connect with TSR goals, TSR path constraints and certification.

The search grows one tree from the start side and one from the goal side. A side is a
configuration, several configurations, or a union of TSRs whose configurations are drawn
through IK while the trees grow. With path-constraint TSRs every extension step is
projected onto the constraint set. The search checks edges lazily, at
``search_displacement`` metres of robot motion between checks; the path it finds is
shortcut and then validated again at the final resolution:

* with a clearance function (and ``certify=True``) every segment is certified
  continuous-collision-free (:mod:`~mj_manipulator.planning.certify`), which implies that
  every configuration along it is valid, in particular the samples no more than
  ``max_displacement`` (default 5 mm) of robot motion apart;
* without one, every segment is checked discretely with no robot point (held objects
  included) moving more than ``max_displacement`` between checked configurations.

A segment that fails is re-planned between its ends by a non-lazy search and validated in
turn. Everything runs inside one timeout, polls ``abort_fn`` and draws every random number
from one seeded ``numpy.random.Generator``, so the same seed gives the same path.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from mj_manipulator.planning.cbirrt_config import CBiRRTConfig
from mj_manipulator.planning.certify import Clearance, ClearanceCertifier, SegmentCertifier
from mj_manipulator.planning.constraints import ConstraintProjector
from mj_manipulator.planning.endpoints import EndpointSet, IKFunction, endpoint_failure
from mj_manipulator.planning.joint_space import JointSpace
from mj_manipulator.planning.lever_arms import EdgeResolution
from mj_manipulator.planning.motion_validator import MotionValidator
from mj_manipulator.planning.path_validation import join_tree_paths, validate_path
from mj_manipulator.planning.plan_arguments import as_configurations, check_timeout, check_tsrs
from mj_manipulator.planning.plan_call import PlanCall
from mj_manipulator.planning.result import PlanningResult, PlanStatus
from mj_manipulator.planning.retreat import Retreat
from mj_manipulator.planning.search import SearchStopError, SidesExhaustedError
from mj_manipulator.planning.smoothing import smooth_path
from mj_manipulator.planning.tree import Tree

logger = logging.getLogger(__name__)

__all__ = ["CBiRRT", "CBiRRTConfig"]


class CBiRRT:
    """Constrained bidirectional RRT over a joint space with a state validity function.

    ``is_valid(q) -> bool`` decides whether one configuration is collision-free;
    ``lever_arms`` (:func:`~mj_manipulator.planning.lever_arms.compute_lever_arms`) turn joint
    motion into a bound on robot-point motion for the edge resolution; ``clearance(q,
    max_distance) -> float`` (optional) certifies the final path, or ``certifier`` (an object
    with ``certify_segment(q_a, q_b, deadline) -> (ok, reason)`` and ``reset()``, such as
    :class:`~mj_manipulator.planning.pair_certifier.PairwiseCertifier`) does; ``ik(pose, q_init) ->
    [q, ...]`` serves TSR sides and ``fk(q) -> 4x4`` / ``jacobian(q) -> 6 x dof`` (world
    frame, rows [linear; angular]) serve constraint TSRs. ``certify_tolerance`` is extra
    penetration the certificate may accept (0 when ``clearance`` already folds the checker's
    allowances in, as :meth:`CollisionChecker.clearance` does). ``workspace_origin`` (the
    arm's base position) lets root retreats also head back towards the base
    (:class:`~mj_manipulator.planning.retreat.Retreat`).
    """

    def __init__(
        self,
        space: JointSpace,
        is_valid: Callable[[np.ndarray], bool],
        lever_arms: np.ndarray,
        *,
        clearance: Clearance | None = None,
        certifier: SegmentCertifier | None = None,
        ik: IKFunction | None = None,
        fk: Callable[[np.ndarray], np.ndarray] | None = None,
        jacobian: Callable[[np.ndarray], np.ndarray] | None = None,
        certify_tolerance: float = 0.0,
        config: CBiRRTConfig | None = None,
        workspace_origin: np.ndarray | None = None,
    ) -> None:
        if not isinstance(space, JointSpace):
            raise TypeError(f"space must be a JointSpace, got {type(space).__name__}")
        if not callable(is_valid):
            raise TypeError("is_valid must be callable: is_valid(q) -> bool")
        if clearance is not None and not callable(clearance):
            raise TypeError("clearance must be callable: clearance(q, max_distance) -> float")
        if config is not None and not isinstance(config, CBiRRTConfig):
            raise TypeError(f"config must be a CBiRRTConfig, got {type(config).__name__}")
        self.space = space
        self.is_valid = is_valid
        self.config = config or CBiRRTConfig()
        self.lever_arms = np.asarray(lever_arms, dtype=float)
        EdgeResolution(self.lever_arms, space)  # validates the shape early
        if certifier is not None and not hasattr(certifier, "certify_segment"):
            raise TypeError("certifier must have certify_segment(q_a, q_b, deadline)")
        self.clearance = clearance
        self.certifier = certifier
        self.ik = ik
        self.fk = fk
        self.jacobian = jacobian
        self.certify_tolerance = float(certify_tolerance)
        self.workspace_origin = (
            None if workspace_origin is None else np.asarray(workspace_origin, dtype=float)
        )

    # ----------------------------------------------------------------- public API
    def plan(
        self,
        start: Any = None,
        goal: Any = None,
        *,
        goal_tsrs: Sequence[Any] | None = None,
        start_tsrs: Sequence[Any] | None = None,
        constraint_tsrs: Sequence[Any] | None = None,
        timeout: float | None = None,
        seed: int | np.random.Generator | None = None,
        abort_fn: Callable[[], bool] | None = None,
        **options: Any,
    ) -> PlanningResult:
        """Plan from the start side to the goal side; failures come back as results.

        ``start`` / ``goal``: one configuration or a list of them; ``start_tsrs`` /
        ``goal_tsrs``: a union of TSRs instead (configurations come through ``ik``).
        ``constraint_tsrs`` must hold at every waypoint. ``options`` override fields of
        :class:`CBiRRTConfig` for this call. Bad arguments raise ValueError / TypeError.
        """
        t0 = time.perf_counter()
        cfg = self._call_config(timeout, options)
        if abort_fn is not None and not callable(abort_fn):
            raise TypeError("abort_fn must be callable: abort_fn() -> bool")
        dof = self.space.dof
        starts = None if start is None else as_configurations(start, dof, "start")
        goals = None if goal is None else as_configurations(goal, dof, "goal")
        start_tsrs = check_tsrs(start_tsrs, "start_tsrs")
        goal_tsrs = check_tsrs(goal_tsrs, "goal_tsrs")
        constraint_tsrs = check_tsrs(constraint_tsrs, "constraint_tsrs")
        if (starts is None) == (start_tsrs is None):
            raise ValueError("give exactly one of start or start_tsrs")
        if (goals is None) == (goal_tsrs is None):
            raise ValueError("give exactly one of goal or goal_tsrs")
        if (start_tsrs or goal_tsrs) and self.ik is None:
            raise ValueError("TSR start/goal sides need an ik function; this planner has none")
        fk, jacobian = self.fk, self.jacobian
        if constraint_tsrs and (fk is None or jacobian is None):
            raise ValueError(
                "constraint_tsrs need fk and jacobian functions; this planner has none"
            )
        if seed is not None and not isinstance(seed, (int, np.integer, np.random.Generator)):
            raise TypeError(f"seed must be an int, a numpy Generator or None, got {seed!r}")
        rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)

        resolution = EdgeResolution(self.lever_arms, self.space, cfg.max_displacement)
        validator = MotionValidator(self.space, resolution, self.is_valid)
        projector = None
        if constraint_tsrs and fk is not None and jacobian is not None:
            projector = ConstraintProjector(
                constraint_tsrs,
                self.space,
                fk,
                jacobian,
                tolerance=cfg.constraint_tolerance,
                max_iterations=cfg.projection_max_iterations,
                max_joint_step=cfg.step_size,
            )
        certifier: SegmentCertifier | None = None
        if cfg.certify and self.certifier is not None:
            certifier = self.certifier
            reset = getattr(certifier, "reset", None)
            if reset is not None:
                reset()
        elif cfg.certify and self.clearance is not None:
            certifier = ClearanceCertifier(
                resolution,
                self.clearance,
                tolerance=self.certify_tolerance,
                max_distance=cfg.certify_max_distance,
            )
        call = PlanCall(cfg, t0, t0 + cfg.timeout, rng, abort_fn, validator, projector, certifier)
        if fk is not None and jacobian is not None and cfg.retreat_distance:
            call.retreat = Retreat(
                self.space, fk, jacobian, cfg.retreat_distance, cfg.retreat_step,
                origin=self.workspace_origin,
                admit=None if projector is None else projector.satisfied,
            )  # fmt: skip
        call.queries_at_start = int(getattr(certifier, "queries", 0))

        if starts is not None:
            starts = self._admit_starts(starts, cfg.start_limit_tolerance)
            if starts is None:
                return self._failure(
                    call, PlanStatus.INVALID_INPUT, "start is outside the joint limits"
                )
        q_ref = None if starts is None else starts[0]
        start_side, goal_side = (
            EndpointSet(
                validator,
                configurations=configs,
                tsrs=tsrs,
                ik=self.ik,
                projector=projector,
                max_roots_per_sample=cfg.ik_samples,
                q_reference=q_ref,
            )
            for configs, tsrs in ((starts, start_tsrs), (goals, goal_tsrs))
        )
        sides = (start_side, goal_side)
        try:
            return self._plan(call, sides)
        except SidesExhaustedError as exc:
            status, message = endpoint_failure(sides[exc.side], ("start", "goal")[exc.side])
            return self._failure(call, status, message)
        except SearchStopError as exc:
            return self._failure(call, exc.status, exc.message)

    # ----------------------------------------------------------------- steps
    def _call_config(self, timeout: Any, options: dict[str, Any]) -> CBiRRTConfig:
        cfg = self.config
        if options:
            known = CBiRRTConfig.field_names()
            unknown = set(options) - known
            if unknown:
                raise TypeError(
                    f"unknown planner options {sorted(unknown)}; known: {sorted(known)}"
                )
            cfg = replace(cfg, **options)
        if timeout is not None:
            cfg = replace(cfg, timeout=check_timeout(timeout))
        return cfg

    def _admit_starts(self, starts: np.ndarray, tol: float) -> np.ndarray | None:
        """Starts a hair outside a limit (measured states) are clipped; far outside: None."""
        space = self.space
        lo, hi = space.lower - tol, space.upper + tol
        outside = np.any(((starts < lo) | (starts > hi)) & ~space.continuous, axis=1)
        if np.all(outside):
            return None
        clipped = np.where(space.continuous, starts, np.clip(starts, space.lower, space.upper))
        return clipped[~outside]

    def _failure(self, call: PlanCall, status: PlanStatus, message: str) -> PlanningResult:
        logger.debug("planning failed: %s (%s)", status.name, message)
        return PlanningResult(
            status=status,
            message=message,
            iterations=call.iterations,
            planning_time=time.perf_counter() - call.t0,
            collision_checks=call.validator.checks,
            stats={"clearance_queries": float(call.certificate_samples)},
        )

    def _plan(self, call: PlanCall, sides: tuple[EndpointSet, EndpointSet]) -> PlanningResult:
        cfg, space = call.cfg, self.space
        trees = (Tree(space), Tree(space))
        search = call.search(space, strict=False)
        for k, (side, tree) in enumerate(zip(sides, trees, strict=True)):
            for q, label in side.fixed_roots():
                tree.add_root(q, label)
            if side.is_sampled:
                # a first batch of TSR samples before growing; more come during the search
                while len(tree) == 0 and not side.exhausted:
                    search.poll()
                    search.add_sampled_roots(tree, side)
                    if side.stats.pose_samples >= cfg.ik_samples:
                        break
            if len(tree) == 0 and side.exhausted:
                raise SidesExhaustedError(k)
        try:
            i, j = search.run(trees, sides, direct=True)
        finally:
            call.iterations += search.iterations
            call.ik_time += search.ik_time
        t_search = time.perf_counter() - call.t0
        raw = join_tree_paths(space, trees, i, j)
        labels = (trees[0].label(i), trees[1].label(j))
        checks_search = call.validator.checks

        t = time.perf_counter()
        path, shortcuts = smooth_path(call, space, raw, search) if cfg.smoothing else (raw, 0)
        t_smooth = time.perf_counter() - t

        t = time.perf_counter()
        path = validate_path(call, space, path)
        t_validate = time.perf_counter() - t

        path = space.unwrap_path(path)
        stats = {
            "search_time": t_search,
            "ik_time": call.ik_time,
            "smoothing_time": t_smooth,
            "validation_time": t_validate,
            "search_checks": float(checks_search),
            "clearance_queries": float(call.certificate_samples),
            "shortcuts": float(shortcuts),
            "repairs": float(call.repairs),
            "raw_waypoints": float(len(raw)),
            "start_tree_size": float(len(trees[0])),
            "goal_tree_size": float(len(trees[1])),
            "certified": float(call.certifier is not None),
        }
        if call.projector is not None:
            stats["projections"] = float(call.projector.projections)
        return PlanningResult(
            status=PlanStatus.SUCCESS,
            path=path,
            message="" if call.certifier is not None else "checked discretely (not certified)",
            start_index=labels[0],
            goal_index=labels[1],
            iterations=call.iterations,
            planning_time=time.perf_counter() - call.t0,
            collision_checks=call.validator.checks,
            path_length=space.path_length(path),
            stats=stats,
        )

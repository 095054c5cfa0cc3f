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

import itertools
import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from mj_manipulator.planning.certify import Clearance, ClearanceCertifier
from mj_manipulator.planning.constraints import ConstraintProjector
from mj_manipulator.planning.endpoints import EndpointSet, IKFunction
from mj_manipulator.planning.joint_space import JointSpace
from mj_manipulator.planning.lever_arms import EdgeResolution
from mj_manipulator.planning.motion_validator import MotionValidator
from mj_manipulator.planning.result import PlanningResult, PlanStatus
from mj_manipulator.planning.search import (
    BiTreeSearch,
    SearchSettings,
    SearchStopError,
    SidesExhaustedError,
)
from mj_manipulator.planning.shortcut import greedy_vertex_pass, remove_collinear, shortcut_path
from mj_manipulator.planning.tree import Tree

logger = logging.getLogger(__name__)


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
    median time fell from 0.6-1.1 s to 0.15-0.25 s.
    """

    timeout: float = 5.0
    max_iterations: int = 20000
    step_size: float = 0.5
    goal_bias: float = 0.1
    shortcut_iterations: int = 100
    smoothing: bool = True
    ik_samples: int = 16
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
        if self.search_displacement < self.max_displacement:
            raise ValueError(
                f"search_displacement ({self.search_displacement}) must be >= max_displacement "
                f"({self.max_displacement})"
            )

    @classmethod
    def from_planning_defaults(cls, defaults: Any, **overrides: Any) -> CBiRRTConfig:
        """Config from an ``ArmConfig.planning_defaults`` object plus keyword overrides."""
        names = {f.name for f in fields(cls)}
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


def _as_configurations(value: Any, dof: int, name: str) -> np.ndarray:
    """(k, dof) float array from one configuration or a list of them."""
    if isinstance(value, (str, bytes)):
        raise TypeError(f"{name} must be a joint configuration or a list of them")
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be numeric joint configuration(s): {exc}") from None
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != dof or arr.shape[0] == 0:
        raise ValueError(f"{name} must have shape ({dof},) or (k, {dof}), got {np.shape(value)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return arr


def _check_tsrs(value: Any, name: str) -> list[Any] | None:
    if value is None:
        return None
    tsrs = [value] if hasattr(value, "sample") else list(value)
    if not tsrs:
        raise ValueError(f"{name} must contain at least one TSR")
    for i, t in enumerate(tsrs):
        if not (hasattr(t, "sample") and hasattr(t, "distance")):
            raise TypeError(f"{name}[{i}] must be a TSR (with sample() and distance())")
    return tsrs


def _endpoint_failure(side: EndpointSet, which: str) -> tuple[PlanStatus, str]:
    """Status and message for a side that produced no usable configuration."""
    st = side.stats
    if which == "start":
        if st.in_collision:
            return PlanStatus.START_IN_COLLISION, "every start configuration is in collision"
        if st.violates_constraint:
            return PlanStatus.CONSTRAINT_VIOLATED, "no start configuration meets the constraints"
        if side.is_sampled and st.candidates == 0:
            return PlanStatus.NO_IK, "no IK solution for any start TSR sample"
        return PlanStatus.INVALID_INPUT, "every start configuration is outside the joint limits"
    if side.is_sampled and st.candidates == 0:
        return PlanStatus.NO_IK, f"IK found no solution for {st.pose_samples} goal pose samples"
    if st.in_collision:
        return (
            PlanStatus.GOAL_IN_COLLISION,
            f"all {st.in_collision} goal configurations inside the limits are in collision",
        )
    if st.violates_constraint:
        return PlanStatus.CONSTRAINT_VIOLATED, "no goal configuration meets the constraints"
    if side.is_sampled:
        return PlanStatus.GOAL_UNREACHABLE, "every IK solution is outside the joint limits"
    return PlanStatus.INVALID_INPUT, "every goal configuration is outside the joint limits"


@dataclass
class _Call:
    """Per-call state shared by the search, smoothing, validation and repair."""

    cfg: CBiRRTConfig
    t0: float
    deadline: float
    rng: np.random.Generator
    abort_fn: Callable[[], bool] | None
    validator: MotionValidator
    projector: ConstraintProjector | None
    certifier: Any | None
    iterations: int = 0
    ik_time: float = 0.0
    repairs: int = 0
    queries_at_start: int = 0

    @property
    def certificate_samples(self) -> int:
        """Configurations the certifier evaluated during this call."""
        return int(getattr(self.certifier, "queries", 0)) - self.queries_at_start

    def search(self, space: JointSpace, *, strict: bool) -> BiTreeSearch:
        """A tree search bound to this call's clock, generator and checks.

        A strict search checks edges at the final resolution and, with a certifier, only
        keeps edges that certify (used to re-plan segments that failed validation).
        """
        edge_check = None
        if strict and self.certifier is not None:
            cert, deadline = self.certifier, self.deadline

            def edge_check(a: np.ndarray, b: np.ndarray) -> bool:
                return cert.certify_segment(a, b, deadline)[0]

        return BiTreeSearch(
            space,
            self.validator,
            self.cfg.search_settings(strict=strict),
            self.rng,
            self.deadline,
            self.abort_fn,
            self.projector,
            edge_check,
        )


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
    allowances in, as :meth:`CollisionChecker.clearance` does).
    """

    def __init__(
        self,
        space: JointSpace,
        is_valid: Callable[[np.ndarray], bool],
        lever_arms: np.ndarray,
        *,
        clearance: Clearance | None = None,
        certifier: Any | None = None,
        ik: IKFunction | None = None,
        fk: Callable[[np.ndarray], np.ndarray] | None = None,
        jacobian: Callable[[np.ndarray], np.ndarray] | None = None,
        certify_tolerance: float = 0.0,
        config: CBiRRTConfig | None = None,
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
        starts = None if start is None else _as_configurations(start, dof, "start")
        goals = None if goal is None else _as_configurations(goal, dof, "goal")
        start_tsrs = _check_tsrs(start_tsrs, "start_tsrs")
        goal_tsrs = _check_tsrs(goal_tsrs, "goal_tsrs")
        constraint_tsrs = _check_tsrs(constraint_tsrs, "constraint_tsrs")
        if (starts is None) == (start_tsrs is None):
            raise ValueError("give exactly one of start or start_tsrs")
        if (goals is None) == (goal_tsrs is None):
            raise ValueError("give exactly one of goal or goal_tsrs")
        if (start_tsrs or goal_tsrs) and self.ik is None:
            raise ValueError("TSR start/goal sides need an ik function; this planner has none")
        if constraint_tsrs and (self.fk is None or self.jacobian is None):
            raise ValueError(
                "constraint_tsrs need fk and jacobian functions; this planner has none"
            )
        if seed is not None and not isinstance(seed, (int, np.integer, np.random.Generator)):
            raise TypeError(f"seed must be an int, a numpy Generator or None, got {seed!r}")
        rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)

        resolution = EdgeResolution(self.lever_arms, self.space, cfg.max_displacement)
        validator = MotionValidator(self.space, resolution, self.is_valid)
        projector = None
        if constraint_tsrs:
            projector = ConstraintProjector(
                constraint_tsrs,
                self.space,
                self.fk,
                self.jacobian,
                tolerance=cfg.constraint_tolerance,
                max_iterations=cfg.projection_max_iterations,
                max_joint_step=cfg.step_size,
            )
        certifier = None
        if cfg.certify and self.certifier is not None:
            certifier = self.certifier
            if hasattr(certifier, "reset"):
                certifier.reset()
        elif cfg.certify and self.clearance is not None:
            certifier = ClearanceCertifier(
                resolution,
                self.clearance,
                tolerance=self.certify_tolerance,
                max_distance=cfg.certify_max_distance,
            )
        call = _Call(cfg, t0, t0 + cfg.timeout, rng, abort_fn, validator, projector, certifier)
        call.queries_at_start = int(getattr(certifier, "queries", 0))

        if starts is not None:
            starts = self._admit_starts(starts, cfg.start_limit_tolerance)
            if starts is None:
                return self._failure(
                    call, PlanStatus.INVALID_INPUT, "start is outside the joint limits"
                )
        q_ref = None if starts is None else starts[0]
        sides = tuple(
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
        try:
            return self._plan(call, sides)
        except SidesExhaustedError as exc:
            status, message = _endpoint_failure(sides[exc.side], ("start", "goal")[exc.side])
            return self._failure(call, status, message)
        except SearchStopError as exc:
            return self._failure(call, exc.status, exc.message)

    # ----------------------------------------------------------------- steps
    def _call_config(self, timeout: Any, options: dict[str, Any]) -> CBiRRTConfig:
        cfg = self.config
        if options:
            known = {f.name for f in fields(CBiRRTConfig)}
            unknown = set(options) - known
            if unknown:
                raise TypeError(
                    f"unknown planner options {sorted(unknown)}; known: {sorted(known)}"
                )
            cfg = replace(cfg, **options)
        if timeout is not None:
            if (
                isinstance(timeout, bool)
                or not isinstance(timeout, (int, float))
                or not timeout > 0
            ):
                raise ValueError(f"timeout must be a positive number of seconds, got {timeout!r}")
            cfg = replace(cfg, timeout=float(timeout))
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

    def _failure(self, call: _Call, status: PlanStatus, message: str) -> PlanningResult:
        logger.debug("planning failed: %s (%s)", status.name, message)
        return PlanningResult(
            status=status,
            message=message,
            iterations=call.iterations,
            planning_time=time.perf_counter() - call.t0,
            collision_checks=call.validator.checks,
            stats={"clearance_queries": float(call.certificate_samples)},
        )

    def _plan(self, call: _Call, sides: tuple[EndpointSet, EndpointSet]) -> PlanningResult:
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
        first = trees[0].path_to_root(i)[::-1]
        second = trees[1].path_to_root(j)
        if space.distance(first[-1], second[0]) < 1e-12:
            second = second[1:]
        raw = np.vstack([first, second])
        labels = (trees[0].label(i), trees[1].label(j))
        checks_search = call.validator.checks

        t = time.perf_counter()
        path, shortcuts = self._smooth(call, raw, search) if cfg.smoothing else (raw, 0)
        t_smooth = time.perf_counter() - t

        t = time.perf_counter()
        path = self._validate(call, path, depth=0)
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

    def _smooth(self, call: _Call, raw: np.ndarray, search: BiTreeSearch) -> tuple[np.ndarray, int]:
        """Shorten the raw tree path; returns (path, random shortcuts applied).

        Unconstrained paths keep only the needed waypoints (greedy farthest-reachable jumps
        checked at the search resolution); each jump is then certified within a small
        budget, and a jump that does not certify is split at the middle raw waypoint, down
        to single tree edges (those are validated, or repaired, with the rest of the path).
        Then up to ``shortcut_iterations`` random shortcuts, each certified the same way.
        Constrained paths are only shortened by random projected shortcuts.
        """
        cfg, space = call.cfg, self.space
        accept = self._shortcut_acceptor(call)
        path = raw
        if call.projector is None:
            path = remove_collinear(space, raw)

            def coarse_ok(a: np.ndarray, b: np.ndarray) -> bool:
                return call.validator.segment_valid(
                    a, b, check_end=False, max_displacement=cfg.search_displacement
                )

            keep = greedy_vertex_pass(path, coarse_ok, deadline=call.deadline, indices=True)
            out = [path[0]]
            for i, j in itertools.pairwise(keep):
                out.extend(self._certified_span(call, path, int(i), int(j), coarse_ok, accept))
            path = np.array(out)
        shortcuts = 0
        if cfg.shortcut_iterations > 0 and len(path) > 2:
            path, shortcuts = shortcut_path(
                path,
                call.validator,
                call.rng,
                iterations=cfg.shortcut_iterations,
                deadline=call.deadline,
                abort_fn=call.abort_fn,
                local_path=None if call.projector is None else search.local_path,
                max_displacement=cfg.search_displacement,
                accept=accept,
                patience=cfg.shortcut_patience,
            )
        return path, shortcuts

    def _certified_span(self, call, path, i, j, coarse_ok, accept) -> list[np.ndarray]:
        """Waypoints after path[i] up to path[j]: one jump if it certifies, else split."""
        if j == i + 1:
            return [path[j]]
        if time.perf_counter() > call.deadline:
            return list(path[i + 1 : j + 1])  # the validation that follows reports the timeout
        a, b = path[i], path[j]
        if coarse_ok(a, b) and (accept is None or accept(a, b)):
            return [b]
        mid = (i + j) // 2
        return self._certified_span(call, path, i, mid, coarse_ok, accept) + self._certified_span(
            call, path, mid, j, coarse_ok, accept
        )

    def _shortcut_acceptor(self, call: _Call) -> Callable[[np.ndarray, np.ndarray], bool] | None:
        """With a certifier, shortcuts must certify within a small budget (no grazing)."""
        cert, budget = call.certifier, call.cfg.shortcut_certify_budget
        if cert is None or budget <= 0:
            return None

        def accept(a: np.ndarray, b: np.ndarray) -> bool:
            ok, _ = cert.certify_segment(a, b, call.deadline, budget)
            return ok

        return accept

    # ----------------------------------------------------------------- final validation
    def _segment_ok(self, call: _Call, a: np.ndarray, b: np.ndarray) -> bool:
        """Certify (or check at the final resolution) one segment of the final path."""
        if call.certifier is None:
            return call.validator.segment_valid(a, b, check_end=True)
        ok, why = call.certifier.certify_segment(a, b, call.deadline)
        if why == "timeout":
            raise SearchStopError(PlanStatus.TIMEOUT, "timeout while certifying the path")
        if not ok:
            logger.debug("certification failed: %s", why)
        return ok

    def _validate(self, call: _Call, path: np.ndarray, depth: int) -> np.ndarray:
        """Validate every segment of ``path``; re-plan failing ones. Returns the final path."""
        out = [path[0]]
        for k in range(len(path) - 1):
            _poll(call)
            a, b = path[k], path[k + 1]
            if self._segment_ok(call, a, b):
                out.append(b)
                continue
            if depth >= call.cfg.max_repair_depth:
                raise SearchStopError(
                    PlanStatus.CERTIFICATION_FAILED,
                    f"segment {k} of the path could not be validated or repaired",
                )
            logger.debug("segment %d failed final validation; re-planning it", k)
            call.repairs += 1
            piece = self._replan_segment(call, a, b)
            piece = self._validate(call, piece, depth + 1)
            out.extend(piece[1:])
        return np.array(out)

    def _replan_segment(self, call: _Call, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """A path a → b from a strict (non-lazy) search, lightly shortcut."""
        space = self.space
        trees = (Tree(space), Tree(space))
        trees[0].add_root(a, 0)
        trees[1].add_root(b, 0)
        search = call.search(space, strict=True)
        fixed = tuple(EndpointSet(call.validator, configurations=q[None, :]) for q in (a, b))
        try:
            i, j = search.run(trees, fixed, direct=False)
        finally:
            call.iterations += search.iterations
        first = trees[0].path_to_root(i)[::-1]
        second = trees[1].path_to_root(j)
        if space.distance(first[-1], second[0]) < 1e-12:
            second = second[1:]
        return np.vstack([first, second])


def _poll(call: _Call) -> None:
    """Raise SearchStopError when the call's deadline passed or its abort_fn fired."""
    if time.perf_counter() > call.deadline:
        raise SearchStopError(PlanStatus.TIMEOUT, "timeout while validating the path")
    if call.abort_fn is not None and call.abort_fn():
        raise SearchStopError(PlanStatus.ABORTED, "aborted while validating the path")

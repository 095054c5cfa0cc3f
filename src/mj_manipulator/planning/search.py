"""The bidirectional tree search (RRT-Connect with projection) behind CBiRRT."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from mj_manipulator.planning.constraints import ConstraintProjector
from mj_manipulator.planning.endpoints import EndpointSet
from mj_manipulator.planning.joint_space import JointSpace
from mj_manipulator.planning.motion_validator import MotionValidator
from mj_manipulator.planning.result import PlanStatus
from mj_manipulator.planning.retreat import Retreat
from mj_manipulator.planning.tree import Tree


class SearchStopError(Exception):
    """Raised inside the search when it must end without a path (timeout, abort, ...)."""

    def __init__(self, status: PlanStatus, message: str = "") -> None:
        super().__init__(message or status.value)
        self.status = status
        self.message = message or status.value


class SidesExhaustedError(SearchStopError):
    """A start or goal side ran out of candidate configurations before any became a root."""

    def __init__(self, side: int) -> None:
        super().__init__(PlanStatus.GOAL_UNREACHABLE, "start side" if side == 0 else "goal side")
        self.side = side


@dataclass
class SearchSettings:
    """The knobs of one tree search (a subset of :class:`CBiRRTConfig`)."""

    step_size: float
    goal_bias: float
    max_iterations: int
    check_displacement: float
    constrained_step_size: float
    direct_connect_goals: int
    balance_trees: bool = True


class BiTreeSearch:
    """Grows a start tree and a goal tree until they connect.

    Edges are checked with ``validator`` at ``settings.check_displacement`` (m of robot
    motion between checks; coarser than the final resolution makes the search lazy — the
    returned path is validated again by the caller). With a ``projector`` every extension
    is a sequence of short steps projected onto the constraint set. With a ``retreat``,
    every root (fixed or sampled) first grows a straight end-effector retreat.
    """

    def __init__(
        self,
        space: JointSpace,
        validator: MotionValidator,
        settings: SearchSettings,
        rng: np.random.Generator,
        deadline: float,
        abort_fn: Callable[[], bool] | None = None,
        projector: ConstraintProjector | None = None,
        edge_check: Callable[[np.ndarray, np.ndarray], bool] | None = None,
        retreat: Retreat | None = None,
    ) -> None:
        self.space = space
        self.retreat = retreat
        self.edge_check = edge_check
        self.validator = validator
        self.settings = settings
        self.rng = rng
        self.deadline = deadline
        self.abort_fn = abort_fn
        self.projector = projector
        self.iterations = 0
        self.ik_time = 0.0

    # ----------------------------------------------------------------- clock
    def poll(self) -> None:
        """Raise SearchStopError when time is up or the caller aborted."""
        if time.perf_counter() > self.deadline:
            raise SearchStopError(PlanStatus.TIMEOUT, f"timeout after {self.iterations} iterations")
        if self.abort_fn is not None and self.abort_fn():
            raise SearchStopError(PlanStatus.ABORTED, f"aborted after {self.iterations} iterations")

    # ----------------------------------------------------------------- local steps
    def edge_valid(self, q_from: np.ndarray, q_to: np.ndarray) -> bool:
        """Check of a new edge (end configuration included): the search-resolution check,
        then ``edge_check`` when one was given (e.g. a continuous certificate)."""
        if not self.validator.segment_valid(
            q_from, q_to, max_displacement=self.settings.check_displacement
        ):
            return False
        return self.edge_check is None or self.edge_check(q_from, q_to)

    def step_toward(self, q_from: np.ndarray, q_to: np.ndarray) -> tuple[np.ndarray | None, bool]:
        """One valid step toward ``q_to``: (q_new, reached), or (None, False) when blocked."""
        space, s = self.space, self.settings
        if self.projector is None:
            q_new, reached = space.steer(q_from, q_to, s.step_size)
        else:
            q_try, reached = space.steer(q_from, q_to, s.constrained_step_size)
            q_new = self.projector.project(q_try)
            if q_new is None:
                return None, False
            if not reached:
                # keep projected steps short and making progress toward the target
                if space.distance(q_new, q_to) >= space.distance(q_from, q_to) - 1e-9:
                    return None, False
                if space.distance(q_from, q_new) > 2.0 * s.constrained_step_size:
                    return None, False
        if not self.edge_valid(q_from, q_new):
            return None, False
        return q_new, reached

    def extend(self, tree: Tree, q_target: np.ndarray) -> tuple[int | None, bool]:
        """Grow ``tree`` toward ``q_target`` by about ``step_size``; (new node, reached)."""
        i = tree.nearest(q_target)
        if self.projector is None:
            q_new, reached = self.step_toward(tree.node(i), q_target)
            return (None, False) if q_new is None else (tree.add(q_new, i), reached)
        s = self.settings
        budget = max(1, int(np.ceil(s.step_size / s.constrained_step_size)))
        last, reached = None, False
        for _ in range(budget):
            q_new, reached = self.step_toward(tree.node(i), q_target)
            if q_new is None:
                break
            i = last = tree.add(q_new, i)
            if reached:
                break
        return last, reached

    def connect(self, tree: Tree, q_target: np.ndarray) -> tuple[int | None, bool]:
        """Grow ``tree`` greedily toward ``q_target``; (last node added, reached)."""
        i = tree.nearest(q_target)
        last = None
        while True:
            self.poll()
            q_new, reached = self.step_toward(tree.node(i), q_target)
            if q_new is None:
                return last, False
            i = last = tree.add(q_new, i)
            if reached:
                return last, True

    def local_path(self, q_from: np.ndarray, q_to: np.ndarray) -> np.ndarray | None:
        """Waypoints after ``q_from`` up to ``q_to`` (straight, or projected steps), or None."""
        if self.projector is None:
            return q_to[None, :].copy() if self.edge_valid(q_from, q_to) else None
        rows = []
        q = q_from
        n = self.space.distance(q_from, q_to) / self.settings.constrained_step_size
        for _ in range(4 * int(np.ceil(n)) + 4):
            q_new, reached = self.step_toward(q, q_to)
            if q_new is None:
                return None
            rows.append(q_new)
            if reached:
                return np.array(rows)
            q = q_new
        return None

    # ----------------------------------------------------------------- search
    def add_sampled_roots(self, tree: Tree, side: EndpointSet) -> list[int]:
        """Roots from one sampling round of a TSR side; returns their node indices."""
        t = time.perf_counter()
        roots = side.sample_roots(self.rng)
        self.ik_time += time.perf_counter() - t
        added = [tree.add_root(q, label) for q, label in roots]
        for i in added:
            self.grow_retreat(tree, i)
        return added

    def grow_retreat(self, tree: Tree, i: int) -> list[int]:
        """Add the end-effector retreats from node ``i`` (when there is a retreat); their tips."""
        if self.retreat is None:
            return []
        self.poll()
        tips = []
        for path in self.retreat.paths(tree.node(i).copy(), self.edge_valid):
            k = i
            for q in path:
                k = tree.add(q, k)
            tips.append(k)
        return tips

    def connect_tips(
        self,
        trees: tuple[Tree, Tree],
        tips: tuple[list[int], list[int]],
        roots: tuple[list[int], list[int]],
    ) -> tuple[int, int] | None:
        """Straight (or projected) connections between retreat tips and the other side's
        roots and tips, nearest pairs first (out of one narrow space, into the other)."""
        starts, goals = trees
        pairs = [(a, b) for a in tips[0] for b in tips[1] + roots[1]]
        pairs += [(a, b) for a in roots[0] for b in tips[1]]
        if not pairs:
            return None
        space = self.space
        dist = [space.distance(starts.node(a), goals.node(b)) for a, b in pairs]
        for n in np.argsort(dist, kind="stable")[: self.settings.direct_connect_goals]:
            a, b = pairs[int(n)]
            self.poll()
            piece = self.local_path(starts.node(a).copy(), goals.node(b))
            if piece is not None:
                k = a
                for q in piece[:-1]:
                    k = starts.add(q, k)
                return k, b
        return None

    def try_direct(self, trees: tuple[Tree, Tree]) -> tuple[int, int] | None:
        """Straight (or projected) connections from each start root to its nearest goals."""
        starts, goals = trees
        if len(starts) == 0 or len(goals) == 0:
            return None
        for i in range(len(starts)):
            qs = starts.node(i).copy()
            order = np.argsort(self.space.distances(goals.nodes, qs), kind="stable")
            for j in order[: self.settings.direct_connect_goals]:
                self.poll()
                piece = self.local_path(qs, goals.node(int(j)))
                if piece is not None:
                    k = i
                    for q in piece[:-1]:
                        k = starts.add(q, k)
                    return k, int(j)
        return None

    def run(
        self, trees: tuple[Tree, Tree], sides: tuple[EndpointSet, EndpointSet], *, direct: bool
    ) -> tuple[int, int]:
        """Grow until the trees meet; (start-tree node, goal-tree node) of the junction.

        The two nodes hold the same configuration, or the start node is the parent end of a
        straight edge to the goal node. Raises SearchStopError otherwise.
        """
        space, rng, s = self.space, self.rng, self.settings
        if direct:
            found = self.try_direct(trees)
            if found is not None:
                return found
            if self.retreat is not None:
                tips: tuple[list[int], list[int]] = ([], [])
                roots: tuple[list[int], list[int]] = ([], [])
                for k, tree in enumerate(trees):
                    for i in range(len(tree)):  # the roots (and what try_direct added)
                        if tree.is_root(i):
                            roots[k].append(i)
                            tips[k].extend(self.grow_retreat(tree, i))
                found = self.connect_tips(trees, tips, roots)
                if found is not None:
                    return found
        a = 0
        while True:
            self.poll()
            if self.iterations >= s.max_iterations:
                raise SearchStopError(
                    PlanStatus.MAX_ITERATIONS, f"no path within {s.max_iterations} iterations"
                )
            self.iterations += 1
            for k in (0, 1):  # new roots for TSR sides, interleaved with growth
                side, tree, other = sides[k], trees[k], trees[1 - k]
                if not side.is_sampled or side.exhausted:
                    continue
                if len(tree) and rng.random() >= s.goal_bias:
                    continue
                new = self.add_sampled_roots(tree, side)
                if new and len(other):
                    j, reached = self.connect(other, tree.node(new[0]))
                    if reached and j is not None:
                        return (new[0], j) if k == 0 else (j, new[0])
            empty = [k for k in (0, 1) if len(trees[k]) == 0]
            for k in empty:
                if sides[k].exhausted:
                    raise SidesExhaustedError(k)
            if empty:
                k = 1 - empty[0]
                if len(empty) == 1:
                    self.extend(trees[k], space.sample(rng))
                continue
            i_new, _ = self.extend(trees[a], space.sample(rng))
            if i_new is not None:
                j, reached = self.connect(trees[1 - a], trees[a].node(i_new))
                if reached and j is not None:
                    return (i_new, j) if a == 0 else (j, i_new)
            a = 1 - a
            if s.balance_trees and len(trees[a]) > 2 * len(trees[1 - a]):
                a = 1 - a  # grow the smaller tree: it is the one stuck in a narrow region

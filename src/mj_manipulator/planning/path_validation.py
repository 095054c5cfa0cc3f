"""Final validation of a CBiRRT path: certify every segment, re-plan the ones that fail."""

from __future__ import annotations

import itertools
import logging

import numpy as np

from mj_manipulator.planning.endpoints import EndpointSet
from mj_manipulator.planning.joint_space import JointSpace
from mj_manipulator.planning.plan_call import PlanCall
from mj_manipulator.planning.result import PlanStatus
from mj_manipulator.planning.search import SearchStopError
from mj_manipulator.planning.tree import Tree

logger = logging.getLogger(__name__)


def validate_path(
    call: PlanCall, space: JointSpace, path: np.ndarray, depth: int = 0
) -> np.ndarray:
    """Validate every segment of ``path``; re-plan failing ones. Returns the final path.

    Re-planned pieces are validated in turn, at most ``max_repair_depth`` levels deep;
    beyond that, or on timeout or abort, SearchStopError is raised.
    """
    out = [path[0]]
    verdicts = _batch_verdicts(call, path)
    for k in range(len(path) - 1):
        call.poll()
        a, b = path[k], path[k + 1]
        if verdicts[k] if verdicts is not None else _segment_ok(call, a, b):
            out.append(b)
            continue
        if depth >= call.cfg.max_repair_depth:
            raise SearchStopError(
                PlanStatus.CERTIFICATION_FAILED,
                f"segment {k} of the path could not be validated or repaired",
            )
        logger.debug("segment %d failed final validation; re-planning it", k)
        call.repairs += 1
        piece = _replan_segment(call, space, a, b)
        piece = validate_path(call, space, piece, depth + 1)
        out.extend(piece[1:])
    return np.array(out)


def _batch_verdicts(call: PlanCall, path: np.ndarray) -> list[bool] | None:
    """Certificate verdicts of every segment at once, when the certifier can batch them."""
    batch = getattr(call.certifier, "certify_segments", None)
    if batch is None or len(path) < 2:
        return None
    verdicts = batch(list(itertools.pairwise(path)), call.deadline)
    if any(why == "timeout" for _, why in verdicts):
        raise SearchStopError(PlanStatus.TIMEOUT, "timeout while certifying the path")
    for ok, why in verdicts:
        if not ok:
            logger.debug("certification failed: %s", why)
    return [ok for ok, _ in verdicts]


def _segment_ok(call: PlanCall, a: np.ndarray, b: np.ndarray) -> bool:
    """Certify (or check at the final resolution) one segment of the final path."""
    if call.certifier is None:
        return call.validator.segment_valid(a, b, check_end=True)
    ok, why = call.certifier.certify_segment(a, b, call.deadline)
    if why == "timeout":
        raise SearchStopError(PlanStatus.TIMEOUT, "timeout while certifying the path")
    if not ok:
        logger.debug("certification failed: %s", why)
    return ok


def _replan_segment(call: PlanCall, space: JointSpace, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A path a → b from a strict (non-lazy) search between the two configurations."""
    trees = (Tree(space), Tree(space))
    trees[0].add_root(a, 0)
    trees[1].add_root(b, 0)
    search = call.search(space, strict=True)
    fixed = (
        EndpointSet(call.validator, configurations=a[None, :]),
        EndpointSet(call.validator, configurations=b[None, :]),
    )
    try:
        i, j = search.run(trees, fixed, direct=False)
    finally:
        call.iterations += search.iterations
    return join_tree_paths(space, trees, i, j)


def join_tree_paths(space: JointSpace, trees: tuple[Tree, Tree], i: int, j: int) -> np.ndarray:
    """The path root of tree 0 → node i, then node j of tree 1 → its root (joint dropped once)."""
    first = trees[0].path_to_root(i)[::-1]
    second = trees[1].path_to_root(j)
    if space.distance(first[-1], second[0]) < 1e-12:
        second = second[1:]
    return np.vstack([first, second])

"""Shortening a raw CBiRRT tree path: greedy waypoint pass, certified jumps, random shortcuts."""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable

import numpy as np

from mj_manipulator.planning.joint_space import JointSpace
from mj_manipulator.planning.plan_call import PlanCall
from mj_manipulator.planning.search import BiTreeSearch
from mj_manipulator.planning.shortcut import greedy_vertex_pass, remove_collinear, shortcut_path

SegmentTest = Callable[[np.ndarray, np.ndarray], bool]


def smooth_path(
    call: PlanCall, space: JointSpace, raw: np.ndarray, search: BiTreeSearch
) -> tuple[np.ndarray, int]:
    """Shorten the raw tree path; returns (path, random shortcuts applied).

    Unconstrained paths keep only the needed waypoints (greedy farthest-reachable jumps
    checked at the search resolution); each jump is then certified within a small
    budget, and a jump that does not certify is split at the middle raw waypoint, down
    to single tree edges (those are validated, or repaired, with the rest of the path).
    Then up to ``shortcut_iterations`` random shortcuts, each certified the same way.
    Constrained paths are only shortened by random projected shortcuts.
    """
    cfg = call.cfg
    accept = _shortcut_acceptor(call)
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
            out.extend(_certified_span(call, path, int(i), int(j), coarse_ok, accept))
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


def _certified_span(
    call: PlanCall,
    path: np.ndarray,
    i: int,
    j: int,
    coarse_ok: SegmentTest,
    accept: SegmentTest | None,
) -> list[np.ndarray]:
    """Waypoints after path[i] up to path[j]: one jump if it certifies, else split."""
    if j == i + 1:
        return [path[j]]
    if time.perf_counter() > call.deadline:
        return list(path[i + 1 : j + 1])  # the validation that follows reports the timeout
    a, b = path[i], path[j]
    if coarse_ok(a, b) and (accept is None or accept(a, b)):
        return [b]
    mid = (i + j) // 2
    return _certified_span(call, path, i, mid, coarse_ok, accept) + _certified_span(
        call, path, mid, j, coarse_ok, accept
    )


def _shortcut_acceptor(call: PlanCall) -> SegmentTest | None:
    """With a certifier, shortcuts must certify within a small budget (no grazing)."""
    cert, budget = call.certifier, call.cfg.shortcut_certify_budget
    if cert is None or budget <= 0:
        return None

    def accept(a: np.ndarray, b: np.ndarray) -> bool:
        ok, _ = cert.certify_segment(a, b, call.deadline, budget)
        return ok

    return accept

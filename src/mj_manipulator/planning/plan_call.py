"""State of one CBiRRT call, shared by its search, smoothing, validation and repair."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from mj_manipulator.planning.cbirrt_config import CBiRRTConfig
from mj_manipulator.planning.certify import SegmentCertifier
from mj_manipulator.planning.constraints import ConstraintProjector
from mj_manipulator.planning.joint_space import JointSpace
from mj_manipulator.planning.motion_validator import MotionValidator
from mj_manipulator.planning.result import PlanStatus
from mj_manipulator.planning.retreat import Retreat
from mj_manipulator.planning.search import BiTreeSearch, SearchStopError


@dataclass
class PlanCall:
    """Per-call state: config, clock, generator, checks and the counters of one plan."""

    cfg: CBiRRTConfig
    t0: float
    deadline: float
    rng: np.random.Generator
    abort_fn: Callable[[], bool] | None
    validator: MotionValidator
    projector: ConstraintProjector | None
    certifier: SegmentCertifier | None
    iterations: int = 0
    ik_time: float = 0.0
    repairs: int = 0
    queries_at_start: int = 0
    retreat: Retreat | None = None

    @property
    def certificate_samples(self) -> int:
        """Configurations the certifier evaluated during this call."""
        return int(getattr(self.certifier, "queries", 0)) - self.queries_at_start

    def search(self, space: JointSpace, *, strict: bool) -> BiTreeSearch:
        """A tree search bound to this call's clock, generator and checks.

        A strict search checks edges at the final resolution and, with a certifier, only
        keeps edges that certify (used to re-plan segments that failed validation); it does
        not grow retreats.
        """
        edge_check: Callable[[np.ndarray, np.ndarray], bool] | None = None
        cert = self.certifier
        if strict and cert is not None:
            deadline = self.deadline

            def certified_edge(a: np.ndarray, b: np.ndarray) -> bool:
                return cert.certify_segment(a, b, deadline)[0]

            edge_check = certified_edge

        return BiTreeSearch(
            space,
            self.validator,
            self.cfg.search_settings(strict=strict),
            self.rng,
            self.deadline,
            self.abort_fn,
            self.projector,
            edge_check,
            None if strict else self.retreat,
        )

    def poll(self) -> None:
        """Raise SearchStopError when the deadline passed or ``abort_fn`` fired."""
        if time.perf_counter() > self.deadline:
            raise SearchStopError(PlanStatus.TIMEOUT, "timeout while validating the path")
        if self.abort_fn is not None and self.abort_fn():
            raise SearchStopError(PlanStatus.ABORTED, "aborted while validating the path")

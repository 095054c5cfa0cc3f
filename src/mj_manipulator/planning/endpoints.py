"""Start and goal sides of a plan: fixed configurations or configurations sampled from TSRs."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mj_manipulator.planning.constraints import ConstraintProjector
from mj_manipulator.planning.motion_validator import MotionValidator
from mj_manipulator.planning.result import PlanStatus

IKFunction = Callable[[np.ndarray, np.ndarray | None], Sequence[np.ndarray]]


@dataclass
class EndpointStats:
    """Why an endpoint side did or did not yield usable configurations."""

    candidates: int = 0
    out_of_limits: int = 0
    in_collision: int = 0
    violates_constraint: int = 0
    accepted: int = 0
    ik_calls: int = 0
    pose_samples: int = 0


def _is_point_tsr(tsr: Any) -> bool:
    Bw = getattr(tsr, "Bw", None)
    if Bw is None:
        return False
    Bw = np.asarray(Bw, dtype=float)
    return Bw.shape == (6, 2) and bool(np.all(Bw[:, 0] == Bw[:, 1]))


class EndpointSet:
    """A side of the search: yields (configuration, label) roots, lazily for TSR sides.

    ``label`` is the index of the configuration (configuration sides) or of the TSR that
    produced it (TSR sides). Configurations are screened for limits, constraints and
    validity before they become roots; the counts end up in ``stats``.
    """

    def __init__(
        self,
        validator: MotionValidator,
        *,
        configurations: np.ndarray | None = None,
        tsrs: Sequence[Any] | None = None,
        ik: IKFunction | None = None,
        projector: ConstraintProjector | None = None,
        max_roots_per_sample: int = 16,
        q_reference: np.ndarray | None = None,
    ) -> None:
        if (configurations is None) == (tsrs is None):
            raise ValueError("give exactly one of configurations or tsrs")
        if tsrs is not None and ik is None:
            raise ValueError("TSR endpoints need an ik function (the arm has no IK solver)")
        self.validator = validator
        self.configurations = configurations
        self.tsrs = list(tsrs) if tsrs is not None else None
        self.ik = ik
        self.projector = projector
        self.max_roots_per_sample = max(1, int(max_roots_per_sample))
        self.q_reference = q_reference
        self.stats = EndpointStats()
        self._point_done = np.zeros(len(self.tsrs) if self.tsrs else 0, dtype=bool)
        self._pending: list[tuple[np.ndarray, int]] = []

    @property
    def is_sampled(self) -> bool:
        """True for TSR sides (roots keep coming as the search runs)."""
        return self.tsrs is not None

    @property
    def exhausted(self) -> bool:
        """True when sampling cannot produce new roots (fixed side, or point TSRs all used)."""
        if self.tsrs is None:
            return True
        return not self._pending and bool(np.all(self._point_done))

    def _screen(self, q: np.ndarray) -> bool:
        st = self.stats
        st.candidates += 1
        if not self.validator.space.within_limits(q, tol=1e-9):
            st.out_of_limits += 1
            return False
        if self.projector is not None and not self.projector.satisfied(q):
            st.violates_constraint += 1
            return False
        if not self.validator.state_valid(q):
            st.in_collision += 1
            return False
        st.accepted += 1
        return True

    def fixed_roots(self) -> list[tuple[np.ndarray, int]]:
        """Screened fixed configurations with their indices."""
        if self.configurations is None:
            return []
        return [(q, i) for i, q in enumerate(self.configurations) if self._screen(q)]

    def _refill(self, rng: np.random.Generator) -> None:
        tsrs, ik = self.tsrs, self.ik
        if tsrs is None or ik is None:
            raise RuntimeError("only TSR sides (with an ik function) sample configurations")
        open_idx = np.flatnonzero(~self._point_done)
        k = int(open_idx[rng.integers(open_idx.size)])
        tsr = tsrs[k]
        if _is_point_tsr(tsr):
            self._point_done[k] = True
        pose = np.asarray(tsr.sample(rng), dtype=float)
        self.stats.pose_samples += 1
        self.stats.ik_calls += 1
        solutions = ik(pose, self.q_reference)
        self._pending.extend((np.asarray(q, dtype=float), k) for q in solutions)

    def sample_roots(self, rng: np.random.Generator) -> list[tuple[np.ndarray, int]]:
        """Up to ``max_roots_per_sample`` screened IK solutions of TSR samples, nearest first.

        Solutions of one pose sample are queued and released over successive calls, so a
        point TSR (a single pose) hands out all of its IK solutions before it is exhausted.
        """
        if self.tsrs is None:
            return []
        out: list[tuple[np.ndarray, int]] = []
        if not self._pending and not self.exhausted:
            self._refill(rng)
        while self._pending and len(out) < self.max_roots_per_sample:
            q, k = self._pending.pop(0)
            if self._screen(q):
                out.append((q, k))
        return out


def endpoint_failure(side: EndpointSet, which: str) -> tuple[PlanStatus, str]:
    """Status and message for a side (``which``: "start" or "goal") with no usable root."""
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

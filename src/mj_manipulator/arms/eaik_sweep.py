"""EAIK's redundancy sweeps: how a 6- or 7-DOF chain becomes closed-form 6-DOF solves.

A 6-DOF chain that EAIK decomposes is solved directly (:class:`_DirectSolve`). A 7-DOF
chain is made 6-DOF by locking one joint at a set of sampled values. Locking the first or
last joint needs only one EAIK robot, because the lock value moves the target instead of
the geometry (:class:`_EndJointSweep`); locking a middle joint needs one EAIK robot per
lock value, built lazily level by level (:class:`_RobotBankSweep`). Every robot is
self-tested on random poses after construction, because EAIK can report a decomposition
for a chain it then fails to solve (the iiwa with its elbow locked).
:func:`find_locked_joint_index` picks the joint to lock by measured coverage.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from typing import Protocol

import numpy as np
from eaik.pybindings import EAIK as _eaik  # noqa: N811

from mj_manipulator.arms.joint_ranges import TWO_PI, JointRanges
from mj_manipulator.arms.poe import PoEChain
from mj_manipulator.core.transforms import make_pose, pose_inverse, rotation_about

logger = logging.getLogger(__name__)

#: A locked-joint choice is accepted only if it solves at least this share of test poses.
MIN_LOCK_COVERAGE = 0.5
#: Residual bound used when self-testing a freshly built EAIK robot.
_SELF_TEST_TOL = 1e-8


class KinematicsNotDecomposableError(ValueError):
    """Raised when EAIK knows no subproblem decomposition for an arm's kinematics."""


class LockSweep(Protocol):
    """Exact joint solutions of a base-frame site pose at one refinement level of a sweep."""

    max_level: int

    def solve(self, T_bs: np.ndarray, level: int, q_lock: float | None) -> np.ndarray:
        """Non-least-squares rows (N x dof) at ``level``; ``q_lock`` is the locked joint's value."""
        ...


def _make_robot(
    H: np.ndarray, P: np.ndarray, R6T: np.ndarray, fixed: Sequence[tuple[int, float]] = ()
) -> _eaik.Robot:
    """An EAIK robot from N x 3 / (N+1) x 3 layouts, optionally with locked joints."""
    return _eaik.Robot(
        np.ascontiguousarray(H.T), np.ascontiguousarray(P.T), np.asarray(R6T, float),
        list(fixed), True,
    )  # fmt: skip


def lock_values(lower: float, upper: float, n: int, level: int) -> np.ndarray:
    """Lock values of one refinement level: midpoints of ``n * 2**level`` equal cells.

    Levels are disjoint (level L's points are odd multiples of the cell width over 2),
    so sweeping levels 0..L visits ``n * (2**(L+1) - 1)`` distinct values. Ranges wider
    than 2π are swept over 2π only (the aliases cover the rest). With ``n`` even, the
    centre of a symmetric range (often a degenerate value such as 0) is never used.
    """
    span = min(upper - lower, TWO_PI)
    cells = n * 2**level
    return lower + (np.arange(cells) + 0.5) * (span / cells)


def _recovers_poses(
    solve: Callable[[np.ndarray, np.ndarray], np.ndarray], chain: PoEChain, configs: np.ndarray
) -> bool:
    """True when ``solve(T, q)`` reaches FK(q) exactly for all but at most one ``q``."""
    hits = 0
    for q in configs:
        T = chain.fk(q)
        Q = solve(T, q)
        if Q.shape[0]:
            res = chain.pose_residual_batch(Q, chain.inner_target(T))
            hits += bool((res < _SELF_TEST_TOL).any())
    return hits >= len(configs) - 1


# ---------------------------------------------------------------------- redundancy sweeps
class _DirectSolve:
    """6-DOF: one EAIK robot, no sweep."""

    max_level = 0

    def __init__(self, H: np.ndarray, P: np.ndarray, R6T: np.ndarray) -> None:
        self.robot = _make_robot(H, P, R6T)
        if not self.robot.has_known_decomposition():
            raise KinematicsNotDecomposableError(
                f"EAIK knows no decomposition for this 6-DOF chain "
                f"({self.robot.get_kinematic_family()})"
            )
        configs = np.random.default_rng(0).uniform(-3.0, 3.0, size=(4, H.shape[0]))
        if not _recovers_poses(lambda T, q: self.solve(T, 0, None), PoEChain(H, P, R6T), configs):
            raise KinematicsNotDecomposableError("EAIK failed its self-test on this 6-DOF chain")

    def solve(self, T_bs: np.ndarray, level: int, q_lock: float | None) -> np.ndarray:
        """Every EAIK row of ``T_bs`` (``level`` and ``q_lock`` do not apply)."""
        # least-squares rows are kept: at singular poses some are exact, and callers
        # FK-check every row of this solver anyway
        return self.robot.calculate_IK(T_bs).Q


class _EndJointSweep:
    """Lock the first or last joint of a 7-DOF chain: one 6-DOF robot, moving targets."""

    def __init__(
        self,
        H: np.ndarray,
        P: np.ndarray,
        R6T: np.ndarray,
        k: int,
        lower: float,
        upper: float,
        n: int,
        max_level: int,
    ) -> None:
        N = H.shape[0]
        self.k, self.dof, self.n, self.max_level = k, N, n, max_level
        self.lower, self.upper = lower, upper
        self.h = H[k].copy()
        if k == N - 1:
            self.robot = _make_robot(H[:-1], P[:-1], np.eye(3))
            self._tail = make_pose(R6T)
            self._p_after = P[N]
        elif k == 0:
            P_sub = np.vstack([np.zeros((1, 3)), P[2:]])
            self.robot = _make_robot(H[1:], P_sub, R6T)
            self._p0, self._p1 = P[0], P[1]
        else:  # pragma: no cover - guarded by the caller
            raise ValueError("k must be the first or last joint")
        if not self.robot.has_known_decomposition():
            raise KinematicsNotDecomposableError(
                f"locking joint {k}: no decomposition ({self.robot.get_kinematic_family()})"
            )
        self._sub = slice(0, N - 1) if k == N - 1 else slice(1, N)  # the other joints
        self._levels: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._basis = self._lock_basis()
        configs = np.random.default_rng(0).uniform(max(lower, -3.0), min(upper, 3.0), (4, N))
        if not _recovers_poses(
            lambda T, q: self.solve(T, 0, float(q[k])), PoEChain(H, P, R6T), configs
        ):
            raise KinematicsNotDecomposableError(f"locking joint {k}: EAIK failed its self-test")

    def _lock_map(self, v: float) -> np.ndarray:
        """The matrix that maps the full target to the sub-robot target at lock value v."""
        R = rotation_about(self.h, v)
        if self.k == self.dof - 1:
            # T = T_sub @ Rot(h, v) Trans(P_N) R6T  ->  T_sub = T @ inv(...)
            return pose_inverse(make_pose(R, R @ self._p_after) @ self._tail)
        # T = Trans(P0) Rot(h, v) Trans(P1) @ T_sub  ->  T_sub = inv(...) @ T
        return pose_inverse(make_pose(R, self._p0 + R @ self._p1))

    def _lock_basis(self) -> np.ndarray:
        """(3, 16) basis B with map(v) = [1, cos v, sin v] @ B (the map is affine in both)."""
        m0, m_pi, m_half = (self._lock_map(v) for v in (0.0, math.pi, 0.5 * math.pi))
        const = 0.5 * (m0 + m_pi)
        return np.stack([const, 0.5 * (m0 - m_pi), m_half - const]).reshape(3, 16)

    def _level(self, level: int) -> tuple[np.ndarray, np.ndarray]:
        """Lock values of a level and their maps, (m,) and (m, 4, 4)."""
        entry = self._levels.get(level)
        if entry is None:
            vals = lock_values(self.lower, self.upper, self.n, level)
            W = np.ones((vals.shape[0], 3))
            W[:, 1] = np.cos(vals)
            W[:, 2] = np.sin(vals)
            entry = self._levels[level] = (
                vals,
                np.ascontiguousarray((W @ self._basis).reshape(-1, 4, 4)),
            )
        return entry

    def solve(self, T_bs: np.ndarray, level: int, q_lock: float | None) -> np.ndarray:
        """Exact rows over the level's lock values (plus ``q_lock`` at level 0, in range)."""
        vals, maps = self._level(level)
        last = self.k == self.dof - 1
        targets = list(T_bs @ maps if last else maps @ T_bs)
        if q_lock is not None and level == 0 and self.lower <= q_lock <= self.upper:
            extra = np.dot((1.0, math.cos(q_lock), math.sin(q_lock)), self._basis).reshape(4, 4)
            targets.append(T_bs @ extra if last else extra @ T_bs)
            vals = np.append(vals, q_lock)
        calc = self.robot.calculate_IK
        Qs, LSs = [], []
        for target in targets:
            sol = calc(target)
            Qs.append(sol.Q)
            LSs.append(sol.is_LS)
        counts = [q.shape[0] for q in Qs]
        rows = sum(counts)
        out = np.empty((rows, self.dof))
        if rows == 0:
            return out
        out[:, self._sub] = np.concatenate(Qs)
        out[:, self.k] = np.repeat(vals, counts)
        ls = np.concatenate(LSs)
        return out[~ls] if np.count_nonzero(ls) else out


class _RobotBankSweep:
    """Lock a middle joint: one locked 7-DOF EAIK robot per lock value (built lazily)."""

    def __init__(
        self,
        H: np.ndarray,
        P: np.ndarray,
        R6T: np.ndarray,
        k: int,
        lower: float,
        upper: float,
        n: int,
        max_level: int,
    ) -> None:
        self.H, self.P, self.R6T = H, P, R6T
        self.k, self.dof, self.n, self.max_level = k, H.shape[0], n, max_level
        self.lower, self.upper = lower, upper
        self.chain = PoEChain(H, P, R6T)
        self._levels: dict[int, list[_eaik.Robot]] = {}
        probe = _make_robot(H, P, R6T, [(k, float(lower + 0.3721 * (upper - lower)))])
        if not probe.has_known_decomposition():
            raise KinematicsNotDecomposableError(
                f"locking joint {k}: no decomposition ({probe.get_kinematic_family()})"
            )
        if not self._level(0):
            raise KinematicsNotDecomposableError(
                f"locking joint {k}: every locked EAIK robot failed its self-test"
            )

    def _self_test(self, robot: _eaik.Robot, value: float, rng: np.random.Generator) -> bool:
        """True when the locked robot recovers at least 3 of 4 random poses."""
        configs = rng.uniform(-math.pi, math.pi, size=(4, self.dof))
        configs[:, self.k] = value

        def solve(T: np.ndarray, q: np.ndarray) -> np.ndarray:
            sol = robot.calculate_IK(T)
            return sol.Q[~sol.is_LS] if sol.Q.shape[0] else sol.Q

        return _recovers_poses(solve, self.chain, configs)

    def _build(self, value: float, rng: np.random.Generator) -> _eaik.Robot | None:
        step = 1e-3 * (self.upper - self.lower)
        for attempt in range(3):
            v = float(min(value + attempt * step, self.upper))
            robot = _make_robot(self.H, self.P, self.R6T, [(self.k, v)])
            if robot.has_known_decomposition() and self._self_test(robot, v, rng):
                return robot
        logger.debug("lock value %.4f of joint %d failed its self-test; skipped", value, self.k)
        return None

    def _level(self, level: int) -> list[_eaik.Robot]:
        if level not in self._levels:
            rng = np.random.default_rng(level)
            vals = lock_values(self.lower, self.upper, self.n, level)
            robots = [self._build(float(v), rng) for v in vals]
            self._levels[level] = [r for r in robots if r is not None]
            logger.debug("built %d EAIK robots for level %d", len(robots), level)
        return self._levels[level]

    def solve(self, T_bs: np.ndarray, level: int, q_lock: float | None) -> np.ndarray:
        """Exact rows of every locked robot of the level (``q_lock`` does not apply)."""
        Qs, LSs = [], []
        for robot in self._level(level):
            sol = robot.calculate_IK(T_bs)
            Qs.append(sol.Q)
            LSs.append(sol.is_LS)
        if not Qs:
            return np.zeros((0, self.dof))
        Q = np.concatenate(Qs)
        ls = np.concatenate(LSs)
        return Q[~ls] if np.count_nonzero(ls) else Q


def make_lock_sweep(
    H: np.ndarray,
    P: np.ndarray,
    R6T: np.ndarray,
    k: int,
    lower: np.ndarray,
    upper: np.ndarray,
    n: int,
    max_level: int,
) -> _EndJointSweep | _RobotBankSweep:
    """The sweep that locks joint ``k`` of a 7-DOF chain at ``n * 2**level`` values per level."""
    if k in (0, H.shape[0] - 1):
        return _EndJointSweep(H, P, R6T, k, float(lower[k]), float(upper[k]), n, max_level)
    return _RobotBankSweep(H, P, R6T, k, float(lower[k]), float(upper[k]), n, max_level)


# ---------------------------------------------------------------------- locked-joint choice
def lock_coverage(
    H, P, joint_limits, k: int, *, n_lock_samples: int = 16, n_poses: int = 200, seed: int = 0
) -> float:
    """Share of random in-limit poses solved when joint ``k`` is locked (0 if it cannot be)."""
    H = np.asarray(H, float)
    P = np.asarray(P, float)
    lower, upper = (np.asarray(a, float) for a in joint_limits)
    try:
        sweep = make_lock_sweep(H, P, np.eye(3), k, lower, upper, n_lock_samples, 0)
    except KinematicsNotDecomposableError:
        return 0.0
    chain = PoEChain(H, P)
    ranges = JointRanges(lower, upper)
    rng = np.random.default_rng(seed)
    Ts = chain.fk_batch(rng.uniform(lower, upper, size=(n_poses, H.shape[0])))
    solved = 0
    for T in Ts:
        Q = sweep.solve(T, 0, None)
        if Q.shape[0] == 0:
            continue
        res = chain.pose_residual_batch(Q, chain.inner_target(T))
        _, valid = ranges.wrap(Q[res <= 1e-9])
        solved += bool(valid.any())
    return solved / n_poses


def find_locked_joint_index(
    H,
    P,
    joint_limits=None,
    *,
    n_lock_samples: int = 16,
    n_poses: int = 200,
    seed: int = 0,
) -> int | None:
    """For a 7-DOF chain, the joint to lock so the rest decomposes, chosen by measured coverage.

    Each joint whose locking leaves a decomposable 6-DOF chain is scored by the share of
    random in-limit poses it solves with ``n_lock_samples`` lock values; the best wins
    (ties go to the first or last joint, which are cheaper to sweep). Returns None when no
    joint reaches :data:`MIN_LOCK_COVERAGE`. ``joint_limits`` defaults to ±π.
    """
    H = np.asarray(H, float)
    P = np.asarray(P, float)
    if H.ndim != 2 or H.shape[1] != 3:
        raise ValueError(f"H must have shape (N, 3), got {H.shape}")
    n = H.shape[0]
    if n != 7:
        raise ValueError(f"find_locked_joint_index needs a 7-joint chain, got {n} joints")
    if joint_limits is None:
        joint_limits = (np.full(n, -math.pi), np.full(n, math.pi))
    scores = {}
    for k in range(n):
        scores[k] = lock_coverage(
            H, P, joint_limits, k, n_lock_samples=n_lock_samples, n_poses=n_poses, seed=seed
        )
    logger.debug("locked-joint coverage: %s", {k: round(v, 4) for k, v in scores.items()})
    best = max(scores, key=lambda k: (scores[k], k in (0, n - 1)))
    return best if scores[best] >= MIN_LOCK_COVERAGE else None

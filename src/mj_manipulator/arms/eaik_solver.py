"""Analytic IK through EAIK, with H/P read straight from the MuJoCo model.

6-DOF arms whose axes decompose (UR5e: three parallel inner axes) are solved in one
EAIK call. 7-DOF arms are made 6-DOF by locking one joint at a set of sampled values
(the redundancy sweep). EAIK rows are verified with a product-of-exponentials FK
(:mod:`.poe`) to ``position_tolerance`` / ``rotation_tolerance``, except on the 6-DOF
``solve_valid`` fast path, which trusts the rows EAIK reports as exact (measured exact to
2e-11, see :meth:`MuJoCoEAIKSolver._solve_valid_6`) and, when EAIK has no exact row,
keeps the least-squares rows that FK confirms, which solves singular poses.

Locking the first or last joint needs only one EAIK robot (the lock value moves the
target instead of the geometry), so any lock value is cheap and the current value of the
locked joint is always added to the sweep. Locking a middle joint needs one EAIK robot
per lock value (0.5-6 ms each to build); refinement levels are built lazily. Every
robot is self-tested on random poses after construction, because EAIK can report a
decomposition for a chain it then fails to solve (the iiwa with its elbow locked).
"""

from __future__ import annotations

import logging
import math

import mujoco
import numpy as np
from eaik.pybindings import EAIK as _eaik  # noqa: N811

from mj_manipulator.arms.chain_extraction import extract_chain
from mj_manipulator.arms.ik_frames import BaseFrameTarget, check_configuration, check_pose
from mj_manipulator.arms.joint_ranges import (
    TWO_PI,
    JointRanges,
    drop_duplicate_rows,
    order_by_distance,
    rows_by_distance,
)
from mj_manipulator.arms.poe import PoEChain
from mj_manipulator.core.transforms import rotation_about

logger = logging.getLogger(__name__)

#: A locked-joint choice is accepted only if it solves at least this share of test poses.
MIN_LOCK_COVERAGE = 0.5
#: Residual bound used when self-testing a freshly built EAIK robot.
_SELF_TEST_TOL = 1e-8


class KinematicsNotDecomposableError(ValueError):
    """Raised when EAIK knows no subproblem decomposition for an arm's kinematics."""


def _extract_hp(model, data, joint_ids, joint_qpos_indices, ee_site_id, base_body_id):
    """EAIK parameters of an arm: H (N x 3), P ((N+1) x 3), R6T (3 x 3), base frame, q = 0."""
    return extract_chain(
        model, data, joint_ids, joint_qpos_indices, ee_site_id, base_body_id, revolute_only=True
    )


def _make_robot(H: np.ndarray, P: np.ndarray, R6T: np.ndarray, fixed=()) -> _eaik.Robot:
    """An EAIK robot from N x 3 / (N+1) x 3 layouts, optionally with locked joints."""
    return _eaik.Robot(
        np.ascontiguousarray(H.T), np.ascontiguousarray(P.T), np.asarray(R6T, float),
        list(fixed), True,
    )  # fmt: skip


def _affine(R: np.ndarray, p: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = p
    return T


def _inverse(T: np.ndarray) -> np.ndarray:
    Ti = np.eye(4)
    Ti[:3, :3] = T[:3, :3].T
    Ti[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return Ti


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


def _recovers_poses(solve, chain: PoEChain, configs: np.ndarray) -> bool:
    """True when ``solve(T, q)`` reaches FK(q) exactly for all but at most one ``q``."""
    hits = 0
    for q in configs:
        T = chain.fk(q)
        Q = solve(T, q)
        if Q.shape[0]:
            res = chain.pose_residual_batch(Q, chain.inner_target(T))
            hits += bool((res < _SELF_TEST_TOL).any())
    return hits >= len(configs) - 1


class _Gather:
    """``.copy()`` of a fixed set of entries of a live array (non-contiguous qpos)."""

    def __init__(self, array: np.ndarray, indices: np.ndarray) -> None:
        self.array, self.indices = array, indices

    def copy(self) -> np.ndarray:
        return self.array[self.indices]

    def tobytes(self) -> bytes:
        return self.array[self.indices].tobytes()


# ---------------------------------------------------------------------- redundancy sweeps
class _DirectSolve:
    """6-DOF: one EAIK robot, no sweep."""

    max_level = 0

    def __init__(self, H, P, R6T) -> None:
        self.robot = _make_robot(H, P, R6T)
        if not self.robot.has_known_decomposition():
            raise KinematicsNotDecomposableError(
                f"EAIK knows no decomposition for this 6-DOF chain "
                f"({self.robot.get_kinematic_family()})"
            )
        configs = np.random.default_rng(0).uniform(-3.0, 3.0, size=(4, H.shape[0]))
        if not _recovers_poses(lambda T, q: self.solve(T, 0, None), PoEChain(H, P, R6T), configs):
            raise KinematicsNotDecomposableError("EAIK failed its self-test on this 6-DOF chain")

    def solve(self, T_bs: np.ndarray, level: int, q_lock: float | None):
        # least-squares rows are kept: at singular poses some are exact, and callers
        # FK-check every row of this solver anyway
        return self.robot.calculate_IK(T_bs).Q


class _EndJointSweep:
    """Lock the first or last joint of a 7-DOF chain: one 6-DOF robot, moving targets."""

    def __init__(self, H, P, R6T, k: int, lower: float, upper: float, n: int, max_level: int):
        N = H.shape[0]
        self.k, self.dof, self.n, self.max_level = k, N, n, max_level
        self.lower, self.upper = lower, upper
        self.h = H[k].copy()
        if k == N - 1:
            self.robot = _make_robot(H[:-1], P[:-1], np.eye(3))
            self._tail = _affine(R6T, np.zeros(3))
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
        self._others = np.array([j for j in range(N) if j != k])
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
            return _inverse(_affine(R, R @ self._p_after) @ self._tail)
        # T = Trans(P0) Rot(h, v) Trans(P1) @ T_sub  ->  T_sub = inv(...) @ T
        return _inverse(_affine(R, self._p0 + R @ self._p1))

    def _lock_basis(self) -> np.ndarray:
        """(3, 16) basis B with map(v) = [1, cos v, sin v] @ B (the map is affine in both)."""
        m0, m_pi, m_half = (self._lock_map(v) for v in (0.0, math.pi, 0.5 * math.pi))
        const = 0.5 * (m0 + m_pi)
        return np.stack([const, 0.5 * (m0 - m_pi), m_half - const]).reshape(3, 16)

    def _level(self, level: int) -> tuple[np.ndarray, np.ndarray]:
        """Lock values of a level and their weights [1, cos, sin], with one spare row."""
        if level not in self._levels:
            vals = lock_values(self.lower, self.upper, self.n, level)
            W = np.ones((vals.shape[0] + 1, 3))
            W[:-1, 1] = np.cos(vals)
            W[:-1, 2] = np.sin(vals)
            self._levels[level] = (np.append(vals, np.nan), W)
        return self._levels[level]

    def solve(self, T_bs: np.ndarray, level: int, q_lock: float | None) -> np.ndarray:
        vals, W = self._level(level)
        if q_lock is not None and level == 0 and self.lower <= q_lock <= self.upper:
            vals, W = vals.copy(), W.copy()
            vals[-1] = q_lock
            W[-1, 1], W[-1, 2] = math.cos(q_lock), math.sin(q_lock)
        else:
            vals, W = vals[:-1], W[:-1]
        maps = (W @ self._basis).reshape(-1, 4, 4)
        targets = T_bs @ maps if self.k == self.dof - 1 else maps @ T_bs
        robot = self.robot
        Qs, LSs = [], []
        for tgt in targets:
            sol = robot.calculate_IK(tgt)
            Qs.append(sol.Q)
            LSs.append(sol.is_LS)
        counts = [q.shape[0] for q in Qs]
        if not any(counts):
            return np.zeros((0, self.dof))
        exact = ~np.concatenate(LSs)
        out = np.empty((exact.shape[0], self.dof))
        out[:, self._others] = np.concatenate([q for q in Qs if q.shape[0]])
        out[:, self.k] = np.repeat(vals, counts)
        return out[exact]


class _RobotBankSweep:
    """Lock a middle joint: one locked 7-DOF EAIK robot per lock value (built lazily)."""

    def __init__(self, H, P, R6T, k: int, lower: float, upper: float, n: int, max_level: int):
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
        Qs, LSs = [], []
        for robot in self._level(level):
            sol = robot.calculate_IK(T_bs)
            Q = sol.Q
            if Q.shape[0]:
                Qs.append(Q)
                LSs.append(sol.is_LS)
        if not Qs:
            return np.zeros((0, self.dof))
        return np.concatenate(Qs)[~np.concatenate(LSs)]


def _make_sweep(H, P, R6T, k: int, lower, upper, n: int, max_level: int):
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
        sweep = _make_sweep(H, P, np.eye(3), k, lower, upper, n_lock_samples, 0)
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


# ---------------------------------------------------------------------- the solver
class MuJoCoEAIKSolver:
    """Analytic IK (EAIK) for a 6- or 7-DOF revolute arm of a MuJoCo model.

    Poses are EE poses in the world frame (``Arm.get_ee_pose`` convention, so including
    ``tcp_offset``); the base body's live world pose is read from ``data.xpos``/``xmat``
    on every call (kept current by ``mj_forward``/``mj_step``). Solutions are
    joint vectors in the arm's order, nearest to ``q_init`` first (default: the arm's
    live configuration). Revolute values are moved into the joint range by multiples of
    2π, to the in-limit alias nearest ``q_init`` (``aliases=True`` lists every alias).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        joint_ids,
        joint_qpos_indices,
        ee_site_id: int,
        base_body_id: int,
        joint_limits,
        fixed_joint_index: int | None = None,
        n_lock_samples: int = 8,
        tcp_offset: np.ndarray | None = None,
        *,
        max_refinements: int = 4,
        position_tolerance: float = 1e-9,
        rotation_tolerance: float = 1e-9,
    ) -> None:
        self.model = model
        self.data = data
        self.joint_ids = [int(j) for j in joint_ids]
        self.joint_qpos_indices = np.asarray(joint_qpos_indices, dtype=int).reshape(-1)
        first = int(self.joint_qpos_indices[0]) if self.joint_qpos_indices.size else 0
        contiguous = np.array_equal(
            self.joint_qpos_indices, np.arange(first, first + self.joint_qpos_indices.size)
        )
        # a live view when the arm's qpos entries are contiguous (a slice, not a gather)
        self._qpos = (
            data.qpos[first : first + self.joint_qpos_indices.size]
            if contiguous
            else _Gather(data.qpos, self.joint_qpos_indices)
        )
        H, P, R6T = _extract_hp(
            model, data, self.joint_ids, self.joint_qpos_indices, ee_site_id, base_body_id
        )
        self.H, self.P, self.R6T = H, P, R6T
        self.dof = H.shape[0]
        if self.dof not in (6, 7):
            raise ValueError(f"MuJoCoEAIKSolver supports 6 or 7 joints, got {self.dof}")
        lower, upper = (np.asarray(a, dtype=float).reshape(-1) for a in joint_limits)
        if lower.shape != (self.dof,) or upper.shape != (self.dof,):
            raise ValueError(
                f"joint_limits must be (lower, upper) arrays of length {self.dof}, got "
                f"{lower.shape} and {upper.shape}"
            )
        self.ranges = JointRanges(lower, upper)
        if n_lock_samples < 2:
            raise ValueError(f"n_lock_samples must be >= 2, got {n_lock_samples}")
        if max_refinements < 0:
            raise ValueError(f"max_refinements must be >= 0, got {max_refinements}")
        if position_tolerance <= 0 or rotation_tolerance <= 0:
            raise ValueError("position_tolerance and rotation_tolerance must be > 0")
        self.position_tolerance = float(position_tolerance)
        self.rotation_tolerance = float(rotation_tolerance)
        self.chain = PoEChain(H, P, R6T)
        self.frame = BaseFrameTarget(model, data, base_body_id, tcp_offset)
        self.n_lock_samples = int(n_lock_samples)
        if self.dof == 6:
            if fixed_joint_index is not None:
                raise ValueError("fixed_joint_index applies to 7-DOF arms only")
            self.fixed_joint_index = None
            self._sweep = _DirectSolve(H, P, R6T)
        else:
            if fixed_joint_index is None:
                fixed_joint_index = find_locked_joint_index(H, P, (lower, upper))
                if fixed_joint_index is None:
                    raise KinematicsNotDecomposableError(
                        "no joint of this 7-DOF arm can be locked to a decomposable 6-DOF chain"
                    )
                logger.info("EAIK: locking joint index %d (measured)", fixed_joint_index)
            k = int(fixed_joint_index)
            if not 0 <= k < self.dof:
                raise ValueError(f"fixed_joint_index must be in [0, {self.dof}), got {k}")
            self.fixed_joint_index = k
            self._sweep = _make_sweep(
                H, P, R6T, k, lower, upper, self.n_lock_samples, int(max_refinements)
            )
        self._max_level = 0 if self.dof == 6 else int(max_refinements)
        self._fast_6 = self.dof == 6 and self.ranges._all_revolute
        # caches of the 6-DOF fast path: (reference bytes, window start, q_ref - start,
        # both tiled per row count)
        # and (base pose key, world-frame EAIK robot or None)
        self._window: tuple = (b"", None, None, {})
        self._ones = np.ones(self.dof)
        self._world: tuple = ((b"", b""), None)

    # ------------------------------------------------------------------ helpers
    def _q_ref(self, q_init) -> np.ndarray:
        if q_init is None:
            return self._qpos.copy()
        return check_configuration(q_init, self.dof, "q_init")

    def _exact(self, T_bs: np.ndarray, Q: np.ndarray) -> np.ndarray:
        """Rows of ``Q`` whose FK reaches ``T_bs`` within the position/rotation tolerances."""
        if Q.shape[0] == 0:
            return Q
        target = self.chain.inner_target(T_bs)
        T = self.chain.inner_product_batch(Q)
        diff = np.abs(T[:, :3, :] - target[:3, :])
        if self.position_tolerance == self.rotation_tolerance:
            ok = diff.reshape(Q.shape[0], 12).max(axis=1) <= self.position_tolerance
        else:
            ok = (diff[:, :, 3].max(axis=1) <= self.position_tolerance) & (
                diff[:, :, :3].reshape(Q.shape[0], 9).max(axis=1) <= self.rotation_tolerance
            )
        return Q[ok]

    def _raw(self, T_bs: np.ndarray, level: int, q_ref: np.ndarray) -> np.ndarray:
        """Non-least-squares EAIK rows at one sweep level (not yet FK-checked)."""
        k = self.fixed_joint_index
        return self._sweep.solve(T_bs, level, None if k is None else float(q_ref[k]))

    def _check_max(self, max_solutions) -> int | None:
        if max_solutions is None:
            return None
        if isinstance(max_solutions, bool) or not isinstance(max_solutions, (int, np.integer)):
            raise TypeError(f"max_solutions must be an int or None, got {max_solutions!r}")
        if max_solutions < 1:
            raise ValueError(f"max_solutions must be >= 1, got {max_solutions}")
        return int(max_solutions)

    # ------------------------------------------------------------------ IKSolver
    def solve(
        self, pose, q_init=None, *, max_solutions: int | None = None, aliases: bool = False
    ) -> list[np.ndarray]:
        """Every exact solution (in limits or not), nearest to ``q_init`` first.

        Each in-limit solution appears once, as its 2π alias nearest ``q_init`` (with
        ``aliases=True``: with every in-limit 2π alias); out-of-limit ones once, as EAIK
        returned them. 7-DOF arms sweep every refinement level (the full
        grid of ``n_lock_samples * (2**(max_refinements + 1) - 1)`` lock values, plus the
        locked joint's ``q_init`` value when it is an end joint), so ``solve`` is a
        superset of ``solve_valid`` and costs correspondingly more.
        """
        T_bs = self.frame.site_in_base(check_pose(pose, "pose"))
        q_ref = self._q_ref(q_init)
        max_solutions = self._check_max(max_solutions)
        raw = [self._raw(T_bs, level, q_ref) for level in range(self._max_level + 1)]
        Q = self._exact(T_bs, np.concatenate(raw))
        Qw, valid = self.ranges.wrap(Q)
        Qw = drop_duplicate_rows(Qw)
        inside = (
            self.ranges.expand_aliases(Qw) if aliases else self.ranges.nearest_aliases(Qw, q_ref)
        )
        allq = np.concatenate([inside, drop_duplicate_rows(Q[~valid])])
        return order_by_distance(allq, q_ref, max_solutions)

    def solve_valid(
        self, pose, q_init=None, *, max_solutions: int | None = None, aliases: bool = False
    ) -> list[np.ndarray]:
        """Solutions inside the joint limits, nearest to ``q_init`` first.

        Joints whose range exceeds 2π are wrapped to the alias nearest ``q_init``; pass
        ``aliases=True`` to list every in-limit 2π alias of every solution instead.

        7-DOF arms sweep the coarse lock grid (``n_lock_samples`` values) and, only when
        it yields nothing valid, refine it (each level adds twice as many values, in
        between the previous ones) up to ``max_refinements`` times: the answer is the
        valid set of the first level that has one.
        """
        pose = check_pose(pose, "pose")
        if max_solutions is not None:
            max_solutions = self._check_max(max_solutions)
        if self._fast_6 and not aliases:
            return self._solve_valid_6(pose, q_init, max_solutions)
        T_bs = self.frame.site_in_base(pose)
        q_ref = self._q_ref(q_init)
        for level in range(self._max_level + 1):
            Qw, _ = self.ranges.wrap(self._raw(T_bs, level, q_ref))
            Qw = self._exact(T_bs, Qw)
            if Qw.shape[0] == 0:
                continue
            if max_solutions == 1:  # cheaper, same answer: no de-duplication
                return order_by_distance(self.ranges.nearest_aliases(Qw, q_ref), q_ref, 1)
            Qw = drop_duplicate_rows(Qw)
            if aliases:
                return order_by_distance(self.ranges.expand_aliases(Qw), q_ref, max_solutions)
            return order_by_distance(self.ranges.nearest_aliases(Qw, q_ref), q_ref, max_solutions)
        return []

    def _rebuild_world_robot(self, base_key: tuple[bytes, bytes]) -> None:
        """Re-express the chain in the world frame, EE offset included, for a base pose key.

        EAIK builds a 6-DOF robot in microseconds, so the fast path rebuilds it whenever
        the base moves and then takes world-frame EE poses as they are. A re-expressed
        chain that EAIK no longer decomposes (rounding) falls back to the base-frame
        robot and a pose transform per call.
        """
        R = np.frombuffer(base_key[0]).reshape(3, 3)  # the pose the key was read from
        H = self.H @ R.T
        P = self.P @ R.T
        P[0] += np.frombuffer(base_key[1])
        R6T = R @ self.R6T
        tcp = self.frame.tcp_offset
        if tcp is not None:
            P[-1] += R6T @ tcp[:3, 3]
            R6T = R6T @ tcp[:3, :3]
        robot = _make_robot(H, P, R6T)
        # one tuple, swapped in one assignment: safe for solvers shared between threads
        self._world = (base_key, robot if robot.has_known_decomposition() else None)

    def _solve_valid_6(self, pose: np.ndarray, q_init, max_solutions: int | None) -> list:
        """The 6-DOF ``solve_valid`` in as few numpy calls as possible.

        The EAIK robot is kept in the world frame (see :meth:`_rebuild_world_robot`).
        Rows EAIK reports as exact (not least-squares) are closed-form subproblem
        solutions and are trusted without an FK check: ``scripts/benchmark_ik.py`` checks
        every returned row, and 0 of 105,058 such rows, singular poses included, were off
        by more than 2e-11. Least-squares rows (branches that miss the pose) are FK-checked
        only when there is no exact row, as at singular poses (wrist or elbow straight),
        where some of them are exact and are kept. Then each joint moves to its in-limit
        2π alias nearest ``q_ref``, nearest rows first. Duplicate rows (only at exact
        singularities) are not merged.
        """
        frame = self.frame
        key = frame.base_key()
        world = self._world
        if key != world[0]:
            self._rebuild_world_robot(key)
            world = self._world
        if world[1] is not None:
            sol = world[1].calculate_IK(pose)
        else:
            sol = self._sweep.robot.calculate_IK(frame.site_in_base(pose))
        Q = sol.Q
        if True in sol.is_LS.tolist():
            ls = sol.is_LS
            Q = Q[~ls]
            if Q.shape[0] == 0:  # e.g. a singular pose: some least-squares rows are exact
                Q = self._exact(frame.site_in_base(pose), sol.Q[ls])
        if Q.shape[0] == 0:
            return []
        key = (
            self._qpos.tobytes()
            if q_init is None
            else check_configuration(q_init, self.dof, "q_init").tobytes()
        )
        window = self._window
        if key != window[0]:
            q_ref = np.frombuffer(key, dtype=float)
            ranges = self.ranges
            a = np.minimum(np.maximum(q_ref - math.pi, ranges._win_lo), ranges._win_hi)
            window = self._window = (key, a, q_ref - a, {})
        # JointRanges.nearest_in_limits and order_by_distance, unrolled: this path is
        # bound by numpy's per-call cost, which is ~3x lower for operands of one shape
        # and memory order, so the window start a and q_ref - a are kept tiled per row
        # count in EAIK's (Fortran) order
        n = Q.shape[0]
        tiles = window[3].get(n)
        if tiles is None:
            tiles = window[3][n] = (
                np.asfortranarray(np.tile(window[1], (n, 1))),
                np.asfortranarray(np.tile(window[2], (n, 1))),
            )
        r = Q - tiles[0]
        np.mod(r, TWO_PI, out=r)  # r - (q_ref - a) is the offset from q_ref
        out = r + tiles[0]
        offset = tiles[1]
        out, kept = self.ranges.fit_narrow(out)
        if kept is not None:
            r, offset = r[kept], window[2]
        if out.shape[0] <= 1:
            return list(out)
        r -= offset
        r *= r
        return rows_by_distance(out, np.dot(r, self._ones).tolist(), max_solutions)

    def __repr__(self) -> str:
        lock = "" if self.fixed_joint_index is None else f", locked={self.fixed_joint_index}"
        return f"MuJoCoEAIKSolver(dof={self.dof}{lock})"

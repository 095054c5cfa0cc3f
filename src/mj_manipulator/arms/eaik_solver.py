"""Analytic IK through EAIK, with H/P read straight from the MuJoCo model.

6-DOF arms whose axes decompose (UR5e: three parallel inner axes) are solved in one
EAIK call. 7-DOF arms are made 6-DOF by locking one joint at a set of sampled values
(the redundancy sweep). EAIK rows are verified with a product-of-exponentials FK
(:mod:`.poe`) to ``position_tolerance`` / ``rotation_tolerance``, except on the 6-DOF
``solve_valid`` fast path, which trusts the rows EAIK reports as exact (measured exact to
2e-11, see :meth:`MuJoCoEAIKSolver._solve_valid_6`) and, when EAIK has no exact row,
keeps the least-squares rows that FK confirms, which solves singular poses.

The sweeps and the choice of the locked joint live in :mod:`.eaik_sweep` (re-exported
here). Locking the first or last joint needs only one EAIK robot, so any lock value is
cheap and the current value of the locked joint is always added to the sweep; locking a
middle joint needs one EAIK robot per lock value (0.5-6 ms each to build), built lazily.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

import mujoco
import numpy as np

from mj_manipulator.arms.chain_extraction import extract_chain
from mj_manipulator.arms.eaik_sweep import (
    MIN_LOCK_COVERAGE,
    KinematicsNotDecomposableError,
    LockSweep,
    _DirectSolve,
    _make_robot,
    find_locked_joint_index,
    lock_coverage,
    lock_values,
    make_lock_sweep,
)
from mj_manipulator.arms.ik_frames import (
    BaseFrameTarget,
    check_configuration,
    check_joint_limits,
    check_pose,
)
from mj_manipulator.arms.joint_ranges import JointRanges, drop_duplicate_rows, order_by_distance
from mj_manipulator.arms.poe import PoEChain
from mj_manipulator.arms.solution_order import ReferenceWindows
from mj_manipulator.core.validation import integer, positive

__all__ = [
    "MIN_LOCK_COVERAGE",
    "KinematicsNotDecomposableError",
    "MuJoCoEAIKSolver",
    "find_locked_joint_index",
    "lock_coverage",
    "lock_values",
]

logger = logging.getLogger(__name__)


def _extract_hp(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    joint_ids: Sequence[int],
    joint_qpos_indices: np.ndarray | Sequence[int],
    ee_site_id: int,
    base_body_id: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """EAIK parameters of an arm: H (N x 3), P ((N+1) x 3), R6T (3 x 3), base frame, q = 0."""
    return extract_chain(
        model, data, joint_ids, joint_qpos_indices, ee_site_id, base_body_id, revolute_only=True
    )


class _Gather:
    """``.copy()`` of a fixed set of entries of a live array (non-contiguous qpos)."""

    def __init__(self, array: np.ndarray, indices: np.ndarray) -> None:
        self.array, self.indices = array, indices

    def copy(self) -> np.ndarray:
        """The gathered entries (a new array)."""
        return self.array[self.indices]

    def tobytes(self) -> bytes:
        """The gathered entries as bytes (a cache key)."""
        return self.array[self.indices].tobytes()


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
        lower, upper = check_joint_limits(joint_limits, self.dof)
        self.ranges = JointRanges(lower, upper)
        n_lock_samples = integer(n_lock_samples, "n_lock_samples", minimum=2)
        max_refinements = integer(max_refinements, "max_refinements", minimum=0)
        self.position_tolerance = positive(position_tolerance, "position_tolerance")
        self.rotation_tolerance = positive(rotation_tolerance, "rotation_tolerance")
        self.chain = PoEChain(H, P, R6T)
        self.frame = BaseFrameTarget(model, data, base_body_id, tcp_offset)
        self.n_lock_samples = n_lock_samples
        self.fixed_joint_index: int | None = None
        self._direct: _DirectSolve | None = None
        self._sweep: LockSweep
        if self.dof == 6:
            if fixed_joint_index is not None:
                raise ValueError("fixed_joint_index applies to 7-DOF arms only")
            self._direct = self._sweep = _DirectSolve(H, P, R6T)
        else:
            if fixed_joint_index is None:
                fixed_joint_index = find_locked_joint_index(H, P, (lower, upper))
                if fixed_joint_index is None:
                    raise KinematicsNotDecomposableError(
                        "no joint of this 7-DOF arm can be locked to a decomposable 6-DOF chain"
                    )
                logger.info("EAIK: locking joint index %d (measured)", fixed_joint_index)
            k = integer(fixed_joint_index, "fixed_joint_index")
            if not 0 <= k < self.dof:
                raise ValueError(f"fixed_joint_index must be in [0, {self.dof}), got {k}")
            self.fixed_joint_index = k
            self._sweep = make_lock_sweep(
                H, P, R6T, k, lower, upper, self.n_lock_samples, max_refinements
            )
        self._max_level = 0 if self.dof == 6 else max_refinements
        self._fast = self.ranges._all_revolute
        self._windows = ReferenceWindows(self.ranges) if self._fast else None
        # cache of the 6-DOF fast path: (base pose key, world-frame EAIK robot or None)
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

    def _check_max(self, max_solutions: int | None) -> int | None:
        if max_solutions is None:
            return None
        return integer(max_solutions, "max_solutions", minimum=1)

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
        if self._fast and not aliases:
            if self.dof == 6:
                return self._solve_valid_6(pose, q_init, max_solutions)
            return self._solve_valid_7(pose, q_init, max_solutions)
        return self._solve_valid_general(pose, q_init, max_solutions, aliases)

    def _solve_valid_general(
        self, pose: np.ndarray, q_init, max_solutions: int | None, aliases: bool
    ) -> list[np.ndarray]:
        """``solve_valid`` with every row FK-checked, wrapped, de-duplicated and aliased."""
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
            direct = self._direct
            assert direct is not None  # the fast path is 6-DOF only
            sol = direct.robot.calculate_IK(frame.site_in_base(pose))
        Q = sol.Q
        if True in sol.is_LS.tolist():
            ls = sol.is_LS
            Q = Q[~ls]
            if Q.shape[0] == 0:  # e.g. a singular pose: some least-squares rows are exact
                Q = self._exact(frame.site_in_base(pose), sol.Q[ls])
        windows = self._windows
        assert windows is not None  # the fast paths are all-revolute
        return windows.nearest(Q, self._reference_key(q_init), max_solutions, unique=False)

    def _reference_key(self, q_init) -> bytes:
        """The bytes of ``q_init`` (checked), or of the arm's live configuration."""
        if q_init is None:
            return self._qpos.tobytes()
        return check_configuration(q_init, self.dof, "q_init").tobytes()

    def _solve_valid_7(self, pose: np.ndarray, q_init, max_solutions: int | None) -> list:
        """The 7-DOF ``solve_valid``: the locked-joint sweep's exact rows, nearest first.

        Rows EAIK reports as exact are trusted without an FK check, as on the 6-DOF path:
        ``scripts/benchmark_ik.py`` checks every returned row, and 0 of 476,304 exact rows
        of the iiwa 14's sweeps (231,480 on the Franka, 145,288 on the xArm 7; refinement
        level 1 and poses with a straight elbow or wrist included) were off by more than
        1e-9 (largest error 1.6e-12). The answer is the valid set of the first refinement
        level that has one, duplicates dropped, each row at its in-limit alias nearest
        ``q_ref`` (as :meth:`_solve_valid_general` computes it).
        """
        T_bs = self.frame.site_in_base(pose)
        key = self._reference_key(q_init)
        k = self.fixed_joint_index
        assert k is not None  # 7-DOF solvers always lock a joint
        q_lock = float(np.frombuffer(key, dtype=float)[k])
        windows = self._windows
        assert windows is not None
        for level in range(self._max_level + 1):
            out = windows.nearest(self._sweep.solve(T_bs, level, q_lock), key, max_solutions, True)
            if out:
                return out
        return []

    def __repr__(self) -> str:
        lock = "" if self.fixed_joint_index is None else f", locked={self.fixed_joint_index}"
        return f"MuJoCoEAIKSolver(dof={self.dof}{lock})"

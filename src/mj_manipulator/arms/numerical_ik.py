"""Numerical IK fallback for arms without an analytic decomposition (Gen3, xArm 7, ...).

Levenberg-Marquardt on the SE(3) pose error of a product-of-exponentials model read
from MuJoCo, with the damping of Sugihara (2011): ``lambda = E(q) + w_n`` where
``E = 0.5 |e|^2``, which steps like Gauss-Newton near a solution and like gradient descent
far from it. Joint limits are respected by projecting every iterate onto the limit box.
A batch of starts is run at once (vectorised): the reference configuration ``q_init`` plus
``n_restarts - 1`` random configurations drawn once, at construction, from a seeded
``numpy.random.Generator`` - so the same seed gives the same answers call after call.
Only if none converges are further batches drawn from the same generator.
"""

from __future__ import annotations

import logging
import math

import mujoco
import numpy as np

from mj_manipulator.arms.chain_extraction import extract_chain
from mj_manipulator.arms.ik_frames import (
    BaseFrameTarget,
    check_configuration,
    check_joint_limits,
    check_pose,
)
from mj_manipulator.arms.joint_ranges import JointRanges, order_by_distance
from mj_manipulator.arms.poe import PoEChain
from mj_manipulator.core.validation import integer, positive
from mj_manipulator.core.validation import seed as check_seed

logger = logging.getLogger(__name__)


_ANTI_ROWS = np.array([2, 0, 1])
_ANTI_COLS = np.array([1, 2, 0])


def rotation_error_vectors(R_target: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Rotation vectors ``log(R_target R^T)`` (base frame) for a (K, 3, 3) batch ``R``."""
    E = R_target @ R.transpose(0, 2, 1)
    v = 0.5 * (E - E.transpose(0, 2, 1))[:, _ANTI_ROWS, _ANTI_COLS]  # sin(angle) * axis
    cos = 0.5 * (np.einsum("kii->k", E) - 1.0)
    sin = np.sqrt(np.einsum("ij,ij->i", v, v))
    angle = np.arctan2(sin, cos)
    scale = np.divide(angle, sin, out=np.ones_like(sin), where=sin > 1e-12)
    out = v * scale[:, None]
    flipped = (sin < 1e-6) & (cos < 0.0)
    if flipped.any():  # rotation by ~π: the axis comes from the symmetric part
        for k in np.flatnonzero(flipped):
            S = 0.5 * (E[k] + np.eye(3))
            col = S[:, int(np.argmax(np.diag(S)))]
            out[k] = math.pi * col / np.linalg.norm(col)
    return out


class NumericalIKSolver:
    """Damped least-squares (Levenberg-Marquardt) IK with joint limits and seeded restarts.

    Same contract as :class:`~mj_manipulator.arms.eaik_solver.MuJoCoEAIKSolver`: poses are
    world-frame EE poses (with ``tcp_offset``), solutions are ordered by distance to
    ``q_init`` (default: the live configuration). Every returned solution is inside the
    joint limits and within ``position_tolerance`` (m) / ``rotation_tolerance`` (rad) of
    the target; solutions closer than ``duplicate_tolerance`` (rad, per joint) are merged.
    Being local, it returns the distinct solutions its starts converged to - a sample of
    the solution set, not all of it.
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
        tcp_offset: np.ndarray | None = None,
        *,
        n_restarts: int = 12,
        max_iterations: int = 60,
        max_batches: int = 3,
        patience: int = 5,
        position_tolerance: float = 1e-6,
        rotation_tolerance: float = 1e-5,
        duplicate_tolerance: float = 1e-3,
        damping: float = 1e-4,
        seed: int | np.random.Generator | None = 0,
    ) -> None:
        self.model = model
        self.data = data
        self.joint_ids = [int(j) for j in joint_ids]
        self.joint_qpos_indices = np.asarray(joint_qpos_indices, dtype=int).reshape(-1)
        H, P, R_tip = extract_chain(
            model, data, self.joint_ids, self.joint_qpos_indices, ee_site_id, base_body_id
        )
        self.chain = PoEChain(H, P, R_tip)
        self.dof = H.shape[0]
        self.ranges = JointRanges(*check_joint_limits(joint_limits, self.dof))
        self.n_restarts = integer(n_restarts, "n_restarts", minimum=1)
        self.max_iterations = integer(max_iterations, "max_iterations", minimum=1)
        self.max_batches = integer(max_batches, "max_batches", minimum=1)
        self.patience = integer(patience, "patience", minimum=1)
        self.position_tolerance = positive(position_tolerance, "position_tolerance")
        self.rotation_tolerance = positive(rotation_tolerance, "rotation_tolerance")
        self.duplicate_tolerance = positive(duplicate_tolerance, "duplicate_tolerance")
        self.damping = positive(damping, "damping")
        self.frame = BaseFrameTarget(model, data, base_body_id, tcp_offset)
        self._rng = np.random.default_rng(check_seed(seed))
        self._starts = self._draw_starts(self.n_restarts - 1)
        self._eye = np.eye(self.dof)

    # ------------------------------------------------------------------ internals
    def _draw_starts(self, n: int) -> np.ndarray:
        return self._rng.uniform(self.ranges.lower, self.ranges.upper, size=(n, self.dof))

    def _q_ref(self, q_init) -> np.ndarray:
        if q_init is None:
            return self.data.qpos[self.joint_qpos_indices].copy()
        return check_configuration(q_init, self.dof, "q_init")

    def _errors(self, T: np.ndarray, T_target: np.ndarray) -> np.ndarray:
        """Stacked [position; rotation-vector] errors (K, 6) from current to target."""
        e = np.empty((T.shape[0], 6))
        e[:, :3] = T_target[:3, 3] - T[:, :3, 3]
        e[:, 3:] = rotation_error_vectors(T_target[:3, :3], T[:, :3, :3])
        return e

    def _converged(self, e: np.ndarray) -> np.ndarray:
        pos = np.einsum("ij,ij->i", e[:, :3], e[:, :3])
        rot = np.einsum("ij,ij->i", e[:, 3:], e[:, 3:])
        return (pos <= self.position_tolerance**2) & (rot <= self.rotation_tolerance**2)

    def _run_batch(self, Q: np.ndarray, T_target: np.ndarray) -> np.ndarray:
        """Iterate LM on every row of ``Q``; returns the rows that converged.

        Converged rows are frozen. The batch stops when every row has converged, after
        ``max_iterations``, or ``patience`` iterations after the first row converged.
        """
        lo, hi = self.ranges.lower, self.ranges.upper
        Q = np.minimum(np.maximum(Q, lo), hi)
        done = np.zeros(Q.shape[0], bool)
        first = None
        for it in range(self.max_iterations):
            T, J = self.chain.fk_and_jacobian_batch(Q)
            e = self._errors(T, T_target)
            done |= self._converged(e)
            if done.any():
                if done.all():
                    break
                if first is None:
                    first = it
                elif it - first >= self.patience:
                    break
            energy = 0.5 * np.einsum("ij,ij->i", e, e)
            Jt = J.transpose(0, 2, 1)
            A = Jt @ J
            A += (energy + self.damping)[:, None, None] * self._eye
            dq = np.linalg.solve(A, Jt @ e[:, :, None])[..., 0]
            dq[done] = 0.0
            Q += dq
            np.maximum(Q, lo, out=Q)
            np.minimum(Q, hi, out=Q)
        return Q[done]

    def _distinct(self, Q: np.ndarray) -> np.ndarray:
        """Rows of ``Q`` with near-duplicates (same joint values modulo 2π) merged."""
        Qw, _ = self.ranges.wrap(Q)
        if Qw.shape[0] <= 1:
            return Qw
        D = np.abs(Qw[:, None, :] - Qw[None, :, :]).max(axis=2)
        keep: list[int] = []
        for i in range(Qw.shape[0]):
            if not keep or D[i, keep].min() > self.duplicate_tolerance:
                keep.append(i)
        return Qw[keep]

    def _solve(self, pose, q_init, max_solutions: int | None) -> list[np.ndarray]:
        if max_solutions is not None:
            max_solutions = integer(max_solutions, "max_solutions", minimum=1)
        T_bs = self.frame.site_in_base(check_pose(pose, "pose")).copy()
        q_ref = self._q_ref(q_init)
        starts = np.vstack([q_ref[None], self._starts])
        found = self._run_batch(starts, T_bs)
        batches = 1
        while found.shape[0] == 0 and batches < self.max_batches:
            found = self._run_batch(self._draw_starts(self.n_restarts), T_bs)
            batches += 1
        if found.shape[0] == 0:
            logger.debug("numerical IK: no start converged in %d batches", batches)
            return []
        distinct = self._distinct(found)
        if max_solutions == 1:
            return order_by_distance(self.ranges.nearest_aliases(distinct, q_ref), q_ref, 1)
        return order_by_distance(self.ranges.expand_aliases(distinct), q_ref, max_solutions)

    # ------------------------------------------------------------------ IKSolver
    def solve(self, pose, q_init=None, *, max_solutions: int | None = None) -> list[np.ndarray]:
        """Converged solutions, nearest to ``q_init`` first (all inside the joint limits)."""
        return self._solve(pose, q_init, max_solutions)

    def solve_valid(
        self, pose, q_init=None, *, max_solutions: int | None = None
    ) -> list[np.ndarray]:
        """Same as :meth:`solve`: the limit projection keeps every solution inside the limits."""
        return self._solve(pose, q_init, max_solutions)

    def __repr__(self) -> str:
        return f"NumericalIKSolver(dof={self.dof}, n_restarts={self.n_restarts})"

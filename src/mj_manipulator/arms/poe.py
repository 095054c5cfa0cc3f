"""Product-of-exponentials kinematics of a revolute serial chain, batched in numpy.

The chain is described the way EAIK expects it, in the arm's base frame at q = 0:

* ``H`` (N x 3): unit joint axes,
* ``P`` ((N+1) x 3): ``P[0]`` from the base origin to joint 1, ``P[i]`` from joint i to
  joint i+1, ``P[N]`` from the last joint to the tool frame,
* ``R_tip`` (3 x 3): tool orientation at q = 0.

Forward kinematics is ``T(q) = Trans(P0) * prod_i [Rot(h_i, q_i) Trans(P_i)] * Rot(R_tip)``.
Every factor is affine in ``(cos q_i, sin q_i)``, so a whole batch of configurations is
evaluated with a handful of vectorised numpy calls (no per-joint Python loop).
"""

from __future__ import annotations

import numpy as np

from mj_manipulator.core.transforms import make_pose, pose_inverse, skew
from mj_manipulator.core.validation import real_array, vector

_C1 = np.array([1, 2, 0])
_C2 = np.array([2, 0, 1])


class PoEChain:
    """Revolute serial chain in product-of-exponentials form with fast batched FK."""

    def __init__(self, H, P, R_tip=None) -> None:
        H = real_array(H, "H", shape=(-1, 3))
        n = H.shape[0]
        if n < 1:
            raise ValueError("H must hold at least one joint axis")
        P = real_array(P, "P", shape=(n + 1, 3))
        norms = np.linalg.norm(H, axis=1)
        if np.any(np.abs(norms - 1.0) > 1e-6):
            raise ValueError(f"H rows must be unit vectors, got norms {norms}")
        R_tip = np.eye(3) if R_tip is None else real_array(R_tip, "R_tip", shape=(3, 3))
        self.H = H.copy()
        self.P = P.copy()
        self.R_tip = R_tip.copy()
        self.dof = n
        # A_i(q) = M0_i + cos(q) Mc_i + sin(q) Ms_i  (4x4 each, flattened to 16).
        m0 = np.zeros((n, 4, 4))
        mcs = np.zeros((n, 2, 4, 4))
        for i in range(n):
            K = skew(H[i])
            K2 = K @ K
            base = np.eye(3) + K2
            m0[i, :3, :3] = base
            m0[i, :3, 3] = base @ P[i + 1]
            m0[i, 3, 3] = 1.0
            mcs[i, 0, :3, :3] = -K2
            mcs[i, 0, :3, 3] = -K2 @ P[i + 1]
            mcs[i, 1, :3, :3] = K
            mcs[i, 1, :3, 3] = K @ P[i + 1]
        self._m0 = m0.reshape(n, 16)
        self._mcs = mcs.reshape(n, 2, 16)
        self._head = make_pose(translation=P[0])
        self._tail = make_pose(R_tip)
        self._head_inv = pose_inverse(self._head)
        self._tail_inv = pose_inverse(self._tail)

    # ------------------------------------------------------------------ factors
    def factors(self, Q: np.ndarray) -> np.ndarray:
        """Per-joint 4x4 factors ``Rot(h_i, q_i) Trans(P_i)``, shape (K, N, 4, 4)."""
        K = Q.shape[0]
        cs = np.exp(1j * np.ascontiguousarray(Q)).view(np.float64).reshape(K, self.dof, 1, 2)
        A = (cs @ self._mcs)[:, :, 0, :]
        A += self._m0
        return A.reshape(K, self.dof, 4, 4)

    @staticmethod
    def _product(A: np.ndarray) -> np.ndarray:
        """Ordered product over axis 1 of a (K, N, 4, 4) stack, by pairwise reduction."""
        n = A.shape[1]
        if n == 6:
            B = A[:, 0::2] @ A[:, 1::2]
            return (B[:, 0] @ B[:, 1]) @ B[:, 2]
        if n == 7:
            B = A[:, 0:6:2] @ A[:, 1:6:2]
            return (B[:, 0] @ B[:, 1]) @ (B[:, 2] @ A[:, 6])
        while A.shape[1] > 1:
            n = A.shape[1]
            even = n - (n % 2)
            paired = A[:, 0:even:2] @ A[:, 1:even:2]
            A = paired if even == n else np.concatenate([paired, A[:, n - 1 : n]], axis=1)
        return A[:, 0]

    def inner_product_batch(self, Q: np.ndarray) -> np.ndarray:
        """``prod_i Rot(h_i, q_i) Trans(P_i)`` for each row of ``Q`` (no head/tail), (K, 4, 4)."""
        return self._product(self.factors(Q))

    # ------------------------------------------------------------------ FK
    def fk_batch(self, Q) -> np.ndarray:
        """Tool poses in the base frame for a (K, N) batch of configurations, shape (K, 4, 4)."""
        Q = real_array(Q, "Q", shape=(-1, self.dof))
        T = self.inner_product_batch(Q)
        return self._head @ T @ self._tail

    def fk(self, q) -> np.ndarray:
        """Tool pose (4x4) in the base frame at one configuration."""
        return self.fk_batch(vector(q, "q", self.dof)[None])[0]

    def inner_target(self, T_base_tool: np.ndarray) -> np.ndarray:
        """The pose the inner product must equal for the chain to reach ``T_base_tool``."""
        return self._head_inv @ T_base_tool @ self._tail_inv

    def pose_residual_batch(self, Q: np.ndarray, inner_target: np.ndarray) -> np.ndarray:
        """Largest absolute entry of ``T(q) - target`` per row (rotation and metres), (K,)."""
        T = self.inner_product_batch(Q)
        diff = T[:, :3, :] - inner_target[:3, :]
        return np.abs(diff).reshape(Q.shape[0], 12).max(axis=1)

    # ------------------------------------------------------------------ Jacobian
    def fk_and_jacobian_batch(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tool poses (K, 4, 4) and spatial Jacobians (K, 6, N), rows [linear; angular].

        The linear rows are the velocity of the tool origin and the angular rows the
        angular velocity, both expressed in the base frame.
        """
        A = self.factors(Q)
        K, n = Q.shape
        prefix = np.empty((K, n + 1, 4, 4))
        prefix[:, 0] = self._head
        for i in range(n):
            np.matmul(prefix[:, i], A[:, i], out=prefix[:, i + 1])
        T = prefix[:, n] @ self._tail
        axes = prefix[:, :n, :3, :3] @ self.H[:, :, None]  # (K, N, 3, 1) axes, base frame
        lever = T[:, None, :3, 3:] - prefix[:, :n, :3, 3:]  # (K, N, 3, 1) axis point -> tool
        J = np.empty((K, 6, n))
        # cross(axis, lever) via cyclic index shifts, written straight into the rows
        J[:, :3, :] = (axes[:, :, _C1, 0] * lever[:, :, _C2, 0]).transpose(0, 2, 1)
        J[:, :3, :] -= (axes[:, :, _C2, 0] * lever[:, :, _C1, 0]).transpose(0, 2, 1)
        J[:, 3:, :] = axes[..., 0].transpose(0, 2, 1)
        return T, J

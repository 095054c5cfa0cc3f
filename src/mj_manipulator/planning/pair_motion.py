"""How fast a certified geom pair's distance can change along a straight joint-space segment.

For a pair whose downstream geom is moved by the joints ``lo+1..hi`` (the ``mask``), the
distance changes by at most the smaller of:

1. the lever-arm bound Σ_k r_k |Δq_k|, with r_k the smaller of the configuration-free
   lever arm ``R[g, k]`` and the farthest box corner from axis k at either end plus what
   the later joints can add, Σ_{j>k} R[g, j] |Δq_j|;
2. the first-order bound |v_e| + A/2 at either end e, with v_e the relative rigid-body
   velocity (per unit segment parameter) of the geom's box from the twist
   Σ_k (u_k, u_k × (c - a_k)) Δq_k and A bounding its rate of change,
   Σ_k |Δq_k| (2 W_k r_k + S_k), W_k = Σ_{j<k} |Δq_j|, S_k = Σ_{j>=k} r_j |Δq_j|.

The cheaper :meth:`PairMotionBound.lever` (the configuration-free lever arms alone) is an
upper bound on both, so a pair it already clears needs neither.
"""

from __future__ import annotations

import numpy as np

from mj_manipulator.planning.pair_samples import SampleStore


class PairMotionBound:
    """Per (piece, pair) entry bounds on the change of the pair's signed distance."""

    def __init__(
        self,
        R: np.ndarray,
        pair_moving: np.ndarray,
        mask: np.ndarray,
        corner_radius: np.ndarray,
        hinge: np.ndarray,
    ) -> None:
        n = mask.shape[1]
        self.R = R  # (moving, n) lever arms of the moving geoms
        self.pair_moving = pair_moving  # (pairs,) moving geom of each pair
        self.mask = mask  # (pairs, n) 1 for the joints that move the pair
        self.corner_radius = corner_radius  # (moving,) bounding-box corner radius
        self.hinge = hinge
        self.all_hinges = bool(hinge.all())
        self.first_order = True
        self._lever = R[pair_moving] * mask  # (pairs, n)
        self.lever_t = np.ascontiguousarray(self._lever.T)  # (n, pairs)
        # x @ _suffix: suffix sums Σ_{j>=k} x_j; x @ _strict_prefix: Σ_{j<k} x_j
        self._suffix = np.tril(np.ones((n, n)))
        self._strict_prefix = np.triu(np.ones((n, n)), 1)

    def lever(self, pairs: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """Σ_k R[g, k] |Δq_k| over the pair's joints, per entry (``dq`` is (E, n))."""
        return np.einsum("ek,ek->e", self._lever[pairs], np.abs(dq))

    def tight(
        self,
        store: SampleStore,
        ia: np.ndarray,
        ib: np.ndarray,
        pairs: np.ndarray,
        dq: np.ndarray,
    ) -> np.ndarray:
        """The smaller of the two bounds of the module docstring, per entry.

        ``ia``/``ib`` are the store rows of each entry's end samples, ``pairs`` its pair and
        ``dq`` (E, n) the signed joint motion of its segment piece.
        """
        pm = self.pair_moving[pairs]
        R = self.R[pm]
        signed = self.mask[pairs] * dq
        w = np.abs(signed)
        Rw = R * w
        S = Rw @ self._suffix  # Σ_{j>=k} r_j |Δq_j|
        near = np.minimum(store.axis_dist[ia, pm], store.axis_dist[ib, pm])
        near += S
        near -= Rw
        tight = (
            np.minimum(R, near, out=near)
            if self.all_hinges
            else np.where(self.hinge, np.minimum(R, near), R)
        )
        tight *= w
        l1 = tight.sum(axis=1)
        if not (self.first_order and self.all_hinges):
            return l1
        W = w @ self._strict_prefix  # Σ_{j<k} |Δq_j|
        W *= 2.0 * R
        W += S
        W *= w
        half_A = 0.5 * W.sum(axis=1)
        radius = self.corner_radius[pm]
        best = None
        for rows in (ia, ib):
            v = np.einsum("ek,ekc->ec", signed, store.twist[rows, pm])
            omega = np.einsum("ek,ekc->ec", signed, store.axes[rows])
            speed = np.sqrt(np.einsum("ec,ec->e", v, v))
            speed += np.sqrt(np.einsum("ec,ec->e", omega, omega)) * radius
            best = speed if best is None else np.minimum(best, speed)
        assert best is not None
        best += half_A
        return np.minimum(l1, best, out=best)

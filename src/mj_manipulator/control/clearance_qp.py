"""OSQP for the Cartesian QP with clearance rows: a box plus general linear inequalities.

:class:`OsqpClearanceQP` solves, for ``x`` of fixed size ``n`` and up to ``max_rows``
inequality rows with one slack variable each::

    min_{x, s}  ½ xᵀ H x + gᵀ x + Σ_k (μ s_k + ½ ρ s_k²)
    s.t.        lower <= x <= upper
                C_k x + s_k >= b_k,   0 <= s_k <= s_max_k        (k < K, the rows in use)

OSQP is set up once with a fixed sparsity pattern (dense upper triangle of ``H``, dense
``C`` block of ``max_rows`` rows); rows not in use are padded with zero coefficients,
``b = -inf`` and ``s_max = 0``, so the pattern never changes and every solve starts from
the previous primal and dual solution. ``x = 0, s = s_max`` is feasible whenever
``b <= s_max`` (the caller builds rows that way), so the problem never becomes
infeasible. Like :class:`~mj_manipulator.control.cartesian_qp.OsqpBoxQP` it meets the
box and the rows only to OSQP's tolerance; callers clip into the box afterwards.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from mj_manipulator.control.cartesian_qp import (
    STATUS_FAILED,
    OsqpSettings,
    quiet_stdout,
    upper_triangle_csc,
)

logger = logging.getLogger(__name__)

#: OSQP's stand-in for an infinite bound.
_INF = 1e30


@dataclass
class ClearanceSolution:
    """One solve: the minimiser, the slacks and duals of the rows in use, OSQP's status."""

    x: np.ndarray
    slack: np.ndarray
    #: Multiplier of each inequality row in use (> 0: the row pushes ``x``; about 0, within
    #: OSQP's tolerance, where it does not bind).
    row_force: np.ndarray
    status: str


class _OsqpCalls:
    """update / solve of an OSQP instance, through its compiled solver object when present.

    The Python wrapper's ``update`` looks constants up through ``importlib`` on every call
    and its ``solve`` builds namespaces of every field; together that costs more than the
    solve of a problem this small. The compiled object takes the same arrays.
    """

    def __init__(self, solver) -> None:
        self.wrapper = solver
        ext = getattr(solver, "_solver", None)
        needed = ("update_data_vec", "update_data_mat", "solve", "solution", "info")
        self.ext = ext if ext is not None and all(hasattr(ext, a) for a in needed) else None

    def update(self, Px, Ax, q, lo, hi) -> None:
        """New values of P, A (same patterns), q and the bounds."""
        if self.ext is None:
            self.wrapper.update(Px=Px, Ax=Ax, q=q, l=lo, u=hi)
            return
        self.ext.update_data_vec(q=q, l=lo, u=hi)
        self.ext.update_data_mat(P_x=Px, P_i=None, A_x=Ax, A_i=None)

    def solve(self) -> tuple[np.ndarray, np.ndarray, str]:
        """(x, y, status) of a solve from the stored warm start."""
        if self.ext is None:
            result = self.wrapper.solve(raise_error=False)
            return np.array(result.x), np.array(result.y), str(result.info.status)
        ext = self.ext
        ext.solve()
        solution = ext.solution
        return np.array(solution.x), np.array(solution.y), str(ext.info.status)


class OsqpClearanceQP:
    """OSQP with a fixed pattern for the box-plus-rows problem in the module docstring.

    With ``slack=False`` the rows are hard (``C x >= b``, no slack variables): a smaller
    problem for steps where every ``b <= 0``, which ``x = 0`` always meets.
    """

    name = "osqp"

    def __init__(
        self,
        n: int,
        max_rows: int,
        settings: OsqpSettings | None = None,
        *,
        slack: bool = True,
        slack_linear: float = 10.0,
        slack_quadratic: float = 1.0,
    ) -> None:
        import osqp
        import scipy.sparse as sp

        if n < 1 or max_rows < 1:
            raise ValueError(f"n and max_rows must be >= 1, got {n}, {max_rows}")
        if not (slack_linear >= 0 and slack_quadratic > 0):
            raise ValueError("slack_linear must be >= 0 and slack_quadratic > 0")
        self.n, self.max_rows, self.slack = n, max_rows, bool(slack)
        self.settings = settings or OsqpSettings()
        m = max_rows
        ns = m if slack else 0
        nv, nc = n + ns, n + m + ns
        # P: dense upper triangle of H, then the slack diagonal.
        indptr, indices, rows, cols = upper_triangle_csc(n)
        self._h_index = (rows * n + cols).astype(np.intp)
        self._nh = rows.size
        self._p_data = np.full(rows.size + ns, float(slack_quadratic))
        template = np.ones((n, n)) + n * np.eye(n)
        p_data = np.concatenate([template[rows, cols], np.full(ns, slack_quadratic)])
        p_indices = np.concatenate([indices, np.arange(n, nv)])
        p_indptr = np.concatenate([indptr, indptr[-1] + np.arange(1, ns + 1)])
        P = sp.csc_matrix((p_data, p_indices, p_indptr), shape=(nv, nv))
        # A: x columns hold [I row; C column]; s columns hold [row k of C x + s; bound row].
        x_rows = np.concatenate([[j, *range(n, n + m)] for j in range(n)])
        s_rows = np.array([[n + k, n + m + k] for k in range(ns)], dtype=np.int64).ravel()
        a_indices = np.concatenate([x_rows, s_rows]).astype(np.int64)
        a_indptr = np.concatenate(
            [np.arange(n + 1) * (1 + m), n * (1 + m) + 2 * np.arange(1, ns + 1)]
        ).astype(np.int64)
        self._ax = np.ones(a_indices.size)
        # The x columns' entries as an (n, 1 + m) view: [identity entry, C column].
        self._ax_block = self._ax[: n * (1 + m)].reshape(n, 1 + m)
        self._rows_in_use = m
        A = sp.csc_matrix((self._ax.copy(), a_indices, a_indptr), shape=(nc, nv))
        self._q = np.concatenate([np.zeros(n), np.full(ns, float(slack_linear))])
        self._l = np.zeros(nc)
        self._u = np.zeros(nc)
        self._l[n : n + m] = -_INF
        self._u[n : n + m] = _INF
        s = self.settings
        self._solver = osqp.OSQP()
        with quiet_stdout():
            self._solver.setup(
                P=P,
                q=self._q,
                A=A,
                l=np.concatenate([-np.ones(n), self._l[n:]]),
                u=np.concatenate([np.ones(n), self._u[n:]]),
                verbose=False,
                warm_starting=True,
                polishing=False,
                eps_abs=s.eps_abs,
                eps_rel=s.eps_rel,
                max_iter=s.max_iter,
                adaptive_rho=s.adaptive_rho,
            )
        if P.nnz != p_data.size or A.nnz != a_indices.size:
            raise RuntimeError("OSQP pattern lost entries; sparsity must stay fixed")
        self._calls = _OsqpCalls(self._solver)

    def solve(
        self,
        H: np.ndarray,
        g: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        C: np.ndarray,
        b: np.ndarray,
        s_max: np.ndarray | None = None,
    ) -> ClearanceSolution:
        """Solve with the ``K = len(b)`` rows ``C x + s >= b``, ``0 <= s <= s_max``.

        Without slack variables ``s_max`` is ignored and the rows are ``C x >= b``.
        """
        n, m = self.n, self.max_rows
        k = b.size
        if k > m or C.shape != (k, n):
            raise ValueError(f"need C of shape ({k}, {n}) with at most {m} rows")
        q, lo, hi = self._q, self._l, self._u
        self._ax_block[:, 1 : 1 + k] = C.T
        lo[n : n + k] = b
        if self.slack:
            if s_max is None or s_max.shape != (k,):
                raise ValueError(f"s_max must have shape ({k},)")
            hi[n + m : n + m + k] = s_max
        if k < self._rows_in_use:  # rows left unused since the last solve: pad them
            self._ax_block[:, 1 + k :] = 0.0
            lo[n + k : n + m] = -_INF
            if self.slack:
                hi[n + m + k :] = 0.0
        self._rows_in_use = k
        self._p_data[: self._nh] = H.take(self._h_index)
        q[:n] = g
        lo[:n] = lower
        hi[:n] = upper
        self._calls.update(self._p_data, self._ax, q, lo, hi)
        z, y, status = self._calls.solve()
        status = status.replace(" ", "_")
        if z.shape != q.shape or not (status.startswith("solved") or np.isfinite(z).all()):
            self.reset()
            return ClearanceSolution(np.zeros(n), np.zeros(k), np.zeros(k), STATUS_FAILED)
        # OSQP's multiplier is negative where a lower bound is active.
        force = -y[n : n + k]
        slack = z[n : n + k] if self.slack else np.zeros(k)
        return ClearanceSolution(z[:n], slack, force, status)

    def reset(self) -> None:
        """Warm start the next solve from zero primal and dual values."""
        self._solver.warm_start(x=np.zeros(self._q.size), y=np.zeros(self._l.size))

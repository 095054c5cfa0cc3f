"""Small dense box-constrained QP solvers for the Cartesian controller.

Every solver minimises ``0.5 xᵀ H x + gᵀ x`` subject to ``lower <= x <= upper`` for a
symmetric positive definite ``H`` of fixed size ``n``. Solvers keep their previous
solution as a warm start, so one instance serves one control loop.

- :class:`MujocoBoxQP` wraps MuJoCo's ``mju_boxQP`` (a projected Newton method in C).
- :class:`OsqpBoxQP` sets OSQP up once with a fixed sparsity pattern and updates it.
- :class:`ProjectedGradientBoxQP` is accelerated projected gradient descent in numpy.

Solutions are only as exact as the solver; callers that need hard guarantees clip the
result into the box afterwards (see ``mj_manipulator.control.cartesian``).
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
from dataclasses import dataclass
from typing import Protocol

import mujoco
import numpy as np

logger = logging.getLogger(__name__)

#: Names accepted by :func:`make_box_qp_solver`.
SOLVER_NAMES = ("boxqp", "osqp", "pgd")

STATUS_SOLVED = "solved"
STATUS_FAILED = "failed"
STATUS_MAX_ITER = "max_iter_reached"


@dataclass
class OsqpSettings:
    """OSQP options used by :class:`OsqpBoxQP` (names follow OSQP 1.x)."""

    eps_abs: float = 1e-7
    eps_rel: float = 1e-7
    max_iter: int = 4000
    #: Polishing makes active bounds exact but OSQP then prints a line to stdout whenever
    #: no bound is active; solves are then wrapped in a (slower, process-wide) redirect of
    #: file descriptor 1, which also swallows other threads' output during the solve.
    polishing: bool = False
    adaptive_rho: bool = True

    def __post_init__(self) -> None:
        if not self.eps_abs > 0 or not self.eps_rel > 0:
            raise ValueError(f"eps_abs and eps_rel must be > 0, got {self.eps_abs}, {self.eps_rel}")
        if self.max_iter < 1:
            raise ValueError(f"max_iter must be >= 1, got {self.max_iter}")


@dataclass
class ProjectedGradientSettings:
    """Iteration budget and stopping tolerance of :class:`ProjectedGradientBoxQP`."""

    max_iterations: int = 500
    tolerance: float = 1e-10

    def __post_init__(self) -> None:
        if self.max_iterations < 1:
            raise ValueError(f"max_iterations must be >= 1, got {self.max_iterations}")
        if not self.tolerance > 0:
            raise ValueError(f"tolerance must be > 0, got {self.tolerance}")


class BoxQPSolver(Protocol):
    """A warm-started solver of ``min 0.5 xᵀHx + gᵀx`` s.t. ``lower <= x <= upper``."""

    name: str

    def solve(
        self, H: np.ndarray, g: np.ndarray, lower: np.ndarray, upper: np.ndarray
    ) -> tuple[np.ndarray, str]:
        """Return the minimiser (a new array) and a status string."""
        ...

    def reset(self) -> None:
        """Forget the warm start."""
        ...


class MujocoBoxQP:
    """MuJoCo's projected Newton box-QP (``mju_boxQP``), warm-started from the last solution."""

    name = "boxqp"

    def __init__(self, n: int) -> None:
        if n < 1:
            raise ValueError(f"n must be >= 1, got {n}")
        self.n = n
        self._x = np.zeros(n)
        self._R = np.zeros((n, n + 7))

    def solve(
        self, H: np.ndarray, g: np.ndarray, lower: np.ndarray, upper: np.ndarray
    ) -> tuple[np.ndarray, str]:
        """Solve in place from the previous solution; ``-1`` rank from MuJoCo means failure."""
        x = self._x
        np.maximum(x, lower, out=x)
        np.minimum(x, upper, out=x)
        rank = mujoco.mju_boxQP(x, self._R, None, H, g, lower, upper)
        if rank < 0 or not np.isfinite(x).all():
            x[:] = 0.0
            return x.copy(), STATUS_FAILED
        return x.copy(), STATUS_SOLVED

    def reset(self) -> None:
        """Start the next solve from zero."""
        self._x[:] = 0.0


@contextlib.contextmanager
def _quiet_stdout():
    """Silence writes to file descriptor 1 (C-level printf included) inside the block."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # pytest capture, notebooks
        fd = 1
    with contextlib.suppress(Exception):
        sys.stdout.flush()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), fd)
            try:
                yield
            finally:
                with contextlib.suppress(Exception):
                    sys.stdout.flush()
                os.dup2(saved, fd)
    finally:
        os.close(saved)


#: Public name of the stdout silencer, for the other OSQP users in this package.
quiet_stdout = _quiet_stdout


def upper_triangle_csc(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """CSC layout of a dense ``n x n`` upper triangle: (indptr, indices, rows, cols).

    ``rows``/``cols`` list the stored entries in CSC order, so ``H[rows, cols]`` is the
    data vector of that matrix.
    """
    cols = np.concatenate([np.full(j + 1, j) for j in range(n)]).astype(int)
    rows = np.concatenate([np.arange(j + 1) for j in range(n)]).astype(int)
    indptr = np.concatenate([[0], np.cumsum(np.arange(1, n + 1))]).astype(np.int64)
    return indptr, rows.astype(np.int64), rows, cols


class OsqpBoxQP:
    """OSQP set up once (dense upper-triangular P, A = I) and updated every solve."""

    name = "osqp"

    def __init__(self, n: int, settings: OsqpSettings | None = None) -> None:
        import osqp
        import scipy.sparse as sp

        if n < 1:
            raise ValueError(f"n must be >= 1, got {n}")
        self.n = n
        self.settings = settings or OsqpSettings()
        indptr, indices, self._rows, self._cols = upper_triangle_csc(n)
        template = np.ones((n, n)) + n * np.eye(n)  # PSD, every stored entry non-zero
        P = sp.csc_matrix((template[self._rows, self._cols], indices, indptr), shape=(n, n))
        A = sp.csc_matrix(
            (np.ones(n), np.arange(n, dtype=np.int64), np.arange(n + 1, dtype=np.int64)),
            shape=(n, n),
        )
        self._nnz_p = P.nnz
        s = self.settings
        self._snap = 10.0 * max(s.eps_abs, s.eps_rel)
        self._solver = osqp.OSQP()
        with _quiet_stdout():
            self._solver.setup(
                P=P,
                q=np.zeros(n),
                A=A,
                l=-np.ones(n),
                u=np.ones(n),
                verbose=False,
                warm_starting=True,
                polishing=s.polishing,
                eps_abs=s.eps_abs,
                eps_rel=s.eps_rel,
                max_iter=s.max_iter,
                adaptive_rho=s.adaptive_rho,
            )
        if self._nnz_p != len(self._rows):
            raise RuntimeError("OSQP P pattern lost entries; sparsity must stay fixed")

    def solve(
        self, H: np.ndarray, g: np.ndarray, lower: np.ndarray, upper: np.ndarray
    ) -> tuple[np.ndarray, str]:
        """Update P values, q, l, u and solve from OSQP's stored warm start."""
        solver = self._solver
        solver.update(Px=H[self._rows, self._cols], q=g, l=lower, u=upper)
        if self.settings.polishing:
            with _quiet_stdout():
                result = solver.solve(raise_error=False)
        else:
            result = solver.solve(raise_error=False)
        x = np.array(result.x, dtype=float)
        status = str(result.info.status).replace(" ", "_")
        if x.shape != (self.n,) or not np.isfinite(x).all():
            return np.zeros(self.n), STATUS_FAILED
        # ADMM stops within tolerance of an active bound; put such entries on the bound.
        tol_upper = self._snap * (1.0 + np.abs(upper))
        tol_lower = self._snap * (1.0 + np.abs(lower))
        x = np.where(x >= upper - tol_upper, upper, x)
        x = np.where(x <= lower + tol_lower, lower, x)
        return x, status

    def reset(self) -> None:
        """Warm start the next solve from zero primal and dual values."""
        self._solver.warm_start(x=np.zeros(self.n), y=np.zeros(self.n))


class ProjectedGradientBoxQP:
    """Nesterov-accelerated projected gradient descent (FISTA) in numpy."""

    name = "pgd"

    def __init__(self, n: int, settings: ProjectedGradientSettings | None = None) -> None:
        if n < 1:
            raise ValueError(f"n must be >= 1, got {n}")
        self.n = n
        self.settings = settings or ProjectedGradientSettings()
        self._x = np.zeros(n)
        self.last_iterations = 0

    def solve(
        self, H: np.ndarray, g: np.ndarray, lower: np.ndarray, upper: np.ndarray
    ) -> tuple[np.ndarray, str]:
        """Iterate from the clipped previous solution until the step is below tolerance."""
        # Gershgorin row sums bound the largest eigenvalue, so 1/L is a safe step.
        L = float(np.max(np.sum(np.abs(H), axis=1)))
        if not np.isfinite(L) or L <= 0.0:
            return np.zeros(self.n), STATUS_FAILED
        step = 1.0 / L
        tol = self.settings.tolerance
        x = np.minimum(np.maximum(self._x, lower), upper)
        y = x.copy()
        t = 1.0
        status = STATUS_MAX_ITER
        iterations = 0
        while iterations < self.settings.max_iterations:
            iterations += 1
            x_new = np.minimum(np.maximum(y - step * (H @ y + g), lower), upper)
            delta = x_new - x
            if np.max(np.abs(delta)) <= tol:
                x = x_new
                status = STATUS_SOLVED
                break
            t_new = 0.5 * (1.0 + np.sqrt(1.0 + 4.0 * t * t))
            y = x_new + ((t - 1.0) / t_new) * delta
            x, t = x_new, t_new
        self.last_iterations = iterations
        self._x = x
        return x.copy(), status

    def reset(self) -> None:
        """Start the next solve from zero."""
        self._x = np.zeros(self.n)


def make_box_qp_solver(
    name: str,
    n: int,
    *,
    osqp_settings: OsqpSettings | None = None,
    pgd_settings: ProjectedGradientSettings | None = None,
) -> BoxQPSolver:
    """Build the solver called ``name`` ("boxqp", "osqp" or "pgd") for ``n`` variables."""
    if name == "boxqp":
        return MujocoBoxQP(n)
    if name == "osqp":
        return OsqpBoxQP(n, osqp_settings)
    if name == "pgd":
        return ProjectedGradientBoxQP(n, pgd_settings)
    raise ValueError(f"solver must be one of {SOLVER_NAMES}, got {name!r}")

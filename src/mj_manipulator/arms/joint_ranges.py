"""Joint ranges of one arm and the IK post-processing that depends on them.

Analytic and numerical IK produce revolute angles modulo 2π. :class:`JointRanges`
moves each angle into its joint's range where a multiple of 2π allows it, adds the
``±2π`` aliases that are also inside the limits (joints whose range exceeds 2π, such
as the UR5e's ±2π joints), and orders solution sets by distance to a reference.
"""

from __future__ import annotations

import itertools
import math
from typing import cast

import numpy as np

TWO_PI = 2.0 * math.pi
#: Slack (rad or m) below which a value on the wrong side of a limit counts as on it.
LIMIT_SLACK = 1e-10
#: Two solutions closer than this (max abs joint difference) are the same solution.
DUPLICATE_TOL = 1e-9
#: Relative slack when counting how many 2π periods fit in a joint range.
ALIAS_WIDTH_TOL = 1e-5
#: Margin (rad) keeping a 2π window strictly inside the limits despite rounding.
_WINDOW_MARGIN = 1e-12


class JointRanges:
    """Per-joint limits plus wrapping, 2π aliasing and ordering of IK solution sets."""

    def __init__(self, lower, upper, revolute=None) -> None:
        lower = np.asarray(lower, dtype=float).reshape(-1)
        upper = np.asarray(upper, dtype=float).reshape(-1)
        if lower.shape != upper.shape:
            raise ValueError(
                f"joint_limits lower and upper must have the same length, got "
                f"{lower.shape[0]} and {upper.shape[0]}"
            )
        if not (np.isfinite(lower).all() and np.isfinite(upper).all()):
            raise ValueError("joint_limits must be finite (give unlimited joints ±2π)")
        if np.any(upper < lower):
            raise ValueError(f"joint_limits need lower <= upper, got {lower} and {upper}")
        n = lower.shape[0]
        revolute = np.ones(n, bool) if revolute is None else np.asarray(revolute, bool)
        if revolute.shape != (n,):
            raise ValueError(f"revolute must have shape ({n},), got {revolute.shape}")
        self.lower = lower
        self.upper = upper
        self.revolute = revolute
        self.dof = n
        self._rev_idx = np.flatnonzero(revolute)
        self._lo_rev = lower[self._rev_idx]
        # Number of extra +2π aliases a wrapped value can have inside the range. Ranges
        # that exceed a multiple of 2π by less than ALIAS_WIDTH_TOL (rounded limits such
        # as ±6.28319) do not get an alias that would exist only at the very limit.
        width = upper - lower
        extra = np.where(revolute, np.maximum(0, np.ceil(width / TWO_PI - ALIAS_WIDTH_TOL) - 1), 0)
        self.alias_count = extra.astype(int)
        self._alias_idx = np.flatnonzero(self.alias_count > 0)
        if self._alias_idx.size:
            choices = [range(int(c) + 1) for c in self.alias_count[self._alias_idx]]
            steps = np.array(list(itertools.product(*choices)), dtype=float)
            offsets = np.zeros((steps.shape[0], n))
            offsets[:, self._alias_idx] = steps * TWO_PI
            self._alias_offsets = offsets
        else:
            self._alias_offsets = None
        self._tiled_offsets: dict[int, np.ndarray] = {}
        self._all_revolute = bool(revolute.all())
        self._hi_slack = upper + LIMIT_SLACK
        self._lo_slack = lower - LIMIT_SLACK
        self._lo_plus = lower - LIMIT_SLACK  # Q - lo + slack == Q - (lo - slack)
        # Aliases never leave the range when every alias joint is at least
        # 2π (alias_count + 1) wide; then no per-candidate filtering is needed.
        self._aliases_always_valid = bool(
            np.all(width[self._alias_idx] >= TWO_PI * (self.alias_count[self._alias_idx] + 1))
        )
        # nearest_in_limits: each joint maps angles into a 2π window [a, a + 2π) that lies
        # inside its limits (joints at least 2π wide) or starts at the lower limit (the
        # rest, which then need an upper-limit check). a = clip(q_ref - π, win_lo, win_hi).
        wide = width >= TWO_PI + _WINDOW_MARGIN
        self._win_lo = np.where(wide, lower, lower - LIMIT_SLACK)
        self._win_hi = np.where(wide, upper - TWO_PI - _WINDOW_MARGIN, lower - LIMIT_SLACK)
        self._narrow = [int(j) for j in np.flatnonzero(~wide)]
        #: (joint, lower, upper, upper + slack) of the joints narrower than 2π, as floats
        self._narrow_limits = [
            (j, float(lower[j]), float(upper[j]), float(self._hi_slack[j])) for j in self._narrow
        ]

    @property
    def has_aliases(self) -> bool:
        """True when some joint's range is wide enough to hold one angle twice."""
        return self._alias_offsets is not None

    def wrap(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Move revolute angles by multiples of 2π to the lowest in-range value.

        Returns ``(Q_in_range, valid)``: the rows that lie inside the limits after wrapping
        (clipped exactly onto the limits) and the row mask ``valid`` that selected them.
        """
        if self._all_revolute:
            Qw = Q - self._lo_plus
            np.mod(Qw, TWO_PI, out=Qw)
            Qw += self._lo_plus
            valid = (Qw <= self._hi_slack).all(axis=1)
        else:
            Qw = Q.copy()
            idx = self._rev_idx
            if idx.size:
                Qw[:, idx] = self._lo_plus[idx] + np.mod(Q[:, idx] - self._lo_plus[idx], TWO_PI)
            valid = ((Qw >= self._lo_slack) & (Qw <= self._hi_slack)).all(axis=1)
        # numpy's stubs type all(axis=...) as bool | array; on 2-D input it is an array
        valid = cast(np.ndarray, valid)
        Qw = Qw[valid]
        np.maximum(Qw, self.lower, out=Qw)
        np.minimum(Qw, self.upper, out=Qw)
        return Qw, valid

    def expand_aliases(self, Q_valid: np.ndarray) -> np.ndarray:
        """All in-limit ``+2π k`` aliases of wrapped, valid rows (the rows themselves included)."""
        if self._alias_offsets is None or Q_valid.shape[0] == 0:
            return Q_valid
        k = Q_valid.shape[0]
        tiled = self._tiled_offsets.get(k)
        if tiled is None:
            tiled = np.tile(self._alias_offsets, (k, 1))
            if len(self._tiled_offsets) < 64:
                self._tiled_offsets[k] = tiled
        # row-repeat + tiled offsets keeps every numpy loop long (a broadcast add over a
        # (K, M, N) view would run K*M inner loops of length N)
        cand = np.repeat(Q_valid, self._alias_offsets.shape[0], axis=0)
        cand += tiled
        if self._aliases_always_valid:
            return cand  # values stay below the limits by construction (see __init__)
        cand = cand[(cand <= self._hi_slack).all(axis=1)]
        np.minimum(cand, self.upper, out=cand)
        return cand

    def nearest_aliases(self, Q_valid: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
        """Each wrapped, valid row moved to its in-limit 2π alias nearest ``q_ref``.

        The squared distance is a sum over joints and each joint picks its alias on its
        own, so this equals the per-row minimum over :meth:`expand_aliases` - without
        building the expanded set.
        """
        if self._alias_offsets is None or Q_valid.shape[0] == 0:
            return Q_valid
        idx = self._alias_idx
        base = Q_valid[:, idx]
        steps = np.rint((q_ref[idx] - base) / TWO_PI)
        room = np.floor((self._hi_slack[idx] - base) / TWO_PI)
        steps = np.minimum(np.maximum(steps, 0.0), np.minimum(room, self.alias_count[idx]))
        out = Q_valid.copy()
        out[:, idx] = np.minimum(base + TWO_PI * steps, self.upper[idx])
        return out

    def nearest_in_limits(self, Q: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
        """Rows of raw angles moved, joint by joint, to the in-limit 2π alias nearest ``q_ref``.

        Rows with a joint that has no in-limit alias are dropped. All joints must be
        revolute. Equal to :meth:`wrap` then :meth:`nearest_aliases` (up to ties at exactly
        π), in about five numpy calls: each joint maps into a 2π window inside its limits
        centred on ``q_ref`` where the limits allow, shifted to fit where they do not -
        the alias in that window is the nearest in-limit one.
        """
        if Q.shape[0] == 0:
            return Q
        a = np.minimum(np.maximum(q_ref - math.pi, self._win_lo), self._win_hi)
        out = Q - a
        np.mod(out, TWO_PI, out=out)
        out += a
        return self.fit_narrow(out)[0]

    def fit_narrow(self, out: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """Window-mapped rows with the joints narrower than 2π fitted to their limits.

        Such a joint's window starts at its lower limit and can overrun the upper one:
        rows beyond it (plus slack) are dropped, the rest clipped onto the limits (in
        place). Returns ``(rows, kept)`` with ``kept`` the indices of the kept input rows,
        or None when every row was kept.
        """
        kept = None
        for j, lo, hi, hi_slack in self._narrow_limits:
            values = out[:, j].tolist()
            if not values:
                break
            if max(values) > hi_slack:
                mask = out[:, j] <= hi_slack
                out = out[mask]
                kept = np.flatnonzero(mask) if kept is None else kept[mask]
                values = out[:, j].tolist()
                if not values:
                    break
            if min(values) < lo or max(values) > hi:
                np.clip(out[:, j], lo, hi, out=out[:, j])
        return out, kept

    def within(self, Q: np.ndarray, tol: float = 0.0) -> np.ndarray:
        """Row mask of configurations inside the limits (widened by ``tol``)."""
        rows = np.asarray(Q, dtype=float)
        mask = ((rows >= self.lower - tol) & (rows <= self.upper + tol)).all(axis=1)
        return cast(np.ndarray, mask)  # numpy's stubs allow a scalar; 2-D input gives an array


_PROJECTION = np.random.default_rng(12345).uniform(0.5, 1.5, 64)


def drop_duplicate_rows(Q: np.ndarray, tol: float = DUPLICATE_TOL) -> np.ndarray:
    """``Q`` without rows that repeat an earlier row to within ``tol`` (max abs difference).

    Rows are sorted by a fixed random projection, so near-equal rows become neighbours;
    the common case (no projection gaps below ``tol``) costs a handful of numpy calls.
    """
    n = Q.shape[0]
    if n <= 1:
        return Q
    proj = Q @ _PROJECTION[: Q.shape[1]]
    order = np.argsort(proj)
    close = np.diff(proj[order]) <= tol * Q.shape[1] * 1.5
    if not close.any():
        return Q
    drop = np.zeros(n, bool)
    kept_for: dict[int, int] = {}  # dropped or merged row -> the row that represents it
    for i in np.flatnonzero(close):  # rare: check the flagged neighbour pairs exactly
        a, b = kept_for.get(int(order[i]), int(order[i])), int(order[i + 1])
        if np.abs(Q[a] - Q[b]).max() <= tol:
            keep, gone = min(a, b), max(a, b)
            drop[gone] = True
            kept_for[a] = kept_for[b] = keep
    return Q[~drop]


def order_by_distance(
    Q: np.ndarray, q_ref: np.ndarray, max_solutions: int | None = None
) -> list[np.ndarray]:
    """Rows of ``Q`` nearest ``q_ref`` first (Euclidean in joint space).

    Duplicates are not removed here; callers pass de-duplicated sets (see
    :func:`drop_duplicate_rows`).
    """
    if Q.shape[0] <= 1:
        return list(Q)
    diff = Q - q_ref
    diff *= diff
    return rows_by_distance(Q, diff.sum(axis=1).tolist(), max_solutions)


def rows_by_distance(
    Q: np.ndarray, dist: list[float], max_solutions: int | None = None
) -> list[np.ndarray]:
    """Rows of ``Q`` in increasing ``dist`` (stable), at most ``max_solutions`` of them."""
    if max_solutions == 1:
        return [Q[dist.index(min(dist))]]
    order = sorted(range(len(dist)), key=dist.__getitem__)
    if max_solutions is not None:
        order = order[:max_solutions]
    return [Q[i] for i in order]

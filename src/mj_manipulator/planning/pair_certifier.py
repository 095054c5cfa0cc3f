"""Per-geom-pair continuous collision certificates (tighter than one clearance number).

For a geom pair p whose owners are arm joints lo < hi (-1 for the static world), only the
joints lo+1..hi change the pair's relative pose, and each moves the downstream geom's points
by at most r_k per radian. Along a straight segment the pair's signed distance therefore
changes by at most D_p = Σ_{k=lo+1}^{hi} r_k |Δq_k|, and with end distances d_a, d_b and
the pair's allowed penetration α_p (see :mod:`~mj_manipulator.planning.certify`)::

    (d_a + α_p) + (d_b + α_p) + 2·tol >= D_p  ⇒  the pair never penetrates deeper than α_p + tol.

r_k is the smaller of two bounds on the distance from joint k's axis to the geom's points:
the configuration-independent lever arm ``R[g, k]`` (:func:`~mj_manipulator.planning.
lever_arms.geom_lever_arms`), and the distance of the farthest corner of the geom's bounding
box from the axis at one end of the segment plus Σ_{j>k} R[g, j] |Δq_j| (how far the joints
after k can carry any point of the geom relative to that axis). The second one is much
tighter for short segments.

A segment that fails for some pairs is split inside the stretch their end distances leave
uncovered (into 2 to ``max_pieces`` pieces), and only those pairs are examined on the
pieces - new samples fill bounds for them alone: a pair that passed on a segment is safe
on all of it. The pieces of every segment being certified are examined level by level,
all of a level in one pass of numpy calls (:mod:`~mj_manipulator.planning.pair_motion`
bounds each (piece, pair) entry; the configuration-free lever arms first, the tighter
bounds only for the entries those do not clear). Lower bounds come from bounding spheres
and world-aligned boxes; exact distances (``mujoco.mj_geomDistance``, capped at what the
test needs) only for pairs whose bounds are not enough. Two permanently close links (the
Panda's link5 and link7 are 2 cm apart) then only need fine samples where the joints
between them move.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Sequence
from typing import NamedTuple

import mujoco
import numpy as np

from mj_manipulator.collision.pair_bounds import BoundRows, PairBounds
from mj_manipulator.planning.joint_space import JointSpace
from mj_manipulator.planning.pair_motion import PairMotionBound
from mj_manipulator.planning.pair_samples import (
    UNFILLED_TWIST,
    SampleStore,
    SampleView,
    geom_axis_data,
)

#: Samples kept between calls (the store and its cache are cleared beyond this).
_MAX_SAMPLES_KEPT = 4096


class _Selection(NamedTuple):
    """Which pair bounds and moving-geom data a batch of samples fills (index arrays)."""

    pairs: BoundRows  # the pairs, for PairBounds.bounds
    moving: np.ndarray  # moving geoms (indices into the moving-geom list)
    moving_in_pairs: np.ndarray  # the same geoms as indices into the pair geoms
    all_moving: bool


class _Level(NamedTuple):
    """The (piece, pair) entries of one level of the certification of some segments."""

    ia: np.ndarray  # per piece: store row of its first end
    ib: np.ndarray  # per piece: store row of its second end
    segment: np.ndarray  # per piece: index of the segment it belongs to
    piece: np.ndarray  # per entry: its piece
    pair: np.ndarray  # per entry: its pair


class PairwiseCertifier:
    """Certifies straight segments pair by pair; see the module docstring for the rule.

    ``pose(q) -> MjData`` must return data posed at ``q`` (held objects moved, kinematics
    done), e.g. :meth:`CollisionChecker.forward`. ``geom1``/``geom2``/``allowance`` list the
    pairs that may not touch (:meth:`CollisionChecker.distance_pairs`); ``geom_levers`` and
    ``geom_owner`` come from :func:`geom_lever_arms` with the same held objects;
    ``joint_ids`` are the arm's MuJoCo joint ids in order.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        pose: Callable[[np.ndarray], mujoco.MjData],
        geom1: np.ndarray,
        geom2: np.ndarray,
        allowance: np.ndarray,
        geom_levers: np.ndarray,
        geom_owner: np.ndarray,
        space: JointSpace,
        joint_ids: Sequence[int] | np.ndarray,
        *,
        tolerance: float = 0.0,
        min_displacement: float = 1e-6,
        max_samples: int = 2000,
    ) -> None:
        g1 = np.asarray(geom1, dtype=int)
        g2 = np.asarray(geom2, dtype=int)
        allowance = np.asarray(allowance, dtype=float)
        if not (g1.shape == g2.shape == allowance.shape) or g1.ndim != 1:
            raise ValueError("geom1, geom2 and allowance must be 1-D arrays of equal length")
        geom_levers = np.asarray(geom_levers, dtype=float)
        n = space.dof
        if geom_levers.shape != (model.ngeom, n):
            raise ValueError(
                f"geom_levers must have shape ({model.ngeom}, {n}), got {geom_levers.shape}"
            )
        joint_ids = np.asarray(joint_ids, dtype=int)
        if joint_ids.shape != (n,):
            raise ValueError(f"joint_ids must have {n} entries, got {joint_ids.shape}")
        if tolerance < 0:
            raise ValueError(f"tolerance must be >= 0, got {tolerance}")
        if max_samples < 1:
            raise ValueError(f"max_samples must be >= 1, got {max_samples}")
        self.model = model
        self.pose = pose
        self.space = space
        self.joint_ids = joint_ids
        self.tolerance = float(tolerance)
        self.min_displacement = float(min_displacement)
        self.max_samples = int(max_samples)
        self.allowance = allowance
        self.g1, self.g2 = g1, g2
        self._g1_list, self._g2_list = g1.tolist(), g2.tolist()
        o1, o2 = geom_owner[g1], geom_owner[g2]
        g_down = np.where(o2 >= o1, g2, g1)
        lo, hi = np.minimum(o1, o2), np.maximum(o1, o2)
        k = np.arange(n)
        mask = ((k[None, :] > lo[:, None]) & (k[None, :] <= hi[:, None])).astype(float)
        self._moving, self._pair_moving = np.unique(g_down, return_inverse=True)
        self._bounds = PairBounds(model, g1, g2)
        self._pair_geoms = self._bounds.geoms
        # moving geoms as indices into the pair geoms (every moving geom is in some pair)
        self._moving_in_pairs = np.searchsorted(self._pair_geoms, self._moving)
        aabb = model.geom_aabb[self._moving]
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
        local = aabb[:, None, :3] + signs[None, :, :] * aabb[:, None, 3:]
        self._local_corners_t = np.ascontiguousarray(local.transpose(0, 2, 1))
        hinge = model.jnt_type[joint_ids] == int(mujoco.mjtJoint.mjJNT_HINGE)
        self._bound = PairMotionBound(
            geom_levers[self._moving],
            self._pair_moving,
            mask,
            np.linalg.norm(local, axis=2).max(axis=1),
            hinge,
        )
        self._every_pair = self._selection(np.arange(g1.size))
        self.max_pieces = 4  # most pieces one failing segment is split into
        self.queries = 0  # configurations posed
        self.exact_queries = 0  # mj_geomDistance calls
        self._posed_key: bytes | None = None
        self._data: mujoco.MjData | None = None
        self._store = SampleStore(g1.size, self._moving.size, n)
        self._cache: dict[bytes, int] = {}
        self._certified: set[bytes] = set()

    @property
    def first_order(self) -> bool:
        """Use the first-order (twist) motion bound too (default True)."""
        return self._bound.first_order

    @first_order.setter
    def first_order(self, value: bool) -> None:
        self._bound.first_order = bool(value)

    def _selection(self, rows: np.ndarray) -> _Selection:
        """Index arrays for filling the bounds of ``rows`` (and of their moving geoms)."""
        moving = np.unique(self._pair_moving[rows])
        return _Selection(
            self._bounds.select(rows),
            moving,
            self._moving_in_pairs[moving],
            moving.size == self._moving.size,
        )

    @property
    def num_pairs(self) -> int:
        """Number of geom pairs certified."""
        return int(self.g1.size)

    def reset(self) -> None:
        """Forget cached samples (call when the world may have changed)."""
        self._cache.clear()
        self._store.clear()
        self._certified.clear()
        self._posed_key = None
        self._data = None

    # ----------------------------------------------------------------- samples
    def _posed(self, q: np.ndarray) -> mujoco.MjData:
        key = q.tobytes()
        if key != self._posed_key or self._data is None:
            self._data = self.pose(q)
            self._posed_key = key
            self.queries += 1
        return self._data

    def sample(self, q: np.ndarray) -> SampleView:
        """The (cached) sample at ``q``."""
        return self.samples([q])[0]

    def samples(self, qs: Sequence[np.ndarray]) -> list[SampleView]:
        """The (cached) samples at ``qs``, fully filled (new ones in one vectorized pass)."""
        return [SampleView(self._store, i) for i in self._sample_rows(qs)]

    def _sample_rows(self, qs: Sequence[np.ndarray]) -> np.ndarray:
        """Store rows of the cached, fully filled samples at ``qs`` (made when missing)."""
        qs = [np.ascontiguousarray(q, dtype=float) for q in qs]
        keys = [q.tobytes() for q in qs]
        rows = [self._cache.get(k, -1) for k in keys]
        new = [i for i, r in enumerate(rows) if r < 0]
        if new:
            made = self._create([qs[i] for i in dict.fromkeys(new)])
            for i, r in zip(dict.fromkeys(new), made, strict=True):
                self._cache[keys[i]] = int(r)
            rows = [self._cache[k] for k in keys]
        return np.array(rows, dtype=int)

    def _create(self, qs: list[np.ndarray], rows: np.ndarray | None = None) -> np.ndarray:
        """Pose each configuration, gather geom and joint frames, fill the bounds at once.

        Returns the new store rows. With ``rows``, only those pairs (and their moving
        geoms) are filled; the other pairs get the vacuous bounds (-inf, +inf) and their
        geoms the plain lever arms (axis distance +inf, twist arms 1e30), so a use beyond
        ``rows`` stays sound: it only falls back to exact distances and the looser bound.
        """
        K, U = len(qs), self._pair_geoms
        n = self.joint_ids.size
        sel = self._every_pair if rows is None else self._selection(rows)
        xpos = np.empty((K, U.size, 3))
        xmat = np.empty((K, U.size, 9))
        anchors = np.empty((K, n, 3))
        axes = np.empty((K, n, 3))
        for i, q in enumerate(qs):
            d = self._posed(q)
            xpos[i] = d.geom_xpos[U]
            xmat[i] = d.geom_xmat[U]
            anchors[i] = d.xanchor[self.joint_ids]
            axes[i] = d.xaxis[self.joint_ids]
        rot = xmat.reshape(K, U.size, 3, 3)
        local = self._local_corners_t if sel.all_moving else self._local_corners_t[sel.moving]
        axis_dist, twist_arm = geom_axis_data(
            xpos[:, sel.moving_in_pairs], rot[:, sel.moving_in_pairs], local, anchors, axes
        )
        if not sel.all_moving:  # moving geoms outside the selection: the plain lever arms
            full_dist = np.full((K, self._moving.size, n), np.inf)
            full_twist = np.full((K, self._moving.size, n, 3), UNFILLED_TWIST)
            full_dist[:, sel.moving] = axis_dist
            full_twist[:, sel.moving] = twist_arm
            axis_dist, twist_arm = full_dist, full_twist
        lower, upper = self._bounds.bounds(xpos, rot, sel.pairs)
        return self._store.add(np.array(qs), lower, upper, axis_dist, twist_arm, axes)

    def _fill_exact(self, samples: np.ndarray, pairs: np.ndarray, caps: np.ndarray) -> None:
        """Exact signed distances (capped) for the (sample, pair) entries not yet filled.

        Entries repeating a (sample, pair) keep the largest cap; each sample is posed once.
        """
        store = self._store
        todo = np.flatnonzero(np.isnan(store.exact[samples, pairs]))
        if todo.size == 0:
            return
        key = samples[todo] * self.g1.size + pairs[todo]
        order = np.lexsort((-caps[todo], key))  # by key, the largest cap first
        key, first = np.unique(key[order], return_index=True)
        cap = caps[todo][order][first]
        rows, cols = np.divmod(key, self.g1.size)
        g1, g2, m, distance = self._g1_list, self._g2_list, self.model, mujoco.mj_geomDistance
        rows_list, cols_list, caps_list = rows.tolist(), cols.tolist(), cap.tolist()
        self.exact_queries += len(rows_list)
        values = []
        last, d = rows_list[0], self._posed(store.q[rows_list[0]])
        for s, p, c in zip(rows_list, cols_list, caps_list, strict=True):
            if s != last:
                d, last = self._posed(store.q[s]), s
            values.append(distance(m, d, g1[p], g2[p], c, None))
        store.exact[rows, cols] = values

    def _motion(self, a: SampleView, b: SampleView, rows: np.ndarray, dq: np.ndarray):
        """Per pair in ``rows``: bound on its distance change along the segment a → b."""
        ia = np.full(rows.size, a.index)
        ib = np.full(rows.size, b.index)
        dq_rows = np.broadcast_to(dq, (rows.size, dq.size))
        return self._bound.tight(self._store, ia, ib, rows, dq_rows)

    # ----------------------------------------------------------------- certificate
    def certify_segment(
        self,
        q_a: np.ndarray,
        q_b: np.ndarray,
        deadline: float | None = None,
        max_samples: int | None = None,
    ) -> tuple[bool, str]:
        """(certified, reason) for the straight segment q_a → q_b.

        Reasons on failure: a named penetrating pair, ``"timeout"``, or ``"budget"`` when
        more than ``max_samples`` (default: the certifier's) new samples would be needed.
        """
        return self.certify_segments([(q_a, q_b)], deadline, max_samples)[0]

    def certify_segments(
        self,
        segments: Sequence[tuple[np.ndarray, np.ndarray]],
        deadline: float | None = None,
        max_samples: int | None = None,
    ) -> list[tuple[bool, str]]:
        """(certified, reason) for each straight segment; all are examined together.

        ``max_samples`` bounds the interior samples of each segment.
        """
        budget = self.max_samples if max_samples is None else int(max_samples)
        results: list[tuple[bool, str]] = [(True, "")] * len(segments)
        memos, todo = [], []
        for k, (q_a, q_b) in enumerate(segments):
            memo = (
                np.ascontiguousarray(q_a, dtype=float).tobytes()
                + np.ascontiguousarray(q_b, dtype=float).tobytes()
            )
            memos.append(memo)
            if memo not in self._certified:
                todo.append(k)
        if not todo:
            return results
        if self._store.size > _MAX_SAMPLES_KEPT:
            self.reset()
        ends = self._sample_rows([q for k in todo for q in segments[k]])
        failed = self._certify(ends[0::2], ends[1::2], deadline, budget)
        if len(self._certified) > 65536:
            self._certified.clear()
        for j, k in enumerate(todo):
            reason = failed.get(j)
            if reason is None:
                self._certified.add(memos[k])
            else:
                results[k] = (False, reason)
        return results

    def _certify(
        self, ia: np.ndarray, ib: np.ndarray, deadline: float | None, budget: int
    ) -> dict[int, str]:
        """Failure reasons of the segments ``ia[s] → ib[s]`` (store rows) that do not certify."""
        level = self._first_level(ia, ib)
        T = ia.size
        failed: dict[int, str] = {}
        created = np.zeros(T, dtype=int)
        while level.piece.size:
            if deadline is not None and time.perf_counter() > deadline:
                for s in np.unique(level.segment[level.piece]).tolist():
                    failed.setdefault(int(s), "timeout")
                break
            level = self._examine(level, failed, created, budget)
        return failed

    def _first_level(self, ia: np.ndarray, ib: np.ndarray) -> _Level:
        """Entries of the whole segments that the configuration-free lever arms do not clear.

        All pairs of all segments at once as (segments, pairs) arrays: rows of the store
        and one matrix product, instead of one gathered entry per (segment, pair).
        """
        store = self._store
        dq = np.abs(self.space.difference(store.q[ia], store.q[ib]))
        slack = 2.0 * (self.allowance + self.tolerance)
        clear = store.row_values(ia) + store.row_values(ib) + slack >= dq @ self._bound.lever_t
        segment, pair = np.nonzero(~clear)
        return _Level(ia, ib, np.arange(ia.size), segment, pair)

    def _examine(
        self, level: _Level, failed: dict[int, str], created: np.ndarray, budget: int
    ) -> _Level:
        """One level: bound every entry, settle what exact distances can, split the rest."""
        store, empty = self._store, _Level(*(np.zeros(0, dtype=int),) * 5)
        dq_piece = self.space.difference(store.q[level.ia], store.q[level.ib])
        piece, pair = level.piece, level.pair
        sa, sb = level.ia[piece], level.ib[piece]
        slack = self.allowance[pair] + self.tolerance
        va, vb = store.values(sa, pair), store.values(sb, pair)
        # the configuration-free lever arms clear most entries; tighter bounds for the rest
        rest = np.flatnonzero(va + vb + 2.0 * slack < self._bound.lever(pair, dq_piece[piece]))
        if rest.size == 0:
            return empty
        piece, pair, sa, sb = piece[rest], pair[rest], sa[rest], sb[rest]
        slack, va, vb = slack[rest], va[rest], vb[rest]
        D = self._bound.tight(store, sa, sb, pair, dq_piece[piece])
        need = D - 2.0 * slack
        bad = va + vb < need
        # exact distances only where they could settle the pair: lower < need <= upper
        ua, ub = store.upper[sa, pair], store.upper[sb, pair]
        helpable = np.flatnonzero(bad & (ua + ub >= need))
        if helpable.size:
            # first the end whose exact distance can add more; the other one only when the
            # pair is still short and that end can still close the gap
            h = helpable
            caps = np.maximum(D[h], 1e-4) + 1e-6
            first_a = (ua[h] - va[h]) >= (ub[h] - vb[h])
            self._fill_exact(np.where(first_a, sa[h], sb[h]), pair[h], caps)
            va_h, vb_h = store.values(sa[h], pair[h]), store.values(sb[h], pair[h])
            still = (va_h + vb_h < need[h]) & (
                np.where(first_a, va_h + ub[h], ua[h] + vb_h) >= need[h]
            )
            if still.any():
                self._fill_exact(
                    np.where(first_a, sb[h], sa[h])[still], pair[h][still], caps[still]
                )
            va, vb = store.values(sa, pair), store.values(sb, pair)
            for rows, v in ((sa, va), (sb, vb)):
                hit = np.flatnonzero(~np.isnan(store.exact[rows, pair]) & (v + slack < 0.0))
                for e in hit.tolist():
                    p = int(pair[e])
                    name = self._pair_name(p, float(v[e] + self.allowance[p]))
                    failed.setdefault(int(level.segment[piece[e]]), name)
            bad = va + vb < need
        if failed:
            bad &= ~np.isin(level.segment[piece], list(failed))
        keep = np.flatnonzero(bad)
        if keep.size == 0:
            return empty
        gap = need[keep] - va[keep] - vb[keep]
        order = keep[np.lexsort((-gap, piece[keep]))]  # by piece, the worst pair first
        return self._split(level, dq_piece, piece[order], pair[order], D[order], va[order],
                           vb[order], slack[order], failed, created, budget)  # fmt: skip

    def _split(
        self, level, dq_piece, piece, pair, D, va, vb, slack, failed, created, budget
    ) -> _Level:
        """Next level: each piece with failing pairs split where its worst pair needs samples.

        Samples spread over the stretch the worst pair's end distances leave uncovered, as
        many as its shortfall suggests (2 to ``max_pieces`` pieces); they fill bounds for
        the failing pairs alone, and only those pairs are examined on the new pieces.
        """
        store = self._store
        starts = np.flatnonzero(np.r_[True, piece[1:] != piece[:-1]]).tolist()
        stops = [*starts[1:], piece.size]
        new_q: list[np.ndarray] = []
        spans = []
        for s0, s1 in zip(starts, stops, strict=True):
            i = int(piece[s0])
            seg = int(level.segment[i])
            if seg in failed:
                continue
            Dw, da, db, sl = float(D[s0]), float(va[s0]), float(vb[s0]), float(slack[s0])
            if self.min_displacement > Dw:
                failed[seg] = f"could not separate pair {self._pair_name(int(pair[s0]), None)}"
                continue
            if created[seg] > budget:
                failed[seg] = "budget"
                continue
            cover = da + db + 2.0 * sl
            cap = self.max_pieces
            pieces = cap if cover <= 0 else min(max(math.ceil(Dw / cover), 2), cap)
            lo = min(max((da + sl) / Dw, 0.0), 1.0)
            hi = min(max(1.0 - (db + sl) / Dw, lo), 1.0)
            ts = [min(max(lo + (hi - lo) * j / pieces, 0.02), 0.98) for j in range(1, pieces)]
            q_a, dq = store.q[level.ia[i]], dq_piece[i]
            new_q.extend(q_a + t * dq for t in ts)
            created[seg] += len(ts)
            spans.append((i, len(ts), s0, s1))
        if not spans:
            return _Level(*(np.zeros(0, dtype=int),) * 5)
        fill = np.unique(np.concatenate([pair[s0:s1] for _, _, s0, s1 in spans]))
        new_rows = self._create(new_q, fill).tolist()
        ia, ib, seg_of, pieces_of, pairs_of = [], [], [], [], []
        used = 0
        for i, k, s0, s1 in spans:
            chain = [int(level.ia[i]), *new_rows[used : used + k], int(level.ib[i])]
            used += k
            for left, right in itertools.pairwise(chain):
                pieces_of.append(np.full(s1 - s0, len(ia)))
                pairs_of.append(pair[s0:s1])
                ia.append(left)
                ib.append(right)
                seg_of.append(int(level.segment[i]))
        return _Level(
            np.array(ia), np.array(ib), np.array(seg_of),
            np.concatenate(pieces_of), np.concatenate(pairs_of),
        )  # fmt: skip

    def _pair_name(self, p: int, depth: float | None) -> str:
        m = self.model
        n1 = m.body(int(m.geom_bodyid[self.g1[p]])).name
        n2 = m.body(int(m.geom_bodyid[self.g2[p]])).name
        if depth is None:
            return f"{n1}-{n2}"
        return f"{n1}-{n2} penetrates ({-depth:.2e} m beyond its allowance)"

    def certify_path(
        self, path: np.ndarray, deadline: float | None = None
    ) -> tuple[bool, int | None, str]:
        """(certified, first failing segment, reason) for an (N, dof) polyline."""
        path = np.asarray(path, dtype=float)
        if len(path) == 1:
            ok, why = self.certify_segment(path[0], path[0], deadline)
            return ok, None if ok else 0, why
        verdicts = self.certify_segments(list(itertools.pairwise(path)), deadline)
        for k, (ok, why) in enumerate(verdicts):
            if not ok:
                return False, k, why
        return True, None, ""

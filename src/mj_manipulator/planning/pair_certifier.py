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
on all of it. Lower bounds come from bounding spheres and world-aligned
boxes; exact distances (``mujoco.mj_geomDistance``, capped at what the test needs) only
for pairs whose bounds are not enough. Two permanently close links (the Panda's link5 and
link7 are 2 cm apart) then only need fine samples where the joints between them move.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from typing import NamedTuple

import mujoco
import numpy as np

from mj_manipulator.collision.pair_bounds import BoundRows, PairBounds
from mj_manipulator.planning.joint_space import JointSpace

#: Twist arm given to moving geoms a partial sample did not fill: any motion then gets
#: an enormous first-order bound, so the lever-arm bound decides (sound, looser).
_UNFILLED_TWIST = 1e30


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (broadcasting; cheaper than np.cross for small arrays)."""
    u0, u1, u2 = u[..., 0], u[..., 1], u[..., 2]
    v0, v1, v2 = v[..., 0], v[..., 1], v[..., 2]
    return np.stack([u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0], axis=-1)


class _Sample:
    """One configuration: per-pair bounds and distances, per-geom axis data (all filled)."""

    __slots__ = ("anchors", "axes", "axis_dist", "exact", "lower", "q", "twist_arm", "upper")

    def __init__(self, q, lower, upper, anchors, axes, axis_dist, twist_arm) -> None:
        self.q = q
        self.lower = lower  # (pairs,) lower bounds on the signed distance
        self.upper = upper  # (pairs,) upper bounds
        self.exact = np.full(lower.shape[0], np.nan)  # exact distances, filled on demand
        self.anchors = anchors  # (n, 3) joint anchors
        self.axes = axes  # (n, 3) joint axes
        self.axis_dist = axis_dist  # (moving, n) farthest box corner from each axis
        self.twist_arm = twist_arm  # (moving, n, 3) u_k x (c_m - a_k)


class _Selection(NamedTuple):
    """Which pair bounds and moving-geom data a batch of samples fills (index arrays)."""

    pairs: BoundRows  # the pairs, for PairBounds.bounds
    moving: np.ndarray  # moving geoms (indices into the moving-geom list)
    moving_in_pairs: np.ndarray  # the same geoms as indices into the pair geoms
    all_moving: bool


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
        o1, o2 = geom_owner[g1], geom_owner[g2]
        g_down = np.where(o2 >= o1, g2, g1)
        lo, hi = np.minimum(o1, o2), np.maximum(o1, o2)
        k = np.arange(n)
        self._mask = ((k[None, :] > lo[:, None]) & (k[None, :] <= hi[:, None])).astype(float)
        self._moving, self._pair_moving = np.unique(g_down, return_inverse=True)
        self._bounds = PairBounds(model, g1, g2)
        self._pair_geoms = self._bounds.geoms
        self._R = geom_levers[self._moving]
        # x @ _suffix: suffix sums Σ_{j>=k} x_j; x @ _strict_prefix: Σ_{j<k} x_j
        self._suffix = np.tril(np.ones((n, n)))
        self._strict_prefix = np.triu(np.ones((n, n)), 1)
        # moving geoms as indices into the pair geoms (every moving geom is in some pair)
        self._moving_in_pairs = np.searchsorted(self._pair_geoms, self._moving)
        aabb = model.geom_aabb[self._moving]
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
        self._local_corners = aabb[:, None, :3] + signs[None, :, :] * aabb[:, None, 3:]
        self._local_corners_t = np.ascontiguousarray(self._local_corners.transpose(0, 2, 1))
        self._corner_radius = np.linalg.norm(self._local_corners, axis=2).max(axis=1)
        self._every_pair = self._selection(np.arange(g1.size))
        self._hinge = model.jnt_type[joint_ids] == int(mujoco.mjtJoint.mjJNT_HINGE)
        self._all_hinges = bool(self._hinge.all())
        self.first_order = True  # use the first-order (twist) motion bound too
        self.max_pieces = 4  # most pieces one failing segment is split into
        self.queries = 0  # configurations posed
        self.exact_queries = 0  # mj_geomDistance calls
        self._posed_key: bytes | None = None
        self._data: mujoco.MjData | None = None
        self._cache: dict[bytes, _Sample] = {}
        self._certified: set[bytes] = set()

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

    def sample(self, q: np.ndarray) -> _Sample:
        """The (cached) sample at ``q``."""
        return self.samples([q])[0]

    def samples(self, qs: Sequence[np.ndarray]) -> list[_Sample]:
        """The (cached) samples at ``qs``; the new ones are filled in one vectorized pass.

        Everything but exact distances is computed while the data is posed at each
        configuration, so later queries on a sample need no re-posing. Filling K samples
        at once takes the same number of numpy calls as filling one.
        """
        qs = [np.ascontiguousarray(q, dtype=float) for q in qs]
        keys = [q.tobytes() for q in qs]
        out: list[_Sample | None] = [self._cache.get(k) for k in keys]
        new = [i for i, smp in enumerate(out) if smp is None]
        if new:
            if len(self._cache) > 4096:
                self._cache.clear()
            for i, smp in zip(new, self._create([qs[i] for i in new]), strict=True):
                self._cache[keys[i]] = out[i] = smp
        return out  # type: ignore[return-value]

    def _create(self, qs: list[np.ndarray], rows: np.ndarray | None = None) -> list[_Sample]:
        """Pose each configuration, gather geom and joint frames, fill the bounds at once.

        With ``rows``, only those pairs (and their moving geoms) are filled; the other
        pairs get the vacuous bounds (-inf, +inf) and their geoms the plain lever arms
        (axis distance +inf, twist arms 1e30), so a use beyond ``rows`` stays sound: it
        only falls back to exact distances and the looser motion bound.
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
        axis_dist, twist_arm = self._geom_axis_data(xpos, rot, anchors, axes, sel)
        lower, upper = self._bounds.bounds(xpos, rot, sel.pairs)
        return [
            _Sample(
                qs[i].copy(), lower[i], upper[i], anchors[i], axes[i], axis_dist[i], twist_arm[i]
            )
            for i in range(K)
        ]

    def _geom_axis_data(self, xpos, rot, anchors, axes, sel) -> tuple[np.ndarray, np.ndarray]:
        """Per sample, moving geom and joint: farthest box corner from the axis, twist arm."""
        K = xpos.shape[0]
        mi = sel.moving_in_pairs
        m = mi.size
        centre = xpos[:, mi]  # (K, m, 3)
        local = self._local_corners_t if sel.all_moving else self._local_corners_t[sel.moving]
        corners = centre[..., None] + rot[:, mi] @ local  # (K, m, 3, 8)
        c = corners.transpose(0, 1, 3, 2).reshape(K, m * 8, 3)  # box corners, world
        a, u = anchors, axes  # (K, n, 3) joint anchors and unit axes
        # Distance of every corner from every joint axis, with small matrix products instead
        # of (K, m, 8, n, 3) broadcasts: |c - a|^2 - ((c - a) . u)^2.
        along = c @ u.transpose(0, 2, 1) - (a * u).sum(axis=2)[:, None, :]
        dist2 = (
            (c * c).sum(axis=2)[:, :, None]
            - 2.0 * (c @ a.transpose(0, 2, 1))
            + (a * a).sum(axis=2)[:, None, :]
        )
        perp = np.sqrt(np.maximum(dist2 - along * along, 0.0)).reshape(K, m, 8, -1)
        twist = _cross(u[:, None, :, :], centre[:, :, None, :] - a[:, None, :, :])
        if sel.all_moving:
            return perp.max(axis=2), twist
        n, total = anchors.shape[1], self._moving.size
        axis_dist = np.full((K, total, n), np.inf)
        twist_arm = np.full((K, total, n, 3), _UNFILLED_TWIST)
        axis_dist[:, sel.moving] = perp.max(axis=2)
        twist_arm[:, sel.moving] = twist
        return axis_dist, twist_arm

    def _fill_exact(self, s: _Sample, rows: np.ndarray, caps: np.ndarray) -> None:
        """Exact signed distances (capped) for ``rows`` of sample ``s``."""
        todo = np.isnan(s.exact[rows])
        if not todo.any():
            return
        d = self._posed(s.q)
        m = self.model
        for p, cap in zip(rows[todo], caps[todo], strict=True):
            self.exact_queries += 1
            s.exact[p] = mujoco.mj_geomDistance(m, d, int(self.g1[p]), int(self.g2[p]), cap, None)

    @staticmethod
    def _value(s: _Sample, rows: np.ndarray) -> np.ndarray:
        e = s.exact[rows]
        return np.where(np.isnan(e), s.lower[rows], e)

    def _motion(self, a: _Sample, b: _Sample, rows: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """Per pair in ``rows``: bound on its distance change along the segment a → b.

        The smaller of (1) Σ_k r_k |Δq_k| with the tightened lever arms, and (2) the
        first-order bound |v_e| + A/2 at either end e: v_e is the relative rigid-body
        velocity (per unit segment parameter) of the downstream geom's box, from the
        twist Σ_k (u_k, u_k × (c - a_k)) Δq_k, and A bounds its rate of change:
        Σ_k |Δq_k| (2 W_k r_k + S_k) with W_k = Σ_{j<k} |Δq_j| and S_k = Σ_{j>=k} r_j |Δq_j|
        over the joints between the two geoms.
        """
        pm = self._pair_moving[rows]
        R = self._R[pm]
        mask = self._mask[rows]
        signed = mask * dq  # Δq_k over the joints that move the pair
        w = np.abs(signed)
        Rw = R * w
        S = Rw @ self._suffix  # Σ_{j>=k} r_j |Δq_j|
        near = np.minimum(a.axis_dist[pm], b.axis_dist[pm])
        near += S
        near -= Rw
        tight = (
            np.minimum(R, near, out=near)
            if self._all_hinges
            else np.where(self._hinge, np.minimum(R, near), R)
        )
        tight *= w
        l1 = tight.sum(axis=1)
        if not (self.first_order and self._all_hinges):
            return l1
        W = w @ self._strict_prefix  # Σ_{j<k} |Δq_j|
        W *= 2.0 * R
        W += S
        W *= w
        half_A = 0.5 * W.sum(axis=1)
        radius = self._corner_radius[pm]
        # both ends at once: twist arms (2, p, n, 3), joint axes (2, n, 3)
        v = np.einsum("pk,epkc->epc", signed, np.stack((a.twist_arm[pm], b.twist_arm[pm])))
        omega = signed @ np.stack((a.axes, b.axes))  # (2, p, 3)
        v *= v
        omega *= omega
        speed = np.sqrt(v.sum(axis=2))
        speed += np.sqrt(omega.sum(axis=2)) * radius
        best = speed.min(axis=0)
        best += half_A
        return np.minimum(l1, best, out=best)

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
        space, tol = self.space, self.tolerance
        budget = self.max_samples if max_samples is None else int(max_samples)
        memo = (
            np.ascontiguousarray(q_a, dtype=float).tobytes()
            + np.ascontiguousarray(q_b, dtype=float).tobytes()
        )
        if memo in self._certified:
            return True, ""
        start_queries = self.queries
        a, b = self.samples([q_a, q_b])
        all_rows = np.arange(self.g1.size)
        stack = [(a, b, all_rows)]
        while stack:
            a, b, rows = stack.pop()
            dq = space.difference(a.q, b.q)  # signed: the first-order bound needs directions
            D = self._motion(a, b, rows, dq)
            al = self.allowance[rows]
            need = D - 2.0 * (al + tol)
            va, vb = self._value(a, rows), self._value(b, rows)
            bad = va + vb < need
            # exact distances only where they could settle the pair: lower < need <= upper
            helpable = bad & (a.upper[rows] + b.upper[rows] >= need)
            if helpable.any():
                rb, caps = rows[helpable], np.maximum(D[helpable], 1e-4) + 1e-6
                self._fill_exact(a, rb, caps)
                self._fill_exact(b, rb, caps)
                va, vb = self._value(a, rows), self._value(b, rows)
                for s, v in ((a, va), (b, vb)):
                    hit = np.flatnonzero(~np.isnan(s.exact[rows]) & (v + al + tol < 0))
                    if hit.size:
                        p = int(rows[hit[0]])
                        return False, self._pair_name(p, float(v[hit[0]] + al[hit[0]]))
                bad = va + vb < need
            if not bad.any():
                continue
            idx = np.flatnonzero(bad)
            w = int(idx[np.argmax(need[idx] - va[idx] - vb[idx])])
            Dw, da, db = float(D[w]), float(va[w]), float(vb[w])
            slack = float(al[w]) + tol
            if self.min_displacement > Dw:
                return False, f"could not separate pair {self._pair_name(int(rows[w]), None)}"
            if self.queries - start_queries > budget:
                return False, "budget"
            if deadline is not None and time.perf_counter() > deadline:
                return False, "timeout"
            # samples spread over the stretch the end distances leave uncovered, as many as
            # the worst pair's shortfall suggests (2 to max_pieces pieces)
            cover = da + db + 2.0 * slack
            cap = self.max_pieces
            pieces = cap if cover <= 0 else min(max(math.ceil(Dw / cover), 2), cap)
            lo = min(max((da + slack) / Dw, 0.0), 1.0)
            hi = min(max(1.0 - (db + slack) / Dw, lo), 1.0)
            ts = [min(max(lo + (hi - lo) * i / pieces, 0.02), 0.98) for i in range(1, pieces)]
            sub = rows[idx]
            # samples inside a segment serve only its failing pairs: fill just those
            chain = [a, *self._create([a.q + t * dq for t in ts], sub), b]
            for left, right in zip(chain[-2::-1], chain[:0:-1], strict=True):
                stack.append((left, right, sub))
        if len(self._certified) > 65536:
            self._certified.clear()
        self._certified.add(memo)
        return True, ""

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
        for k in range(len(path) - 1):
            ok, why = self.certify_segment(path[k], path[k + 1], deadline)
            if not ok:
                return False, k, why
        return True, None, ""

"""Samples of the pairwise certificate: per-configuration bounds in growable arrays.

A sample is one configuration of the arm with everything the certificate reads there:
lower and upper bounds on every certified pair's signed distance (bounding spheres and
world-aligned boxes, :class:`~mj_manipulator.collision.pair_bounds.PairBounds`), exact
distances filled on demand, and per moving geom the farthest corner of its bounding box
from every joint axis and the twist arms ``u_k × (c - a_k)``. Samples live as rows of a
:class:`SampleStore` so the certificate can gather them for many segment pieces at once
(one numpy call per quantity instead of one per piece).
"""

from __future__ import annotations

import numpy as np

#: Twist arm given to moving geoms a partial sample did not fill: any motion then gets
#: an enormous first-order bound, so the lever-arm bound decides (sound, looser).
UNFILLED_TWIST = 1e30


def cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (broadcasting; cheaper than np.cross for small arrays)."""
    u0, u1, u2 = u[..., 0], u[..., 1], u[..., 2]
    v0, v1, v2 = v[..., 0], v[..., 1], v[..., 2]
    return np.stack([u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0], axis=-1)


def geom_axis_data(
    centre: np.ndarray, rot: np.ndarray, local: np.ndarray, anchors: np.ndarray, axes: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Per sample, geom and joint: farthest box corner from the joint axis, and twist arm.

    ``centre`` (K, m, 3) and ``rot`` (K, m, 3, 3) are the geoms' world poses, ``local``
    (m, 3, 8) their bounding-box corners in the geom frame, ``anchors`` and ``axes`` (K, n,
    3) the joints. Returns (K, m, n) distances and (K, m, n, 3) arms ``u_k × (c - a_k)``.
    """
    K, m = centre.shape[0], centre.shape[1]
    corners = centre[..., None] + rot @ local  # (K, m, 3, 8)
    c = corners.transpose(0, 1, 3, 2).reshape(K, m * 8, 3)  # box corners, world
    a, u = anchors, axes
    # Distance of every corner from every joint axis, with small matrix products instead
    # of (K, m, 8, n, 3) broadcasts: |c - a|^2 - ((c - a) . u)^2.
    along = c @ u.transpose(0, 2, 1) - (a * u).sum(axis=2)[:, None, :]
    dist2 = (
        (c * c).sum(axis=2)[:, :, None]
        - 2.0 * (c @ a.transpose(0, 2, 1))
        + (a * a).sum(axis=2)[:, None, :]
    )
    perp = np.sqrt(np.maximum(dist2 - along * along, 0.0)).reshape(K, m, 8, -1)
    twist = cross(u[:, None, :, :], centre[:, :, None, :] - a[:, None, :, :])
    return perp.max(axis=2), twist


class SampleStore:
    """Rows of sample data: ``q``, pair bounds and exact distances, moving-geom axis data."""

    def __init__(self, pairs: int, moving: int, dof: int, capacity: int = 64) -> None:
        self.pairs, self.moving, self.dof = pairs, moving, dof
        self.size = 0
        self._allocate(capacity)

    def _allocate(self, capacity: int) -> None:
        P, M, n = self.pairs, self.moving, self.dof
        self.q = np.empty((capacity, n))
        self.lower = np.empty((capacity, P))  # lower bounds on each pair's signed distance
        self.upper = np.empty((capacity, P))
        self.exact = np.empty((capacity, P))  # exact distances (NaN until filled)
        self.axis_dist = np.empty((capacity, M, n))  # farthest box corner from each axis
        self.twist = np.empty((capacity, M, n, 3))  # u_k × (c_m - a_k)
        self.axes = np.empty((capacity, n, 3))  # joint axes

    def clear(self) -> None:
        """Forget every sample (the arrays are kept)."""
        self.size = 0

    def add(
        self,
        q: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        axis_dist: np.ndarray,
        twist: np.ndarray,
        axes: np.ndarray,
    ) -> np.ndarray:
        """Append K samples (leading dimension K of every argument); returns their rows."""
        k = q.shape[0]
        end = self.size + k
        if end > self.q.shape[0]:
            old = {name: getattr(self, name)[: self.size] for name in _FIELDS}
            self._allocate(max(2 * self.q.shape[0], end))
            for name, values in old.items():
                getattr(self, name)[: self.size] = values
        rows = np.arange(self.size, end)
        self.q[rows] = q
        self.lower[rows] = lower
        self.upper[rows] = upper
        self.exact[rows] = np.nan
        self.axis_dist[rows] = axis_dist
        self.twist[rows] = twist
        self.axes[rows] = axes
        self.size = end
        return rows

    def row_values(self, rows: np.ndarray) -> np.ndarray:
        """(rows, pairs): the exact distance where filled, else the lower bound."""
        e = self.exact[rows]
        return np.where(np.isnan(e), self.lower[rows], e)

    def values(self, rows: np.ndarray, pairs: np.ndarray) -> np.ndarray:
        """Per (row, pair): the exact distance where filled, else the lower bound."""
        e = self.exact[rows, pairs]
        return np.where(np.isnan(e), self.lower[rows, pairs], e)


_FIELDS = ("q", "lower", "upper", "exact", "axis_dist", "twist", "axes")


class SampleView:
    """One sample of a store, read through attributes (the arrays are the store's rows)."""

    __slots__ = ("index", "store")

    def __init__(self, store: SampleStore, index: int) -> None:
        self.store, self.index = store, int(index)

    @property
    def q(self) -> np.ndarray:
        """The configuration."""
        return self.store.q[self.index]

    @property
    def lower(self) -> np.ndarray:
        """Lower bounds on the pairs' signed distances."""
        return self.store.lower[self.index]

    @property
    def upper(self) -> np.ndarray:
        """Upper bounds on the pairs' signed distances."""
        return self.store.upper[self.index]

    @property
    def exact(self) -> np.ndarray:
        """Exact distances (NaN where not computed)."""
        return self.store.exact[self.index]

    @property
    def axes(self) -> np.ndarray:
        """Joint axes (n, 3)."""
        return self.store.axes[self.index]

    @property
    def axis_dist(self) -> np.ndarray:
        """(moving, n) farthest box corner from each joint axis."""
        return self.store.axis_dist[self.index]

    @property
    def twist_arm(self) -> np.ndarray:
        """(moving, n, 3) twist arms."""
        return self.store.twist[self.index]

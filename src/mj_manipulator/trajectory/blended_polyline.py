"""Polylines with quadratic corner blends, as a piecewise quadratic path ``q(s)``.

Every interior corner ``W`` is replaced by a quadratic Bezier curve with control points
``W - d*a``, ``W``, ``W + d*b`` (``a``, ``b``: unit directions of the segments in and out),
whose distance from the polyline is at most ``d * sin(turn) / 4``; ``d`` is chosen so that
this is at most the corner's deviation budget. Blends lie in the convex hull of points on
the polyline, so a box of joint position limits that holds the waypoints holds the whole
path. Corners that turn back on themselves (or have a zero budget) become stops: the path
is split there into sections that start and end at rest. Lines are parameterised by arc
length.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mj_manipulator.trajectory.retiming_settings import RetimingSettings


@dataclass(frozen=True)
class BlendedPolyline:
    """A polyline with quadratic corner blends, stored as a piecewise quadratic ``q(s)``.

    Piece ``p`` covers ``s`` in ``[s_start[p], s_start[p] + length[p]]`` and, with
    ``r = (s - s_start[p]) / length[p]``, is ``c0[p] + c1[p] r + c2[p] r^2``.
    """

    waypoints: np.ndarray
    c0: np.ndarray
    c1: np.ndarray
    c2: np.ndarray
    s_start: np.ndarray
    length: np.ndarray
    is_blend: np.ndarray
    #: Waypoint index of a blend's corner, -1 for lines.
    corner: np.ndarray
    #: Polyline segments a piece belongs to (a line: its segment twice; a blend: in, out).
    segment_in: np.ndarray
    segment_out: np.ndarray
    #: (first piece, one past last piece) of each section that starts and ends at rest.
    sections: tuple[tuple[int, int], ...]

    @property
    def stops(self) -> int:
        """Number of interior rest points (section boundaries)."""
        return len(self.sections) - 1

    def section_end(self, section: int) -> float:
        """Path parameter at the end of a section."""
        last = self.sections[section][1] - 1
        return float(self.s_start[last] + self.length[last])

    def piece_at(
        self, s: np.ndarray, first: int | np.ndarray, last: int | np.ndarray
    ) -> np.ndarray:
        """Index of the piece holding each ``s``, restricted to pieces ``first..last``."""
        idx = np.searchsorted(self.s_start, s, side="right") - 1
        return np.clip(idx, first, last)

    def evaluate(
        self, s: np.ndarray, piece: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, first and second derivative w.r.t. ``s`` at ``s`` on the given pieces."""
        length = self.length[piece][:, None]
        r = np.clip((s - self.s_start[piece])[:, None] / length, 0.0, 1.0)
        c1, c2 = self.c1[piece], self.c2[piece]
        q = self.c0[piece] + r * (c1 + r * c2)
        dq = (c1 + 2.0 * r * c2) / length
        ddq = 2.0 * c2 / length**2
        return q, dq, ddq


def build_blended_polyline(
    waypoints: np.ndarray, budgets: np.ndarray, settings: RetimingSettings
) -> BlendedPolyline:
    """Blend each interior corner within its deviation budget (0 = stop at the corner)."""
    W = waypoints
    n = W.shape[0]
    seg = np.diff(W, axis=0)
    seg_len = np.linalg.norm(seg, axis=1)
    dirs = seg / seg_len[:, None]
    half = np.zeros(n)  # blend reach along each adjacent segment
    stop = np.zeros(n, dtype=bool)
    cos_stop = math.cos(settings.stop_turn_angle)
    for c in range(1, n - 1):
        a, b = dirs[c - 1], dirs[c]
        cos_turn = float(np.clip(a @ b, -1.0, 1.0))
        sin_turn = float(np.linalg.norm(b - cos_turn * a))
        if sin_turn <= 1e-9 and cos_turn > 0.0:
            continue  # straight continuation: already smooth
        if budgets[c] <= 0.0 or cos_turn < cos_stop:
            stop[c] = True
            continue
        frac = settings.max_blend_fraction
        half[c] = min(4.0 * budgets[c] / sin_turn, frac * seg_len[c - 1], frac * seg_len[c])

    c0, c1, c2, lengths, blend, corner, seg_in, seg_out = ([] for _ in range(8))
    sections: list[tuple[int, int]] = []
    section_first = 0

    def add(p0, d1, d2, length, is_blend, corner_idx, s_in, s_out):
        c0.append(p0)
        c1.append(d1)
        c2.append(d2)
        lengths.append(length)
        blend.append(is_blend)
        corner.append(corner_idx)
        seg_in.append(s_in)
        seg_out.append(s_out)

    for i in range(n - 1):
        start = W[i] + half[i] * dirs[i]
        end = W[i + 1] - half[i + 1] * dirs[i]
        line_len = seg_len[i] - half[i] - half[i + 1]
        if line_len > 1e-12:
            add(start, end - start, np.zeros_like(start), line_len, False, -1, i, i)
        c = i + 1
        if half[c] > 0.0:
            p0, p1 = end, W[c] + half[c] * dirs[c]
            add(p0, 2.0 * (W[c] - p0), p0 - 2.0 * W[c] + p1, 2.0 * half[c], True, c, i, c)
        if c == n - 1 or stop[c]:
            sections.append((section_first, len(c0)))
            section_first = len(c0)

    lengths_arr = np.asarray(lengths, dtype=float)
    s_start = np.concatenate(([0.0], np.cumsum(lengths_arr)[:-1]))
    return BlendedPolyline(
        waypoints=W,
        c0=np.asarray(c0),
        c1=np.asarray(c1),
        c2=np.asarray(c2),
        s_start=s_start,
        length=lengths_arr,
        is_blend=np.asarray(blend, dtype=bool),
        corner=np.asarray(corner, dtype=int),
        segment_in=np.asarray(seg_in, dtype=int),
        segment_out=np.asarray(seg_out, dtype=int),
        sections=tuple(sections),
    )


def distance_to_polyline(geometry: BlendedPolyline, q: np.ndarray, piece: np.ndarray) -> np.ndarray:
    """Upper bound on each sample's distance to the polyline (distance to its own segments)."""
    W = geometry.waypoints
    best = np.full(q.shape[0], np.inf)
    for segments in (geometry.segment_in[piece], geometry.segment_out[piece]):
        a, b = W[segments], W[segments + 1]
        ab = b - a
        t = np.einsum("ij,ij->i", q - a, ab) / np.einsum("ij,ij->i", ab, ab)
        foot = a + np.clip(t, 0.0, 1.0)[:, None] * ab
        best = np.minimum(best, np.linalg.norm(q - foot, axis=1))
    return best

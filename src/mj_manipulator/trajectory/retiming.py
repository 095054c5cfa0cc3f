"""TOPP-RA retiming of joint-space polylines into limit-exact samples at the control rate.

Pipeline (``retime_samples``):

1. Geometry. Consecutive duplicate waypoints are dropped. Every interior corner is replaced
   by a quadratic blend (a quadratic Bezier curve with control points ``W - d*a``, ``W``,
   ``W + d*b``) whose distance from the polyline is at most ``d * sin(turn) / 4``; ``d`` is
   chosen so that this is at most the corner's deviation budget. Blends lie in the convex
   hull of points on the polyline, so a box of joint position limits that holds the
   waypoints holds the whole path. Corners that turn back on themselves (or have a zero
   budget) become stops: the path is split there into sections that start and end at rest.
   The path is a piecewise quadratic ``q(s)`` parameterised by arc length on lines.
2. Timing. Sections made only of (collinear) lines get the exact time-optimal trapezoid;
   sections with blends are timed by TOPP-RA (constant path acceleration per grid stage).
   Grid points sit on both sides of every line/blend junction, so no stage mixes the two
   curvatures at one grid point.
3. Sampling. The timed path is evaluated every ``control_dt``. TOPP-RA enforces limits only
   at grid points, so the samples are measured - analytic velocity ``q' s_dot`` and
   acceleration ``q' s_ddot + q'' s_dot^2`` and the finite differences of consecutive
   positions (with the arm held at rest before the start and after the end) - and time is
   slowed uniformly until every ratio to the limits is at most 1. The duration is rounded
   up to a whole number of control periods, which only slows the motion further.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import toppra
import toppra.algorithm
import toppra.constraint
from toppra.interpolator import AbstractGeometricPath

from mj_manipulator.core.config import KinematicLimits

logger = logging.getLogger(__name__)

#: Default bound (rad, Euclidean over the joint vector) on the distance of every sample
#: from the input polyline.
DEFAULT_MAX_DEVIATION = 0.02

#: Consecutive waypoints closer than this (rad, Euclidean) are treated as one.
DUPLICATE_TOLERANCE = 1e-9

STRATEGY_TRIVIAL = "trivial"
STRATEGY_BLENDED = "blended"
STRATEGY_TIGHTENED = "blended_tightened"
STRATEGY_STOPS = "stop_at_waypoints"


class RetimingError(RuntimeError):
    """Retiming a path failed; ``reason`` says why."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


@dataclass(frozen=True)
class RetimingSettings:
    """Tuning knobs of the retimer; the defaults suit arms at a 125 Hz control rate."""

    #: Largest TOPP-RA grid stage (in path length, rad) on blended sections.
    grid_step: float = 0.05
    #: Minimum number of TOPP-RA stages across one corner blend.
    min_blend_stages: int = 16
    #: A blend may use at most this fraction of each adjacent segment.
    max_blend_fraction: float = 0.5
    #: Corners turning by more than this angle (rad) become stops instead of blends.
    stop_turn_angle: float = math.radians(160.0)
    #: Maximum number of measure-and-slow-down passes before giving up.
    max_scaling_passes: int = 25

    def __post_init__(self) -> None:
        if not self.grid_step > 0:
            raise ValueError(f"grid_step must be > 0, got {self.grid_step}")
        if self.min_blend_stages < 1:
            raise ValueError(f"min_blend_stages must be >= 1, got {self.min_blend_stages}")
        if not 0.0 < self.max_blend_fraction <= 0.5:
            raise ValueError(
                f"max_blend_fraction must be in (0, 0.5], got {self.max_blend_fraction}"
            )
        if not 0.0 < self.stop_turn_angle <= math.pi:
            raise ValueError(f"stop_turn_angle must be in (0, pi], got {self.stop_turn_angle}")
        if self.max_scaling_passes < 1:
            raise ValueError(f"max_scaling_passes must be >= 1, got {self.max_scaling_passes}")


@dataclass(frozen=True)
class RetimingReport:
    """How a trajectory was retimed and what its samples measure against the limits."""

    #: "trivial", "blended", "blended_tightened" or "stop_at_waypoints".
    strategy: str
    #: Deviation bound that was requested (rad).
    max_deviation: float
    #: Upper bound on the measured distance of any sample from the polyline (rad).
    deviation: float
    #: Factor (>= 1) by which the TOPP-RA timing was slowed to make every sample feasible.
    time_scale: float
    #: Largest |velocity| / limit over all samples, analytic and finite-difference.
    velocity_ratio: float
    #: Largest |acceleration| / limit over all samples, analytic and finite-difference.
    acceleration_ratio: float
    #: Number of geometric attempts (1 + deviation tightenings + fallback).
    attempts: int
    #: Number of interior waypoints where the motion comes to rest.
    stops: int
    #: Number of corner blends in the final geometry.
    blends: int


@dataclass(frozen=True)
class RetimedSamples:
    """Raw output of the retimer: uniformly spaced samples plus a report."""

    timestamps: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    report: RetimingReport


# ---------------------------------------------------------------------------- geometry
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

    def piece_at(self, s: np.ndarray, first: np.ndarray, last: np.ndarray) -> np.ndarray:
        """Index of the piece holding each ``s``, restricted to pieces ``first..last``."""
        idx = np.searchsorted(self.s_start, s, side="right") - 1
        return np.clip(idx, first, last)

    def evaluate(self, s: np.ndarray, piece: np.ndarray) -> tuple[np.ndarray, ...]:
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


# ---------------------------------------------------------------------------- timing
@dataclass(frozen=True)
class TimeLaw:
    """Piecewise-constant path acceleration ``s_ddot`` over stages, concatenated over sections."""

    t0: np.ndarray
    dt: np.ndarray
    s0: np.ndarray
    s1: np.ndarray
    sd0: np.ndarray
    u: np.ndarray
    first_piece: np.ndarray
    last_piece: np.ndarray

    @property
    def duration(self) -> float:
        """Total time of the law."""
        return float(self.t0[-1] + self.dt[-1])

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, ...]:
        """Stage index, s, s_dot and s_ddot at times ``t``."""
        i = np.clip(np.searchsorted(self.t0, t, side="right") - 1, 0, self.t0.shape[0] - 1)
        tau = np.clip(t - self.t0[i], 0.0, self.dt[i])
        u, sd0 = self.u[i], self.sd0[i]
        sd = np.maximum(sd0 + u * tau, 0.0)
        s = np.clip(self.s0[i] + tau * (sd0 + 0.5 * u * tau), self.s0[i], self.s1[i])
        return i, s, sd, u


class _SectionPath(AbstractGeometricPath):
    """One section of a BlendedPolyline seen by TOPP-RA as a geometric path."""

    def __init__(self, geometry: BlendedPolyline, section: int) -> None:
        self._geometry = geometry
        self._first, end = geometry.sections[section]
        self._last = end - 1
        self._interval = np.array([geometry.s_start[self._first], geometry.section_end(section)])

    def __call__(self, path_positions, order: int = 0) -> np.ndarray:
        s = np.atleast_1d(np.asarray(path_positions, dtype=float))
        piece = self._geometry.piece_at(s, self._first, self._last)
        out = self._geometry.evaluate(s, piece)[order]
        return out if np.ndim(path_positions) else out[0]

    @property
    def dof(self) -> int:
        """Number of joints."""
        return int(self._geometry.c0.shape[1])

    @property
    def path_interval(self) -> np.ndarray:
        """First and last path parameter of the section."""
        return self._interval


def _section_gridpoints(
    geometry: BlendedPolyline, section: int, settings: RetimingSettings
) -> np.ndarray:
    """TOPP-RA grid: uniform inside pieces, a pair of points straddling each junction."""
    first, end = geometry.sections[section]
    points = [geometry.s_start[first]]
    steps = []
    for p in range(first, end):
        stages = max(1, math.ceil(geometry.length[p] / settings.grid_step))
        if geometry.is_blend[p]:
            stages = max(stages, settings.min_blend_stages)
        steps.append(stages)
    for k, p in enumerate(range(first, end)):
        s0, length, stages = geometry.s_start[p], geometry.length[p], steps[k]
        if k > 0:
            if geometry.is_blend[p] or geometry.is_blend[p - 1]:
                eps = min(
                    1e-6, 0.01 * length / stages, 0.01 * geometry.length[p - 1] / steps[k - 1]
                )
                points.extend((s0 - eps, s0 + eps))
            else:
                points.append(s0)
        points.extend(s0 + length * np.arange(1, stages) / stages)
    points.append(geometry.section_end(section))
    return np.asarray(points, dtype=float)


def _stages_from_velocities(grid: np.ndarray, sd: np.ndarray) -> tuple[np.ndarray, ...]:
    """Stage durations, start velocities and constant accelerations from grid velocities."""
    ds = np.diff(grid)
    x = sd**2
    u = (x[1:] - x[:-1]) / (2.0 * ds)
    speed_sum = sd[:-1] + sd[1:]
    if np.any(speed_sum <= 0.0):
        raise RetimingError("TOPP-RA returned a stage with zero path velocity at both ends")
    return 2.0 * ds / speed_sum, sd[:-1], u


def _time_line_section(
    geometry: BlendedPolyline, section: int, limits: KinematicLimits
) -> tuple[np.ndarray, ...]:
    """Exact time-optimal trapezoid (or triangle) for a section of collinear lines."""
    first, end = geometry.sections[section]
    s_begin, s_end = geometry.s_start[first], geometry.section_end(section)
    length = s_end - s_begin
    direction = np.abs(geometry.c1[first:end] / geometry.length[first:end, None])
    with np.errstate(divide="ignore"):
        v_max = float(np.min(limits.velocity / direction))
        a_max = float(np.min(limits.acceleration / direction))
    ramp = v_max**2 / (2.0 * a_max)
    if 2.0 * ramp < length:
        cruise = length - 2.0 * ramp
        grid = np.array([s_begin, s_begin + ramp, s_end - ramp, s_end])
        dt = np.array([v_max / a_max, cruise / v_max, v_max / a_max])
        return grid, dt, np.array([0.0, v_max, v_max]), np.array([a_max, 0.0, -a_max])
    peak = math.sqrt(a_max * length)
    grid = np.array([s_begin, s_begin + 0.5 * length, s_end])
    dt = np.array([peak / a_max, peak / a_max])
    return grid, dt, np.array([0.0, peak]), np.array([a_max, -a_max])


def _time_blended_section(
    geometry: BlendedPolyline, section: int, limits: KinematicLimits, settings: RetimingSettings
) -> tuple[np.ndarray, ...]:
    """TOPP-RA rest-to-rest parameterization of one section."""
    path = _SectionPath(geometry, section)
    grid = _section_gridpoints(geometry, section, settings)
    vel = np.column_stack((-limits.velocity, limits.velocity))
    acc = np.column_stack((-limits.acceleration, limits.acceleration))
    constraints = [
        toppra.constraint.JointVelocityConstraint(vel),
        toppra.constraint.JointAccelerationConstraint(acc),
    ]
    algo = toppra.algorithm.TOPPRA(constraints, path, gridpoints=grid, solver_wrapper="seidel")
    _, sd, _ = algo.compute_parameterization(0.0, 0.0)
    if sd is None or not np.all(np.isfinite(sd)):
        code = algo.problem_data.return_code
        raise RetimingError(f"TOPP-RA could not parameterize section {section}: {code}")
    sd = np.maximum(np.asarray(sd, dtype=float), 0.0)
    sd[0] = sd[-1] = 0.0
    dt, sd0, u = _stages_from_velocities(grid, sd)
    return grid, dt, sd0, u


def time_polyline(
    geometry: BlendedPolyline, limits: KinematicLimits, settings: RetimingSettings
) -> TimeLaw:
    """Rest-to-rest timing of every section, concatenated in time."""
    parts = {k: [] for k in ("t0", "dt", "s0", "s1", "sd0", "u", "first", "last")}
    clock = 0.0
    for section, (first, end) in enumerate(geometry.sections):
        if np.any(geometry.is_blend[first:end]):
            grid, dt, sd0, u = _time_blended_section(geometry, section, limits, settings)
        else:
            grid, dt, sd0, u = _time_line_section(geometry, section, limits)
        t0 = clock + np.concatenate(([0.0], np.cumsum(dt)[:-1]))
        clock = float(t0[-1] + dt[-1])
        for key, value in (("t0", t0), ("dt", dt), ("s0", grid[:-1]), ("s1", grid[1:])):
            parts[key].append(value)
        parts["sd0"].append(sd0)
        parts["u"].append(u)
        parts["first"].append(np.full(dt.shape, first))
        parts["last"].append(np.full(dt.shape, end - 1))
    cat = {k: np.concatenate(v) for k, v in parts.items()}
    return TimeLaw(
        t0=cat["t0"],
        dt=cat["dt"],
        s0=cat["s0"],
        s1=cat["s1"],
        sd0=cat["sd0"],
        u=cat["u"],
        first_piece=cat["first"].astype(int),
        last_piece=cat["last"].astype(int),
    )


# ---------------------------------------------------------------------------- sampling
@dataclass(frozen=True)
class _Sampled:
    """Samples of one geometry at one time scale, with their measured limit ratios."""

    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    piece: np.ndarray
    time_scale: float
    velocity_ratio: float
    acceleration_ratio: float


def limit_ratios(
    positions: np.ndarray,
    velocities: np.ndarray,
    accelerations: np.ndarray,
    dt: float,
    limits: KinematicLimits,
) -> tuple[float, float]:
    """Largest velocity and acceleration ratio to the limits, analytic and finite-difference.

    The finite differences assume the arm rests at the first sample before the start and
    at the last sample after the end, as a position-controlled executor holds it.
    """
    padded = np.concatenate((positions[:1], positions, positions[-1:]))
    fd_vel = np.diff(padded, axis=0) / dt
    fd_acc = np.diff(padded, n=2, axis=0) / dt**2
    v_ratio = max(
        np.max(np.abs(velocities) / limits.velocity), np.max(np.abs(fd_vel) / limits.velocity)
    )
    a_ratio = max(
        np.max(np.abs(accelerations) / limits.acceleration),
        np.max(np.abs(fd_acc) / limits.acceleration),
    )
    return float(v_ratio), float(a_ratio)


def _sample(
    geometry: BlendedPolyline,
    law: TimeLaw,
    scale: float,
    count: int,
    dt: float,
    limits: KinematicLimits,
    position_limits: tuple[np.ndarray, np.ndarray] | None,
) -> _Sampled:
    """Evaluate the law slowed by ``scale`` at ``count`` ticks and measure the samples."""
    t = np.arange(count) * (dt / scale)
    t[-1] = law.duration
    stage, s, sd, sdd = law.evaluate(t)
    piece = geometry.piece_at(s, law.first_piece[stage], law.last_piece[stage])
    q, dq, ddq = geometry.evaluate(s, piece)
    qd = dq * (sd / scale)[:, None]
    qdd = dq * (sdd / scale**2)[:, None] + ddq * ((sd / scale) ** 2)[:, None]
    q[0], q[-1] = geometry.waypoints[0], geometry.waypoints[-1]
    qd[0] = qd[-1] = 0.0
    if position_limits is not None:
        np.clip(q, position_limits[0], position_limits[1], out=q)
    v_ratio, a_ratio = limit_ratios(q, qd, qdd, dt, limits)
    return _Sampled(q, qd, qdd, piece, scale, v_ratio, a_ratio)


def sample_within_limits(
    geometry: BlendedPolyline,
    law: TimeLaw,
    dt: float,
    limits: KinematicLimits,
    position_limits: tuple[np.ndarray, np.ndarray] | None,
    settings: RetimingSettings,
) -> _Sampled:
    """Slow the law uniformly until every control sample is within the limits."""
    duration = law.duration
    scale = 1.0
    for _ in range(settings.max_scaling_passes):
        ticks = max(1, math.ceil(duration * scale / dt - 1e-9))
        scale = ticks * dt / duration
        sampled = _sample(geometry, law, scale, ticks + 1, dt, limits, position_limits)
        need = max(sampled.velocity_ratio, math.sqrt(sampled.acceleration_ratio))
        if need <= 1.0:
            return sampled
        scale *= need * (1.0 + 1e-9)
    raise RetimingError(
        f"samples still exceed the limits after {settings.max_scaling_passes} slow-down passes "
        f"(velocity ratio {sampled.velocity_ratio:.6f}, "
        f"acceleration ratio {sampled.acceleration_ratio:.6f})"
    )


# ---------------------------------------------------------------------------- driver
def _dedupe(waypoints: np.ndarray) -> np.ndarray:
    """Drop waypoints within DUPLICATE_TOLERANCE of the previous kept one; keep the last."""
    kept = [0]
    for i in range(1, waypoints.shape[0]):
        if np.linalg.norm(waypoints[i] - waypoints[kept[-1]]) > DUPLICATE_TOLERANCE:
            kept.append(i)
    out = waypoints[kept].copy()
    if len(kept) > 1:
        out[-1] = waypoints[-1]
    return out


def _invalid_samples(is_valid: Callable[[np.ndarray], bool], positions: np.ndarray) -> np.ndarray:
    """Indices of samples that ``is_valid`` rejects."""
    rejected = [k for k in range(positions.shape[0]) if not is_valid(positions[k].copy())]
    return np.asarray(rejected, dtype=int)


def retime_samples(
    waypoints: np.ndarray,
    limits: KinematicLimits,
    control_dt: float,
    max_deviation: float,
    *,
    is_valid: Callable[[np.ndarray], bool] | None = None,
    position_limits: tuple[np.ndarray, np.ndarray] | None = None,
    deviation_retries: int = 3,
    settings: RetimingSettings | None = None,
) -> RetimedSamples:
    """Retime validated waypoints (N, dof) into control-rate samples; see the module doc."""
    settings = settings or RetimingSettings()
    W = _dedupe(waypoints)
    if W.shape[0] == 1:
        zeros = np.zeros((1, W.shape[1]))
        if is_valid is not None and not is_valid(W[0].copy()):
            raise RetimingError("the path's only configuration fails is_valid")
        report = RetimingReport(
            strategy=STRATEGY_TRIVIAL,
            max_deviation=max_deviation,
            deviation=0.0,
            time_scale=1.0,
            velocity_ratio=0.0,
            acceleration_ratio=0.0,
            attempts=1,
            stops=0,
            blends=0,
        )
        return RetimedSamples(np.zeros(1), W[:1].copy(), zeros, zeros.copy(), report)

    budgets = np.full(W.shape[0], float(max_deviation))
    strategy = STRATEGY_BLENDED if max_deviation > 0 else STRATEGY_STOPS
    attempts = 0
    while True:
        attempts += 1
        geometry = build_blended_polyline(W, budgets, settings)
        law = time_polyline(geometry, limits, settings)
        sampled = sample_within_limits(geometry, law, control_dt, limits, position_limits, settings)
        bad = (
            np.zeros(0, dtype=int)
            if is_valid is None
            else _invalid_samples(is_valid, sampled.positions)
        )
        if bad.size == 0:
            break
        if strategy == STRATEGY_STOPS:
            k = int(bad[0])
            raise RetimingError(
                f"sample {k} at t={k * control_dt:.3f}s on the polyline itself fails is_valid; "
                "the input path is not valid"
            )
        corners = geometry.corner[sampled.piece[bad]]
        if np.any(corners < 0) or attempts > deviation_retries:
            logger.info(
                "retiming: %d samples fail is_valid after %d attempts; stopping at every waypoint",
                bad.size,
                attempts,
            )
            budgets[:] = 0.0
            strategy = STRATEGY_STOPS
            continue
        failing = np.unique(corners)
        budgets[failing] *= 0.5
        strategy = STRATEGY_TIGHTENED
        logger.info(
            "retiming: %d samples fail is_valid near corners %s; halving their deviation budget",
            bad.size,
            failing.tolist(),
        )

    deviation = float(np.max(distance_to_polyline(geometry, sampled.positions, sampled.piece)))
    bound = float(np.max(budgets))
    if deviation > bound + 1e-9:
        raise RetimingError(f"samples leave the polyline by {deviation:.3g} rad > {bound:.3g}")
    ticks = sampled.positions.shape[0]
    report = RetimingReport(
        strategy=strategy,
        max_deviation=float(max_deviation),
        deviation=deviation,
        time_scale=sampled.time_scale,
        velocity_ratio=sampled.velocity_ratio,
        acceleration_ratio=sampled.acceleration_ratio,
        attempts=attempts,
        stops=geometry.stops,
        blends=int(np.count_nonzero(geometry.is_blend)),
    )
    logger.debug("retiming: %s", report)
    return RetimedSamples(
        timestamps=np.arange(ticks) * control_dt,
        positions=sampled.positions,
        velocities=sampled.velocities,
        accelerations=sampled.accelerations,
        report=report,
    )

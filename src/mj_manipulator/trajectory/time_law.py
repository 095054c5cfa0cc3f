"""Rest-to-rest timing of a blended polyline: a piecewise-constant path acceleration.

Sections made only of (collinear) lines get the exact time-optimal trapezoid; sections with
blends are timed by TOPP-RA (constant path acceleration per grid stage). Grid points sit on
both sides of every line/blend junction, so no stage mixes the two curvatures at one grid
point. TOPP-RA enforces the limits at grid points only; :mod:`~mj_manipulator.trajectory.
limit_sampling` measures the control samples and slows the law until they all comply.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mj_manipulator.core.config import KinematicLimits
from mj_manipulator.core.deferred_import import import_deferring
from mj_manipulator.trajectory.blended_polyline import BlendedPolyline
from mj_manipulator.trajectory.retiming_settings import RetimingError, RetimingSettings

#: TOPP-RA's solver needs none of these; its package imports them for plotting and splines.
TOPPRA_DEFERRED = ("matplotlib", "matplotlib.pyplot", "scipy.interpolate", "scipy.sparse")
toppra = import_deferring("toppra", TOPPRA_DEFERRED)  # its __init__ imports every submodule
AbstractGeometricPath = toppra.interpolator.AbstractGeometricPath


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

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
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
    start, end = float(points[0]), float(geometry.section_end(section))
    inner = np.asarray(points[1:], dtype=float)
    inner = inner[(inner > start) & (inner < end)]
    # Pieces far shorter than a float's spacing at their arc length give repeated points;
    # TOPP-RA needs a strictly increasing grid.
    previous = np.maximum.accumulate(np.concatenate(([start], inner)))[:-1]
    return np.concatenate(([start], inner[inner > previous], [end]))


def _stages_from_velocities(
    grid: np.ndarray, sd: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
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
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """TOPP-RA rest-to-rest parameterization of one section."""
    path = _SectionPath(geometry, section)
    grid = _section_gridpoints(geometry, section, settings)
    vel = np.column_stack((-limits.velocity, limits.velocity))
    acc = np.column_stack((-limits.acceleration, limits.acceleration))
    constraints = [
        toppra.constraint.JointVelocityConstraint(vel),
        toppra.constraint.JointAccelerationConstraint(acc),
    ]
    try:
        algo = toppra.algorithm.TOPPRA(constraints, path, gridpoints=grid, solver_wrapper="seidel")
        sd = algo.compute_parameterization(0.0, 0.0)[1]
    except ValueError as exc:  # a degenerate section TOPP-RA cannot take
        raise RetimingError(f"TOPP-RA refused section {section}: {exc}") from exc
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

"""TOPP-RA retiming of joint-space polylines into limit-exact samples at the control rate.

Pipeline (``retime_samples``; the steps live in :mod:`~mj_manipulator.trajectory.
blended_polyline`, :mod:`~mj_manipulator.trajectory.time_law` and
:mod:`~mj_manipulator.trajectory.limit_sampling`):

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
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from mj_manipulator.core.config import KinematicLimits
from mj_manipulator.trajectory.blended_polyline import (
    BlendedPolyline,
    build_blended_polyline,
    distance_to_polyline,
)
from mj_manipulator.trajectory.limit_sampling import (
    MeasuredSamples,
    limit_ratios,
    sample_within_limits,
)
from mj_manipulator.trajectory.retiming_settings import RetimingError, RetimingSettings
from mj_manipulator.trajectory.time_law import TimeLaw, time_polyline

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

__all__ = [
    "DEFAULT_MAX_DEVIATION",
    "DUPLICATE_TOLERANCE",
    "STRATEGY_BLENDED",
    "STRATEGY_STOPS",
    "STRATEGY_TIGHTENED",
    "STRATEGY_TRIVIAL",
    "BlendedPolyline",
    "MeasuredSamples",
    "RetimedSamples",
    "RetimingError",
    "RetimingReport",
    "RetimingSettings",
    "TimeLaw",
    "build_blended_polyline",
    "distance_to_polyline",
    "limit_ratios",
    "retime_samples",
    "sample_within_limits",
    "time_polyline",
]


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

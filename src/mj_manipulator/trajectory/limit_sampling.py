"""Control-rate samples of a timed path, slowed uniformly until they meet the limits.

The timed path is evaluated every ``control_dt``. The samples are measured - analytic
velocity ``q' s_dot`` and acceleration ``q' s_ddot + q'' s_dot^2`` and the finite
differences of consecutive positions (with the arm held at rest before the start and after
the end) - and time is slowed uniformly until every ratio to the limits is at most 1. The
duration is rounded up to a whole number of control periods, which only slows the motion
further.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mj_manipulator.core.config import KinematicLimits
from mj_manipulator.trajectory.blended_polyline import BlendedPolyline
from mj_manipulator.trajectory.retiming_settings import RetimingError, RetimingSettings
from mj_manipulator.trajectory.time_law import TimeLaw


@dataclass(frozen=True)
class MeasuredSamples:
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
) -> MeasuredSamples:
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
    return MeasuredSamples(q, qd, qdd, piece, scale, v_ratio, a_ratio)


def sample_within_limits(
    geometry: BlendedPolyline,
    law: TimeLaw,
    dt: float,
    limits: KinematicLimits,
    position_limits: tuple[np.ndarray, np.ndarray] | None,
    settings: RetimingSettings,
) -> MeasuredSamples:
    """Slow the law uniformly until every control sample is within the limits."""
    duration = law.duration
    scale = 1.0
    for _ in range(settings.max_scaling_passes):
        periods = duration * scale / dt
        if not periods + 1 <= settings.max_samples:  # also catches inf
            raise ValueError(
                f"control_dt {dt:g} s would need {periods + 1:.3g} samples for this "
                f"{duration * scale:.4g} s trajectory, more than max_samples "
                f"({settings.max_samples}); use a longer control_dt"
            )
        ticks = max(1, math.ceil(periods - 1e-9))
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

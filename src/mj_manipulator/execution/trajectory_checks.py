"""What ``execute`` checks before a trajectory moves anything, and resampling to the loop rate.

A trajectory is played one sample per control period, so one made for another period (or
with uneven timestamps) is resampled onto the context's grid first: at ``control_dt=0.004``
it would otherwise play twice too fast. Then its samples must be finite, of the arm's dof,
inside the joint limits and, where the arm has velocity limits, within them (its own
velocities and the finite differences of its positions, which are what a position-controlled
executor sees). Whether it starts at the arm's measured position is checked when it starts
(see :func:`start_gap`), since the arm may still move until then.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from mj_manipulator.core.validation import real_array

#: Most samples a trajectory may have once resampled to the control period.
MAX_EXECUTED_SAMPLES = 500_000


@dataclass(frozen=True)
class JointBounds:
    """Position limits and (optionally) velocity limits of one arm or entity."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray | None = None


@dataclass(frozen=True)
class CheckedTrajectory:
    """Samples ready to play at the control period (velocities None when it had none)."""

    positions: np.ndarray
    velocities: np.ndarray | None
    resampled: bool = False


def _timestamps(traj: Any, count: int, what: str) -> np.ndarray:
    ts = real_array(traj.timestamps, f"{what} timestamps", ndim=1)
    if ts.shape[0] != count:
        raise ValueError(f"{what} has {count} positions but {ts.shape[0]} timestamps")
    if count > 1 and np.any(np.diff(ts) <= 0.0):
        raise ValueError(f"{what} timestamps must be strictly increasing")
    return ts - ts[0]


def _resample(
    traj: Any, ts: np.ndarray, q: np.ndarray, qd: np.ndarray | None, dt: float, what: str
) -> tuple[np.ndarray, np.ndarray | None]:
    """Positions and velocities on the grid 0, dt, 2 dt, ... (the last at the duration)."""
    duration = float(ts[-1])
    count = math.ceil(duration / dt - 1e-9) + 1
    if count > MAX_EXECUTED_SAMPLES:
        raise ValueError(
            f"{what} lasts {duration:.6g} s: {count} samples at control_dt {dt} s, "
            f"more than the {MAX_EXECUTED_SAMPLES} allowed"
        )
    times = np.minimum(np.arange(count) * dt, duration)
    sample: Any = getattr(traj, "sample", None)
    if callable(sample) and qd is not None:
        sampled: Any = sample(times)
        q_new, qd_new, _ = sampled
        return np.asarray(q_new, dtype=float), np.asarray(qd_new, dtype=float)
    q_new = np.column_stack([np.interp(times, ts, q[:, j]) for j in range(q.shape[1])])
    if qd is None:
        return q_new, None
    qd_new = np.column_stack([np.interp(times, ts, qd[:, j]) for j in range(q.shape[1])])
    return q_new, qd_new


def check_trajectory(
    traj: Any,
    dof: int,
    bounds: JointBounds,
    control_dt: float,
    *,
    limit_tolerance: float = 0.0,
    velocity_tolerance: float = 0.0,
    what: str = "item",
) -> CheckedTrajectory:
    """The samples of ``traj`` at ``control_dt``, or a TypeError/ValueError naming ``what``."""
    q = real_array(traj.positions, f"{what} positions", ndim=2)
    if q.shape[0] == 0 or q.shape[1] != dof:
        raise ValueError(f"{what} positions must have shape (N >= 1, {dof}), got {q.shape}")
    raw_qd = getattr(traj, "velocities", None)
    qd = None if raw_qd is None else real_array(raw_qd, f"{what} velocities", ndim=2)
    if qd is not None and qd.shape != q.shape:
        raise ValueError(f"{what} velocities must have shape {q.shape}, got {qd.shape}")
    ts = _timestamps(traj, q.shape[0], what)
    resampled = False
    steps = np.diff(ts)
    if steps.size and (np.ptp(steps) > 1e-9 or abs(float(steps[0]) - control_dt) > 1e-9):
        q, qd = _resample(traj, ts, q, qd, control_dt, what)
        resampled = True
    outside = np.argwhere(
        (q < bounds.lower - limit_tolerance) | (q > bounds.upper + limit_tolerance)
    )
    if outside.size:
        k, j = (int(i) for i in outside[0])
        raise ValueError(
            f"{what} sample {k} joint {j} = {q[k, j]:.6g} is outside the joint limits "
            f"[{bounds.lower[j]:.6g}, {bounds.upper[j]:.6g}]"
        )
    if bounds.velocity is not None:
        _check_velocity(q, qd, bounds.velocity, 1.0 + velocity_tolerance, control_dt, what)
    return CheckedTrajectory(q, qd, resampled)


def _check_velocity(
    q: np.ndarray, qd: np.ndarray | None, vmax: np.ndarray, scale: float, dt: float, what: str
) -> None:
    for label, v in (
        ("velocities", qd),
        ("position steps / control_dt", np.diff(q, axis=0) / dt if len(q) > 1 else None),
    ):
        if v is None:
            continue
        ratio = np.abs(v) / vmax
        k, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
        if ratio[k, j] > scale:
            raise ValueError(
                f"{what} {label} reach {abs(v[k, j]):.4g} at sample {k} joint {j}, "
                f"over the velocity limit {vmax[j]:.4g} ({ratio[k, j]:.2f}x)"
            )


def start_gap(first: np.ndarray, measured: np.ndarray) -> tuple[float, int]:
    """Largest |first - measured| over the joints, and the joint where it is."""
    gap = np.abs(np.asarray(first, dtype=float) - np.asarray(measured, dtype=float))
    j = int(np.argmax(gap))
    return float(gap[j]), j

"""Time-parameterized joint trajectories and TOPP-RA retiming of planner paths.

A ``Trajectory`` holds samples at the control rate: ``timestamps`` (K,), ``positions``,
``velocities`` and ``accelerations`` (K, dof). ``retime_path`` (or ``Trajectory.from_path``)
turns a collision-certified polyline of waypoints into such samples with these guarantees,
each verified on the returned samples:

* every sample's velocity and acceleration is within the ``KinematicLimits``, and so are the
  finite-difference velocity and acceleration of consecutive positions (the values a
  position-controlled executor sees, including the rest before the start and after the end);
* it starts and ends at rest exactly at the first and last waypoint;
* every sample lies within ``max_deviation`` (rad, Euclidean over the joint vector) of the
  polyline; ``max_deviation=0`` follows the polyline exactly, stopping at every corner;
* with ``position_limits``, samples stay inside the box whenever the waypoints do;
* with ``is_valid``, every sample passed it (corners are tightened, then the exact polyline
  is used; ``trajectory.report.strategy`` says which).

``velocities`` and ``accelerations`` are the analytic derivatives of the timed geometric path
at each sample (not finite differences); the finite differences of ``positions`` meet the
limits as well. ``Trajectory.sample`` interpolates between samples (see its docstring).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from mj_manipulator.core import validation as check
from mj_manipulator.core.config import KinematicLimits
from mj_manipulator.core.validation import real_array
from mj_manipulator.trajectory.retiming import (
    DEFAULT_MAX_DEVIATION,
    RetimingError,
    RetimingReport,
    RetimingSettings,
    retime_samples,
)

logger = logging.getLogger(__name__)

__all__ = [
    "DEFAULT_CONTROL_DT",
    "DEFAULT_MAX_DEVIATION",
    "RetimingError",
    "RetimingReport",
    "RetimingSettings",
    "Trajectory",
    "retime_path",
]

#: Default control period (s): 125 Hz.
DEFAULT_CONTROL_DT = 0.008

#: Longest control period (s) a trajectory can be sampled at.
MAX_CONTROL_DT = 1.0


def _finite_array(value, name: str, ndim: int) -> np.ndarray:
    """``value`` as a contiguous finite float array of ``ndim`` dimensions."""
    return np.ascontiguousarray(real_array(value, name, ndim=ndim))


@dataclass(eq=False)
class Trajectory:
    """Joint positions, velocities and accelerations sampled at increasing timestamps from 0."""

    timestamps: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    joint_names: list[str] | None = None
    entity: str | None = None
    report: RetimingReport | None = None

    def __post_init__(self) -> None:
        self.timestamps = _finite_array(self.timestamps, "timestamps", 1)
        count = self.timestamps.shape[0]
        if count == 0:
            raise ValueError("timestamps must hold at least one sample")
        if self.timestamps[0] != 0.0:
            raise ValueError(f"timestamps must start at 0.0, got {self.timestamps[0]}")
        if count > 1 and np.any(np.diff(self.timestamps) <= 0.0):
            raise ValueError("timestamps must be strictly increasing")
        self.positions = _finite_array(self.positions, "positions", 2)
        if self.positions.shape[0] != count or self.positions.shape[1] == 0:
            raise ValueError(
                f"positions must have shape ({count}, dof) with dof >= 1, "
                f"got {self.positions.shape}"
            )
        for name in ("velocities", "accelerations"):
            arr = _finite_array(getattr(self, name), name, 2)
            if arr.shape != self.positions.shape:
                raise ValueError(
                    f"{name} must have the shape of positions {self.positions.shape}, "
                    f"got {arr.shape}"
                )
            setattr(self, name, arr)
        if self.joint_names is not None:
            self.joint_names = list(self.joint_names)
            if len(self.joint_names) != self.dof:
                raise ValueError(
                    f"joint_names must have {self.dof} entries, got {len(self.joint_names)}"
                )

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_path(
        cls,
        path,
        limits: KinematicLimits,
        *,
        control_dt: float = DEFAULT_CONTROL_DT,
        max_deviation: float = DEFAULT_MAX_DEVIATION,
        is_valid: Callable[[np.ndarray], bool] | None = None,
        position_limits: tuple[Sequence[float], Sequence[float]] | None = None,
        entity: str | None = None,
        joint_names: Sequence[str] | None = None,
        deviation_retries: int = 3,
        settings: RetimingSettings | None = None,
    ) -> Trajectory:
        """Retime a polyline of waypoints (N, dof) under ``limits``; see ``retime_path``."""
        return retime_path(
            path,
            limits,
            control_dt=control_dt,
            max_deviation=max_deviation,
            is_valid=is_valid,
            position_limits=position_limits,
            entity=entity,
            joint_names=joint_names,
            deviation_retries=deviation_retries,
            settings=settings,
        )

    # ------------------------------------------------------------------ properties
    @property
    def dof(self) -> int:
        """Number of joints."""
        return int(self.positions.shape[1])

    @property
    def duration(self) -> float:
        """Time of the last sample (s); 0 for a single-sample trajectory."""
        return float(self.timestamps[-1])

    @property
    def control_dt(self) -> float | None:
        """The sample spacing if it is uniform (to 1e-9 s), else None."""
        if len(self) < 2:
            return None
        steps = np.diff(self.timestamps)
        return float(steps[0]) if np.ptp(steps) <= 1e-9 else None

    @property
    def start(self) -> np.ndarray:
        """First position."""
        return self.positions[0]

    @property
    def end(self) -> np.ndarray:
        """Last position."""
        return self.positions[-1]

    def __len__(self) -> int:
        return int(self.timestamps.shape[0])

    def __repr__(self) -> str:
        who = f"{self.entity!r}, " if self.entity else ""
        return (
            f"Trajectory({who}{len(self)} samples, dof={self.dof}, duration={self.duration:.3f}s)"
        )

    # ------------------------------------------------------------------ evaluation
    def sample(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration at time(s) ``t``, clamped to [0, duration].

        At a timestamp it returns that sample exactly. Between two samples, position and
        velocity come from the cubic Hermite polynomial through both samples' positions and
        velocities (velocity is its exact derivative) and acceleration is interpolated
        linearly, so it never leaves the range of the two samples. The limit guarantees hold
        at the samples; between them the interpolated velocity can exceed a limit by a
        fraction of a percent (about 0.25 % measured on random Franka-like paths).
        A scalar ``t`` gives (dof,) arrays, an array of times gives (len(t), dof) arrays.
        """
        times = real_array(t, "t", finite=False)  # complex times are refused, not cast
        if not np.all(np.isfinite(times)):
            raise ValueError("t must be finite")
        flat = np.clip(np.atleast_1d(times).ravel(), 0.0, self.duration)
        if len(self) == 1:
            count = flat.shape[0]
            out = (
                np.repeat(self.positions[:1], count, axis=0),
                np.repeat(self.velocities[:1], count, axis=0),
                np.repeat(self.accelerations[:1], count, axis=0),
            )
        else:
            out = self._interpolate(flat)
        if times.ndim == 0:
            return out[0][0], out[1][0], out[2][0]
        return out

    def _interpolate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cubic Hermite q/qd and linear qdd between the samples around times ``t``."""
        ts = self.timestamps
        i = np.clip(np.searchsorted(ts, t, side="right") - 1, 0, len(ts) - 2)
        h = (ts[i + 1] - ts[i])[:, None]
        r = (t - ts[i])[:, None] / h
        p0, p1 = self.positions[i], self.positions[i + 1]
        m0, m1 = self.velocities[i] * h, self.velocities[i + 1] * h
        # q(r) = p0 + m0 r + c2 r^2 + c3 r^3 with q(1) = p1 and q'(1) = m1.
        c2 = 3.0 * (p1 - p0) - 2.0 * m0 - m1
        c3 = -2.0 * (p1 - p0) + m0 + m1
        q = p0 + r * (m0 + r * (c2 + r * c3))
        qd = (m0 + r * (2.0 * c2 + 3.0 * r * c3)) / h
        qdd = (1.0 - r) * self.accelerations[i] + r * self.accelerations[i + 1]
        for k in (i, i + 1):  # reproduce samples bit-for-bit at their timestamps
            exact = t == ts[k]
            q[exact] = self.positions[k[exact]]
            qd[exact] = self.velocities[k[exact]]
            qdd[exact] = self.accelerations[k[exact]]
        return q, qd, qdd

    # ------------------------------------------------------------------ combination
    def reversed(self) -> Trajectory:
        """The same motion played backwards (velocities change sign, accelerations do not)."""
        return replace(
            self,
            timestamps=self.duration - self.timestamps[::-1],
            positions=self.positions[::-1].copy(),
            velocities=-self.velocities[::-1],
            accelerations=self.accelerations[::-1].copy(),
        )

    def concatenate(self, other: Trajectory, *, atol: float = 1e-9) -> Trajectory:
        """This trajectory followed by ``other``, which must start where this one ends."""
        if not isinstance(other, Trajectory):
            raise TypeError(f"other must be a Trajectory, got {type(other).__name__}")
        if other.dof != self.dof:
            raise ValueError(f"other has dof {other.dof}, expected {self.dof}")
        for name in ("joint_names", "entity"):
            mine, theirs = getattr(self, name), getattr(other, name)
            if mine is not None and theirs is not None and mine != theirs:
                raise ValueError(f"other has {name} {theirs!r}, expected {mine!r}")
        if not np.allclose(other.positions[0], self.positions[-1], rtol=0.0, atol=atol):
            raise ValueError("other must start at this trajectory's last position")
        if not np.allclose(other.velocities[0], self.velocities[-1], rtol=0.0, atol=atol):
            raise ValueError("other must start with this trajectory's last velocity")
        offset = self.duration
        return Trajectory(
            timestamps=np.concatenate((self.timestamps, offset + other.timestamps[1:])),
            positions=np.concatenate((self.positions, other.positions[1:])),
            velocities=np.concatenate((self.velocities, other.velocities[1:])),
            accelerations=np.concatenate((self.accelerations, other.accelerations[1:])),
            joint_names=self.joint_names if self.joint_names is not None else other.joint_names,
            entity=self.entity if self.entity is not None else other.entity,
        )


def _validate_position_limits(limits, dof: int, waypoints: np.ndarray):
    """Return (lower, upper) arrays, checking shapes, order and that waypoints are inside."""
    if len(limits) != 2:
        raise ValueError("position_limits must be a (lower, upper) pair")
    lower = _finite_array(limits[0], "position_limits lower", 1)
    upper = _finite_array(limits[1], "position_limits upper", 1)
    if lower.shape != (dof,) or upper.shape != (dof,):
        raise ValueError(
            f"position_limits must be two arrays of length {dof}, got {lower.shape}, {upper.shape}"
        )
    if np.any(lower > upper):
        raise ValueError("position_limits lower must be <= upper")
    outside = np.argwhere((waypoints < lower) | (waypoints > upper))
    if outside.size:
        i, j = outside[0]
        raise ValueError(
            f"path waypoint {i} joint {j} = {waypoints[i, j]:.6g} is outside position_limits "
            f"[{lower[j]:.6g}, {upper[j]:.6g}]"
        )
    return lower, upper


def retime_path(
    path,
    limits: KinematicLimits,
    *,
    control_dt: float = DEFAULT_CONTROL_DT,
    max_deviation: float = DEFAULT_MAX_DEVIATION,
    is_valid: Callable[[np.ndarray], bool] | None = None,
    position_limits: tuple[Sequence[float], Sequence[float]] | None = None,
    entity: str | None = None,
    joint_names: Sequence[str] | None = None,
    deviation_retries: int = 3,
    settings: RetimingSettings | None = None,
) -> Trajectory:
    """Time-parameterize a polyline of waypoints (N, dof) with TOPP-RA at ``control_dt``.

    Raises ValueError/TypeError for bad input and ``RetimingError`` when no trajectory
    meeting the guarantees of this module could be produced.
    """
    if not isinstance(limits, KinematicLimits):
        raise TypeError(f"limits must be a KinematicLimits, got {type(limits).__name__}")
    waypoints = _finite_array(path, "path", 2)
    if waypoints.shape[0] < 1 or waypoints.shape[1] != limits.dof:
        raise ValueError(
            f"path must have shape (N >= 1, {limits.dof}) to match limits, got {waypoints.shape}"
        )
    control_dt = check.positive(control_dt, "control_dt")
    if control_dt > MAX_CONTROL_DT:
        raise ValueError(f"control_dt must be <= {MAX_CONTROL_DT} s, got {control_dt}")
    max_deviation = check.non_negative(max_deviation, "max_deviation")
    deviation_retries = check.integer(deviation_retries, "deviation_retries", minimum=0)
    if settings is not None and not isinstance(settings, RetimingSettings):
        raise TypeError(f"settings must be a RetimingSettings, got {type(settings).__name__}")
    if is_valid is not None and not callable(is_valid):
        raise TypeError("is_valid must be callable q -> bool")
    if joint_names is not None and len(joint_names) != limits.dof:
        raise ValueError(f"joint_names must have {limits.dof} entries, got {len(joint_names)}")
    box = None
    if position_limits is not None:
        box = _validate_position_limits(position_limits, limits.dof, waypoints)

    samples = retime_samples(
        waypoints,
        limits,
        float(control_dt),
        float(max_deviation),
        is_valid=is_valid,
        position_limits=box,
        deviation_retries=int(deviation_retries),
        settings=settings,
    )
    report = samples.report
    logger.info(
        "retimed %d waypoints -> %d samples, %.3fs (%s, deviation %.4f rad, slow-down %.4f)",
        waypoints.shape[0],
        samples.timestamps.shape[0],
        samples.timestamps[-1],
        report.strategy,
        report.deviation,
        report.time_scale,
    )
    return Trajectory(
        timestamps=samples.timestamps,
        positions=samples.positions,
        velocities=samples.velocities,
        accelerations=samples.accelerations,
        joint_names=None if joint_names is None else list(joint_names),
        entity=entity,
        report=report,
    )

"""Shaping of teleop motion: twist rate limits, drift correction and Cartesian speed caps."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from mj_manipulator.control.teleop.config import TeleopConfig
from mj_manipulator.core.transforms import rotation_from_vector, rotation_log

if TYPE_CHECKING:  # pragma: no cover
    from mj_manipulator.model.arm import Arm

#: Gain (1/s) and re-anchoring bounds (m, rad) of the twist drift correction.
_REF_GAIN = 5.0
_REF_MAX_POS = 0.005
_REF_MAX_ROT = 0.05


class TwistShaper:
    """Rate limiter of the commanded world twist: its linear and angular parts move toward
    the request with bounded acceleration whose magnitude fades in and out at the jerk
    limit, so starts, stops and direction changes are smooth for a servoed arm."""

    def __init__(self, config: TeleopConfig) -> None:
        self._accel = (config.linear_accel, config.angular_accel)
        self._jerk = (config.linear_jerk, config.angular_jerk)
        self.command = np.zeros(6)
        self._acc = [0.0, 0.0]

    def reset(self) -> None:
        """Standstill."""
        self.command = np.zeros(6)
        self._acc = [0.0, 0.0]

    def advance(self, target: np.ndarray, dt: float) -> np.ndarray:
        """The next commanded twist on the way to ``target``."""
        out = self.command.copy()
        for i, part in enumerate((slice(0, 3), slice(3, 6))):
            gap_vec = target[part] - out[part]
            gap = float(np.linalg.norm(gap_vec))
            if gap == 0.0:
                self._acc[i] = 0.0
                continue
            jerk = self._jerk[i]
            acc = min(self._acc[i] + jerk * dt, self._accel[i], math.sqrt(2.0 * jerk * gap))
            step = min(gap, acc * dt)
            out[part] += gap_vec * (step / gap)
            self._acc[i] = step / dt
        self.command = out
        return out.copy()


class DriftReference:
    """The integral of the commanded world twists, which the command is pulled back onto.

    The QP's damping and linearisation make a constant twist drift off its line by a few
    tenths of a percent; a small proportional pull toward this reference pose removes
    that. A reference the arm cannot follow (limits, collisions) is re-anchored.
    """

    def __init__(self) -> None:
        self.pose: np.ndarray | None = None

    def clear(self) -> None:
        """Forget the reference; the next correction anchors a new one."""
        self.pose = None

    def correction(self, T_cmd: np.ndarray) -> np.ndarray:
        """Twist pulling the commanded pose ``T_cmd`` back onto the reference."""
        if self.pose is None:
            self.pose = T_cmd.copy()
            return np.zeros(6)
        err_p = self.pose[:3, 3] - T_cmd[:3, 3]
        err_r = rotation_log(self.pose[:3, :3] @ T_cmd[:3, :3].T)
        if np.linalg.norm(err_p) > _REF_MAX_POS or np.linalg.norm(err_r) > _REF_MAX_ROT:
            self.pose = T_cmd.copy()
            return np.zeros(6)
        return _REF_GAIN * np.concatenate((err_p, err_r))

    def advance(self, twist: np.ndarray, dt: float) -> None:
        """Move the reference pose by the commanded world twist over ``dt``."""
        ref = self.pose
        if ref is None:  # correction() anchors the reference before every advance
            return
        ref[:3, 3] += twist[:3] * dt
        ref[:3, :3] = rotation_from_vector(twist[3:] * dt) @ ref[:3, :3]


def cap_cartesian_speed(
    arm: Arm, q: np.ndarray, qd: np.ndarray, dt: float, lin_cap: float, ang_cap: float
) -> tuple[np.ndarray, float, float, float]:
    """Scale ``qd`` so the EE's finite displacement from ``q`` over ``dt`` respects the caps.

    Returns the scaled ``qd``, the factor applied and the resulting linear and angular
    EE speeds.
    """
    T0 = arm.forward_kinematics(q)
    scale = 1.0
    for _ in range(3):
        T1 = arm.forward_kinematics(q + qd * (scale * dt))
        v = float(np.linalg.norm(T1[:3, 3] - T0[:3, 3])) / dt
        w = float(np.linalg.norm(rotation_log(T1[:3, :3] @ T0[:3, :3].T))) / dt
        ratio = 1.0
        if v > lin_cap:
            ratio = min(ratio, lin_cap / v)
        if w > ang_cap:
            ratio = min(ratio, ang_cap / w)
        if ratio >= 1.0:
            return qd * scale, scale, v, w
        scale *= ratio * (1.0 - 1e-6)
        v, w = v * ratio, w * ratio
    return qd * scale, scale, min(v, lin_cap), min(w, ang_cap)

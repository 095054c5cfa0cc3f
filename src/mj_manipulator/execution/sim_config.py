"""Tunable parameters of the simulation loop (``SimContextConfig``)."""

from __future__ import annotations

from dataclasses import dataclass

from mj_manipulator.core import validation as check

#: Longest control period a context accepts (s).
MAX_CONTROL_DT = 1.0


@dataclass
class SimContextConfig:
    """Tunable parameters of the simulation loop."""

    control_dt: float = 0.008
    realtime: bool = False
    velocity_feedforward: bool = True
    #: Extra velocity lead of the physics servo targets (s). ``control_dt / 2`` aims each held
    #: command at the middle of its period and halves the tracking RMS (0.10 -> 0.04 deg on
    #: the Franka), but makes a ramped Cartesian speed overshoot by ~5 % instead of ~3 %.
    servo_lookahead: float = 0.0
    #: How far (rad or m) a joint target may lie outside the joint limits; covers an arm
    #: resting on a limit, which physics lets go a hair past it.
    joint_limit_tolerance: float = 1e-3
    #: A trajectory must start within this distance (rad or m, every joint) of the measured
    #: position; farther, ``execute`` fails instead of jumping to the first sample.
    start_tolerance: float = 0.05
    #: Relative margin a trajectory's velocities (its own and the finite differences of its
    #: positions) may exceed the arm's velocity limits by.
    velocity_tolerance: float = 0.02

    def __post_init__(self) -> None:
        self.control_dt = check.positive(self.control_dt, "control_dt")
        if self.control_dt > MAX_CONTROL_DT:
            raise ValueError(f"control_dt must be <= {MAX_CONTROL_DT} s, got {self.control_dt}")
        if not isinstance(self.realtime, bool):
            raise TypeError(f"realtime must be a bool, got {type(self.realtime).__name__}")
        self.servo_lookahead = check.non_negative(self.servo_lookahead, "servo_lookahead")
        for name in ("joint_limit_tolerance", "start_tolerance", "velocity_tolerance"):
            setattr(self, name, check.non_negative(getattr(self, name), name))

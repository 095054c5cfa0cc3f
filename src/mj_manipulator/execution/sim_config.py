"""Tunable parameters of the simulation loop (``SimContextConfig``)."""

from __future__ import annotations

from dataclasses import dataclass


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

    def __post_init__(self) -> None:
        if not self.control_dt > 0:
            raise ValueError(f"control_dt must be > 0, got {self.control_dt}")

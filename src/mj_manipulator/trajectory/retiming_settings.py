"""Tuning knobs and the error type of the TOPP-RA retimer."""

from __future__ import annotations

import math
from dataclasses import dataclass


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
    #: Most control samples one trajectory may have (500 000 at 8 ms is 67 minutes); more
    #: (a tiny ``control_dt``) is refused before anything is allocated.
    max_samples: int = 500_000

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
        if self.max_samples < 2:
            raise ValueError(f"max_samples must be >= 2, got {self.max_samples}")

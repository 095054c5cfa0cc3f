"""Wall-time cost of loop ticks: a bounded sample and its percentiles."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class TickStats:
    """The most recent tick durations in seconds (the older half is dropped when full)."""

    durations: list[float] = field(default_factory=list)
    max_samples: int = 20000

    def add(self, seconds: float) -> None:
        """Record one tick's duration."""
        if len(self.durations) >= self.max_samples:
            del self.durations[: self.max_samples // 2]
        self.durations.append(seconds)

    def percentiles(self) -> dict[str, float]:
        """Median and p95 of the recorded durations (zeros when there are none)."""
        if not self.durations:
            return {"p50": 0.0, "p95": 0.0}
        arr = np.asarray(self.durations)
        return {"p50": float(np.median(arr)), "p95": float(np.percentile(arr, 95))}

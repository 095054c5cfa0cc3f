"""Per-feature statistics (mean, std, min, max, count) combined episode by episode."""

from __future__ import annotations

from typing import Any

import numpy as np


class RunningStats:
    """Mean/std/min/max/count per component of one feature, NaNs ignored, merged in chunks."""

    def __init__(self) -> None:
        self.count: np.ndarray | None = None
        self.mean: np.ndarray | None = None
        self.m2: np.ndarray | None = None
        self.min: np.ndarray | None = None
        self.max: np.ndarray | None = None

    def add(self, values: np.ndarray) -> None:
        """Merge the rows of ``values`` (N, k) (Chan et al.'s parallel update)."""
        x = np.asarray(values, dtype=float)
        x = x.reshape(len(x), -1)
        finite = ~np.isnan(x)
        n_b = finite.sum(axis=0).astype(float)
        with np.errstate(invalid="ignore", divide="ignore"):
            sums = np.where(finite, x, 0.0).sum(axis=0)
            mean_b = np.where(n_b > 0, sums / np.maximum(n_b, 1), 0.0)
            m2_b = np.where(finite, (x - mean_b) ** 2, 0.0).sum(axis=0)
        lo = np.where(finite, x, np.inf).min(axis=0, initial=np.inf)
        hi = np.where(finite, x, -np.inf).max(axis=0, initial=-np.inf)
        if self.count is None:
            self.count, self.mean, self.m2, self.min, self.max = n_b, mean_b, m2_b, lo, hi
            return
        assert self.mean is not None and self.m2 is not None
        assert self.min is not None and self.max is not None
        n_a = self.count
        n = n_a + n_b
        delta = mean_b - self.mean
        with np.errstate(invalid="ignore", divide="ignore"):
            self.mean = np.where(n > 0, self.mean + delta * n_b / np.maximum(n, 1), 0.0)
            self.m2 = self.m2 + m2_b + np.where(n > 0, delta**2 * n_a * n_b / np.maximum(n, 1), 0.0)
        self.count = n
        self.min = np.minimum(self.min, lo)
        self.max = np.maximum(self.max, hi)

    def result(self) -> dict[str, list[Any]]:
        """JSON-ready ``{"mean", "std", "min", "max", "count"}`` (None where nothing counted)."""
        if self.count is None:
            return {"mean": [], "std": [], "min": [], "max": [], "count": [0]}
        assert self.mean is not None and self.m2 is not None
        seen = self.count > 0
        std = np.sqrt(np.where(seen, self.m2 / np.maximum(self.count, 1), 0.0))

        def clean(a: np.ndarray) -> list[Any]:
            return [float(v) if s else None for v, s in zip(a, seen, strict=True)]

        return {
            "mean": clean(self.mean),
            "std": clean(std),
            "min": clean(np.asarray(self.min)),
            "max": clean(np.asarray(self.max)),
            "count": [int(self.count.max()) if len(self.count) else 0],
        }


def episode_stats(values: np.ndarray) -> dict[str, list[Any]]:
    """Statistics of one array (N, k)."""
    stats = RunningStats()
    stats.add(values)
    return stats.result()

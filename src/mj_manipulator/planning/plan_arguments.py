"""Coercion and checks of CBiRRT ``plan`` arguments: configurations, TSR lists, timeout."""

from __future__ import annotations

from typing import Any

import numpy as np


def as_configurations(value: Any, dof: int, name: str) -> np.ndarray:
    """(k, dof) float array from one configuration or a list of them."""
    if isinstance(value, (str, bytes)):
        raise TypeError(f"{name} must be a joint configuration or a list of them")
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be numeric joint configuration(s): {exc}") from None
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != dof or arr.shape[0] == 0:
        raise ValueError(f"{name} must have shape ({dof},) or (k, {dof}), got {np.shape(value)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return arr


def check_tsrs(value: Any, name: str) -> list[Any] | None:
    """None, or a non-empty list of TSRs (one TSR is wrapped in a list)."""
    if value is None:
        return None
    tsrs = [value] if hasattr(value, "sample") else list(value)
    if not tsrs:
        raise ValueError(f"{name} must contain at least one TSR")
    for i, t in enumerate(tsrs):
        if not (hasattr(t, "sample") and hasattr(t, "distance")):
            raise TypeError(f"{name}[{i}] must be a TSR (with sample() and distance())")
    return tsrs


def check_timeout(timeout: Any) -> float:
    """A positive timeout in seconds (bools refused)."""
    if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) or not timeout > 0:
        raise ValueError(f"timeout must be a positive number of seconds, got {timeout!r}")
    return float(timeout)

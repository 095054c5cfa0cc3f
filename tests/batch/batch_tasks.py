"""Task functions for the backend tests (importable by spawned workers and Ray actors)."""

from __future__ import annotations

import ctypes
import os
import time


def square(x: int) -> int:
    """x * x."""
    return x * x


def misbehave(item: tuple[str, int]) -> int:
    """Return the value, or crash / hang / raise as the item says."""
    kind, value = item
    if kind == "exit":
        os._exit(3)
    if kind == "segfault":
        ctypes.string_at(0)
    if kind == "memory":
        raise MemoryError("out of memory (simulated)")
    if kind == "hang":
        time.sleep(600)
    return value

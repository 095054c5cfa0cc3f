"""Progress lines of a headless run: one line per place as the robot finishes it."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO

from mj_manipulator.skills.primitive_types import PrimitiveResult

__all__ = ["PlacementPrinter"]


class PlacementPrinter:
    """A result listener that prints ``placed can_2 in yellow_tote_0 (3/5, 1.2 s)`` lines.

    ``total`` is the number of objects the run could place (the count after the slash);
    the time is the wall time since the printer was made (``clock`` seconds). Failed places
    print a ``could not place`` line with the reason; other primitives print nothing.
    """

    def __init__(
        self,
        total: int,
        out: TextIO | None = None,
        *,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        if isinstance(total, bool) or not isinstance(total, int) or total < 0:
            raise ValueError(f"total must be a non-negative int, got {total!r}")
        self.total = total
        self.placed = 0
        self._out = out
        self._clock = clock
        self._start = clock()

    def __call__(self, result: PrimitiveResult) -> None:
        """Print one line for a finished place (ignore every other primitive)."""
        if result.primitive != "place":
            return
        out = sys.stdout if self._out is None else self._out
        if result.success:
            self.placed += 1
            line = (
                f"placed {result.object_name} in {result.destination} "
                f"({self.placed}/{self.total}, {self._clock() - self._start:.1f} s)"
            )
        else:
            where = f" in {result.destination}" if result.destination else ""
            line = f"could not place {result.object_name}{where}: {result.reason}"
        print(line, file=out, flush=True)

"""A progress bar for a batch: runs done, success so far, ETA (tqdm, on stderr)."""

from __future__ import annotations

import sys
from typing import Any, TextIO

from mj_manipulator.batch.spec import RunOutcome


class BatchProgress:
    """``runs 37/200 [01:10<05:08] ok=35 fail=2``; silent with ``enabled=False``."""

    def __init__(self, total: int, *, enabled: bool = True, stream: TextIO | None = None) -> None:
        self.done = 0
        self.succeeded = 0
        self._bar: Any = None
        if enabled:
            from tqdm import tqdm

            self._bar = tqdm(
                total=total,
                unit="run",
                desc="runs",
                file=stream or sys.stderr,
                mininterval=0.5,
                dynamic_ncols=True,
            )

    def update(self, outcome: RunOutcome) -> None:
        """Count one finished run."""
        self.done += 1
        self.succeeded += bool(outcome.success)
        if self._bar is not None:
            self._bar.set_postfix(ok=self.succeeded, fail=self.done - self.succeeded, refresh=False)
            self._bar.update(1)

    def close(self) -> None:
        """Finish the bar."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None

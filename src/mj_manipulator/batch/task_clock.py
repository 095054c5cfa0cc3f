"""When a task's time-limited part began, as the process pool's parent-side timeout sees it.

The process pool gives each task a marker file (its worker's pid and a start time) and
kills a worker whose task runs ``timeout + grace`` past that time. A task that first
builds something slow (a robot, a planning world) calls :func:`restart` when the part its
timeout covers begins, so the build does not count. Outside a pool worker it does nothing.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

_marker: Path | None = None


def bind(marker: Path | None) -> None:
    """Make ``marker`` this process's current task marker and stamp it now (None: unbind)."""
    global _marker
    _marker = marker
    restart()


def restart() -> None:
    """Stamp the current task's marker with this moment (no-op without one)."""
    if _marker is not None:
        _marker.write_text(f"{os.getpid()} {time.time()}")

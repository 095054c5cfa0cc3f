"""Recording buttons: record a teleop session and save it with ``save_recording``.

Start collects one :class:`~mj_manipulator.control.teleop.TeleopFrame` per teleop step of
the selected arm; Stop writes them to ``teleop_<arm>_<YYYYmmdd-HHMMSS>.npz`` in the record
folder (``--record-dir``, default the current directory) and shows the file name.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mj_manipulator.apps.web.teleop_driver import TeleopDriver

logger = logging.getLogger(__name__)


def recording_path(folder: str | Path, arm_name: str, when: float | None = None) -> Path:
    """A new recording file name in ``folder`` (``-2``, ``-3``... if the name is taken)."""
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(when))
    base = Path(folder) / f"teleop_{arm_name}_{stamp}"
    path, n = base.with_suffix(".npz"), 2
    while path.exists():
        path = base.with_name(f"{base.name}-{n}").with_suffix(".npz")
        n += 1
    return path


class RecordingPanel:
    """Start/stop buttons and the name of the last file written."""

    def __init__(self, gui: Any, driver_of: Callable[[], TeleopDriver], folder: str | Path):
        self.gui = gui
        self._driver_of = driver_of
        self.folder = Path(folder)
        self.saved: list[Path] = []
        with gui.add_folder("Recording"):
            self.start_button = gui.add_button("Start recording", icon="player-record")
            self.stop_button = gui.add_button("Stop recording", icon="player-stop", disabled=True)
            self.status = gui.add_markdown(f"files go to `{self.folder}`")
        self.start_button.on_click(lambda _e: self.start())
        self.stop_button.on_click(lambda _e: self.stop())
        self._recording: TeleopDriver | None = None

    def start(self) -> None:
        """Start recording the selected arm's teleop steps."""
        driver = self._driver_of()
        driver.start_recording()
        self._recording = driver
        self.start_button.disabled = True
        self.stop_button.disabled = False
        self.status.content = f"recording teleop of `{driver.arm.name}`..."

    def stop(self) -> Path | None:
        """Stop recording and save the file; returns its path (None when not recording)."""
        driver = self._recording
        if driver is None:
            return None
        self._recording = None
        self.folder.mkdir(parents=True, exist_ok=True)
        try:
            path, frames = driver.stop_recording(recording_path(self.folder, driver.arm.name))
        except Exception as exc:
            logger.exception("saving the teleop recording failed")
            self.status.content = f"saving failed: {type(exc).__name__}: {exc}"
            path = None
        else:
            self.saved.append(path)
            self.status.content = f"saved `{path.name}` ({frames} frames)"
        self.start_button.disabled = False
        self.stop_button.disabled = True
        return path

"""The optional MuJoCo passive viewer: opened when a display exists, else the loop runs headless."""

from __future__ import annotations

import logging
import os
import sys
from typing import Any

import mujoco

logger = logging.getLogger(__name__)


def open_passive_viewer(model: mujoco.MjModel, data: mujoco.MjData) -> Any | None:
    """A passive viewer on ``model``/``data``, or None (with a warning) when it cannot open."""
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        # GLFW aborts the whole process without a display; stay headless instead.
        logger.warning("viewer='mujoco' needs a display (DISPLAY is unset); running headless")
        return None
    try:
        import mujoco.viewer

        return mujoco.viewer.launch_passive(model, data)
    except Exception as exc:
        logger.warning("could not open the MuJoCo viewer (%s); continuing headless", exc)
        return None


def close_viewer(viewer: Any) -> None:
    """Close a viewer from :func:`open_passive_viewer`; failures are logged, not raised."""
    try:
        viewer.close()
    except Exception:  # pragma: no cover - viewer teardown is best effort
        logger.debug("viewer close failed", exc_info=True)

"""Whether camera frames can be rendered here (offscreen MuJoCo rendering needs EGL/OSMesa/GLFW)."""

from __future__ import annotations

import functools
import logging
import subprocess
import sys

logger = logging.getLogger(__name__)

_PROBE = """
import mujoco
m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size="0.1"/></worldbody></mujoco>')
r = mujoco.Renderer(m, 16, 16)
r.update_scene(mujoco.MjData(m))
r.render()
print("ok")
"""


@functools.cache
def rendering_available(timeout: float = 60.0) -> bool:
    """True when a MuJoCo offscreen renderer works in this environment (probed once).

    The probe runs in a child process, so a GL stack that crashes instead of raising
    cannot take this one down.
    """
    try:
        proc = subprocess.run(
            [sys.executable, "-c", _PROBE],
            capture_output=True,
            text=True,
            timeout=timeout,
            check=False,
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        logger.info("offscreen rendering probe failed: %s", exc)
        return False
    ok = proc.returncode == 0 and proc.stdout.strip().endswith("ok")
    if not ok:
        logger.info("offscreen rendering is not available (probe exit %d)", proc.returncode)
    return ok

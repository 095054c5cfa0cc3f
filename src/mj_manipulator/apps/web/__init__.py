"""The browser UI on viser: live scene, teleop gizmo and jog, E-stop, status, tasks, recording.

``python -m mj_manipulator --viewer web`` starts it for the console or a ``--run``; from
code, attach it to any running SimContext::

    from mj_manipulator.apps.web import WebViewer

    with robot.session(physics=False) as ctx:
        ctx.start_background()
        with WebViewer(ctx, robot=robot, tasks=scenario.bind(robot)) as viewer:
            print(viewer.url)

Modules, one job each: :mod:`.geometry` (geom meshes and colours), :mod:`.pose_buffer`
(the loop-side tick hook), :mod:`.scene` (scene mirroring), :mod:`.trace` (viewer-side
kinematics and the trajectory trace), :mod:`.teleop_driver` and :mod:`.teleop_panel`
(teleop), :mod:`.status` (E-stop and status), :mod:`.tasks` (task buttons),
:mod:`.recording` (teleop recordings), :mod:`.config` and :mod:`.server` (the wiring),
:mod:`.headless` (a headless Chromium for tests, benchmarks and screenshots).
See ``docs/web-ui.md``.
"""

from mj_manipulator.apps.web.config import WebViewerConfig, config_from_args
from mj_manipulator.apps.web.scene import SceneMirror
from mj_manipulator.apps.web.server import ViewerStats, WebViewer, start_web_viewer

__all__ = [
    "SceneMirror",
    "ViewerStats",
    "WebViewer",
    "WebViewerConfig",
    "config_from_args",
    "start_web_viewer",
]

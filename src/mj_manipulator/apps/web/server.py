"""Server wiring: :class:`WebViewer` attaches a viser server to a running SimContext.

The viewer never touches ``MjData`` off the loop thread. It adds one tick hook (a
:class:`~.pose_buffer.PoseBuffer` copy, at most ``copy_rate_hz`` per second of wall time) and
one trajectory listener to the context; its own thread then pushes the bodies that moved,
the trajectory trace and the status text to viser at ``scene_rate_hz``, each frame inside
one ``server.atomic()`` block so the browser applies it at once. Nothing is pushed while no
browser is connected (a browser that connects gets every pose). Browser callbacks hand work
to the teleop driver's thread-safe inputs, to a task worker thread, or to ``ctx.estop()``.
"""

from __future__ import annotations

import contextlib
import io
import logging
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mj_manipulator.apps.web.config import WebViewerConfig
from mj_manipulator.apps.web.pose_buffer import PoseBuffer, PoseSnapshot
from mj_manipulator.apps.web.recording import RecordingPanel
from mj_manipulator.apps.web.scene import SceneMirror
from mj_manipulator.apps.web.status import SafetyPanel, status_markdown
from mj_manipulator.apps.web.tasks import TaskRunner, TasksPanel
from mj_manipulator.apps.web.teleop_driver import TeleopDriver
from mj_manipulator.apps.web.teleop_panel import TeleopPanel
from mj_manipulator.apps.web.trace import TrajectoryPreview, ViewerKinematics

logger = logging.getLogger(__name__)


@dataclass
class ViewerStats:
    """Counters of the viewer thread (for benchmarks and tests)."""

    frames: int = 0  # frames pushed (something was new)
    pose_frames: int = 0  # frames that moved at least one body
    bodies_sent: int = 0
    push_seconds: list[float] = field(default_factory=list)


def _quiet(fn: Callable[[], Any]) -> Any:
    """Run ``fn`` with stdout captured (viser prints a banner and a stop line)."""
    with contextlib.redirect_stdout(io.StringIO()):
        return fn()


class WebViewer:
    """The browser UI of a SimContext: live scene, teleop, E-stop, status, tasks, recording.

    ``robot`` (a RobotBase, optional) supplies the environment (pool objects shown only
    while active) and the last primitive result; ``tasks`` maps button labels to callables
    (e.g. ``scenario.bind(robot)``). Use :meth:`start` / :meth:`close` or ``with``.
    """

    def __init__(
        self,
        ctx: Any,
        *,
        robot: Any | None = None,
        tasks: Mapping[str, Callable[[], Any]] | None = None,
        config: WebViewerConfig | None = None,
    ) -> None:
        self.ctx = ctx
        self.robot = robot
        self.config = config or WebViewerConfig()
        self._initial_tasks = dict(tasks or {})
        self.server: Any | None = None
        self.stats = ViewerStats()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._status_due = True
        self._had_clients = False
        self._last_version = -1

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> WebViewer:
        """Start the server, build the scene and panels, attach to the context."""
        try:
            import viser
        except ImportError as exc:  # pragma: no cover - viser is a declared extra
            raise ImportError("the web viewer needs viser: install the 'viewer' extra") from exc
        ctx, cfg = self.ctx, self.config
        self.buffer = PoseBuffer(ctx.model, rate_hz=cfg.copy_rate_hz)
        with ctx.paused():
            self.buffer.capture(ctx.data)
        snapshot = self.buffer.snapshot()
        server = _quiet(
            lambda: viser.ViserServer(cfg.host, cfg.port, label=cfg.title, verbose=False)
        )
        try:
            self._build(server, snapshot)
        except BaseException:
            self.server = None
            _quiet(server.stop)
            raise
        logger.info("web viewer at %s", self.url)
        return self

    def _build(self, server: Any, snapshot: PoseSnapshot) -> None:
        """Scene, panels, hooks and the viewer thread (``start`` stops the server on failure)."""
        ctx, cfg = self.ctx, self.config
        self.server = server
        self._aim_camera(snapshot)
        env = getattr(self.robot, "env", None)
        self.mirror = SceneMirror(
            server.scene,
            ctx.model,
            snapshot,
            env=env,
            grid=cfg.grid,
            shadows=cfg.shadows,
            mesh_cell=cfg.mesh_cell,
        )
        self.kinematics = ViewerKinematics(ctx.model)
        gui = server.gui
        gui.configure_theme(control_width="large", show_share_button=False)
        self.safety = SafetyPanel(gui, ctx, on_estop=self.request_status)
        self.runner = TaskRunner(
            busy_reason=self._task_refusal, on_change=self.request_status, exclusive=ctx.paused
        )
        self.drivers = {
            name: TeleopDriver(ctx, arm)
            for name, arm in ctx.arms.items()
            if hasattr(arm, "ee_site_id")
        }
        self.teleop = (
            TeleopPanel(
                gui,
                server.scene,
                self.drivers,
                self.kinematics,
                self.runner,
                initial_qpos=snapshot.qpos,
                jog_seconds=cfg.jog_seconds,
            )
            if self.drivers
            else None
        )
        self.tasks = TasksPanel(gui, self.runner, self._initial_tasks)
        self.recording = (
            RecordingPanel(gui, lambda: self._teleop_panel().driver, cfg.record_dir)
            if self.teleop is not None
            else None
        )
        with gui.add_folder("View", expand_by_default=False):
            self.contacts_box = gui.add_checkbox("contact points", False)
        self.contacts_box.on_update(lambda _e: self._toggle_contacts())
        self.preview = TrajectoryPreview(server.scene, ctx.arms, self.kinematics)
        ctx.add_tick_hook(self.buffer.tick_hook)
        ctx.add_trajectory_listener(self.preview.listener)
        if self.robot is not None and hasattr(self.robot, "add_result_listener"):
            self.robot.add_result_listener(self._on_result)
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="mj-web-viewer", daemon=True)
        self._thread.start()
        if self.drivers:  # build the first controller (and its collision checker) early
            first = next(iter(self.drivers.values()))
            threading.Thread(target=lambda: first.controller, daemon=True).start()

    def close(self) -> None:
        """Detach from the context and stop the server (teleop stops, the arm holds)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        if self.server is None:
            return
        if self.recording is not None:
            self.recording.stop()
        for driver in self.drivers.values():
            driver.stop()
        self.ctx.remove_tick_hook(self.buffer.tick_hook)
        self.ctx.remove_trajectory_listener(self.preview.listener)
        if self.robot is not None and hasattr(self.robot, "remove_result_listener"):
            self.robot.remove_result_listener(self._on_result)
        server, self.server = self.server, None
        _quiet(server.stop)

    def __enter__(self) -> WebViewer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ address
    @property
    def port(self) -> int:
        """The port actually served (the next free one when the preferred one was busy)."""
        if self.server is None:
            raise RuntimeError("the viewer is not started")
        return int(self.server.get_port())

    @property
    def url(self) -> str:
        """The address to open in a browser."""
        host = self.config.host
        shown = "localhost" if host in ("0.0.0.0", "", "::") else host
        return f"http://{shown}:{self.port}"

    # ------------------------------------------------------------------ tasks
    def add_task(self, name: str, function: Callable[[], Any]) -> None:
        """Add a task button that runs ``function()`` on a worker thread."""
        self.tasks.add(name, function)

    def remove_task(self, name: str) -> None:
        """Remove the task button ``name`` (an unknown name is ignored)."""
        self.tasks.remove(name)

    @property
    def task_names(self) -> list[str]:
        """Labels of the task buttons, in the order they were added."""
        return list(self.tasks.tasks)

    def _task_refusal(self) -> str | None:
        if self.ctx.is_estopped:
            return "the E-stop is engaged; clear it first"
        if self.teleop is not None and any(d.active for d in self.drivers.values()):
            return "teleop is on; stop it first"
        return None

    def _teleop_panel(self) -> TeleopPanel:
        assert self.teleop is not None
        return self.teleop

    # ------------------------------------------------------------------ updates
    def request_status(self) -> None:
        """Refresh the status text at the next frame (any thread)."""
        self._status_due = True

    def _on_result(self, _result: Any) -> None:
        self.request_status()

    def _toggle_contacts(self) -> None:
        self.buffer.copy_contacts = bool(self.contacts_box.value)
        if not self.buffer.copy_contacts:
            self.mirror.set_contacts(np.zeros((0, 3)))

    def _aim_camera(self, snapshot: PoseSnapshot) -> None:
        bases = [
            snapshot.xpos[int(self.ctx.model.jnt_bodyid[arm.joint_ids[0]])]
            for arm in self.ctx.arms.values()
            if hasattr(arm, "joint_ids") and len(arm.joint_ids)
        ]
        centre = np.mean(bases, axis=0) if bases else np.zeros(3)
        camera = self.server.initial_camera  # type: ignore[union-attr]
        camera.look_at = tuple(centre + np.array([0.4, 0.1, 0.15]))
        camera.position = tuple(centre + np.array([1.45, -1.0, 0.85]))
        camera.up = (0.0, 0.0, 1.0)

    def _run(self) -> None:
        period = 1.0 / self.config.scene_rate_hz
        status_period = 1.0 / self.config.status_rate_hz
        next_frame = next_status = time.perf_counter()
        while not self._stop.wait(max(0.0, next_frame - time.perf_counter())):
            next_frame += period
            now = time.perf_counter()
            if now - next_frame > period:  # fell behind: do not try to catch up
                next_frame = now + period
            if now >= next_status:
                self._status_due = True
                next_status = now + status_period
            try:
                self.frame()
            except Exception:
                logger.exception("web viewer frame failed")

    def frame(self) -> bool:
        """Push one frame to the browsers (viewer thread); False when nothing was sent."""
        server = self.server
        if server is None:
            return False
        if not server.get_clients():
            self._had_clients = False
            return False
        if not self._had_clients:
            self._had_clients = True
            self.mirror.invalidate()
            self._status_due = True
        version = self.buffer.version
        if version == self._last_version and not self._status_due:
            return False
        start = time.perf_counter()
        snapshot = self.buffer.snapshot()
        self._last_version = snapshot.version
        with server.atomic():
            moved = self.mirror.update(snapshot)
            self.stats.bodies_sent += moved
            self.stats.pose_frames += moved > 0
            self.preview.draw(snapshot.qpos)
            if self.teleop is not None:
                self.teleop.refresh(snapshot.qpos)
            if self.buffer.copy_contacts:
                self.mirror.set_contacts(snapshot.contacts)
            if self._status_due:
                self._status_due = False
                self._push_status(snapshot)
        self.stats.frames += 1
        self.stats.push_seconds.append(time.perf_counter() - start)
        if len(self.stats.push_seconds) > 20000:
            del self.stats.push_seconds[:10000]
        return True

    def _push_status(self, snapshot: PoseSnapshot) -> None:
        self.mirror.update_visibility()
        driver = self.teleop.driver if self.teleop is not None else None
        arm_q = None
        if driver is not None:
            arm_q = snapshot.qpos[np.asarray(driver.arm.joint_qpos_indices, dtype=int)]
        self.safety.show(
            status_markdown(
                self.ctx,
                robot=self.robot,
                driver=driver,
                arm_q=arm_q,
                estop_reason=self.safety.reason,
            )
        )
        self.tasks.refresh()


def start_web_viewer(
    ctx: Any,
    *,
    robot: Any | None = None,
    tasks: Mapping[str, Callable[[], Any]] | None = None,
    **config: Any,
) -> WebViewer:
    """Start a :class:`WebViewer` on ``ctx``; keyword arguments fill :class:`WebViewerConfig`."""
    return WebViewer(ctx, robot=robot, tasks=tasks, config=WebViewerConfig(**config)).start()

"""The web UI in a real headless Chromium: it draws the robot, E-STOP stops a moving arm,
scenario buttons run, the gizmo and the jog buttons move the arm, recordings are saved.

One robot (kinematic Franka, recycling scene), one viewer and one browser page serve every
test of the module; the tests run in file order and leave the robot idle for the next.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from mj_manipulator.apps.web import WebViewer, WebViewerConfig
from mj_manipulator.apps.web.headless import (
    HeadlessBrowser,
    distinct_colours,
    magenta_pixels,
    project,
)
from mj_manipulator.core.results import ExecutionStatus
from mj_manipulator.core.transforms import quat_to_matrix
from mj_manipulator.trajectory.trajectory import Trajectory

#: Browser window size; the 3D view is what lies left of the control panel.
WINDOW = (1024, 640)
VIEW = (slice(0, WINDOW[1]), slice(0, WINDOW[0] - 420))


def wait_for(condition, timeout: float, what: str, step: float = 0.02) -> None:
    """Poll ``condition()`` until true; fail with ``what`` after ``timeout`` seconds."""
    deadline = time.perf_counter() + timeout
    while not condition():
        if time.perf_counter() > deadline:
            pytest.fail(f"timed out after {timeout} s waiting for {what}")
        time.sleep(step)


def sway_trajectory(arm: Any, dt: float, seconds: float = 20.0) -> Trajectory:
    """A slow sway of the first joint (0.25 rad amplitude) lasting ``seconds``."""
    t = np.arange(0.0, seconds, dt)
    q0 = arm.get_joint_positions()
    w = 2 * np.pi / 4.0
    positions = np.tile(q0, (len(t), 1))
    velocities = np.zeros_like(positions)
    accelerations = np.zeros_like(positions)
    positions[:, 0] += 0.25 * np.sin(w * t)
    velocities[:, 0] = 0.25 * w * np.cos(w * t)
    accelerations[:, 0] = -0.25 * w * w * np.sin(w * t)
    return Trajectory(t, positions, velocities, accelerations, entity=arm.name)


@dataclass
class Live:
    """The running robot, context, viewer and browser of the module."""

    robot: Any
    ctx: Any
    viewer: WebViewer
    browser: HeadlessBrowser
    record_dir: Any
    release: threading.Event  # ends the "wait" task

    @property
    def arm(self) -> Any:
        return self.robot.arms["franka"]

    def client_camera(self) -> Any:
        clients = list(self.viewer.server.get_clients().values())
        assert clients, "no browser connected"
        return clients[0].camera

    def ee(self) -> np.ndarray:
        return self.arm.get_ee_pose()


@pytest.fixture(scope="module")
def live(chromium, tmp_path_factory):
    from mj_manipulator.demos.franka_setup import build_franka_robot
    from mj_manipulator.scenarios import load_scenario

    scenario = load_scenario("recycling")
    robot = build_franka_robot(scenario, seed=0)
    record_dir = tmp_path_factory.mktemp("recordings")
    # Simplified meshes: software WebGL on a shared machine renders the full 136k triangles
    # at a few frames per second, and every click waits for the page's busy main thread.
    config = WebViewerConfig(port=0, record_dir=record_dir, mesh_cell=0.005)
    with robot.session(physics=False, realtime=True) as ctx:
        ctx.start_background(realtime=True)
        viewer = WebViewer(ctx, robot=robot, tasks=scenario.bind(robot), config=config).start()
        arm = robot.arms["franka"]
        viewer.add_task("sway", lambda: ctx.execute(sway_trajectory(arm, ctx.control_dt)))
        release = threading.Event()
        viewer.add_task("wait", lambda: release.wait(30.0))
        try:
            with HeadlessBrowser(chromium, viewport=WINDOW) as browser:
                browser.open(viewer.url)
                wait_for(lambda: viewer.server.get_clients(), 30, "the browser to connect")
                browser.warm_up(min_fps=3.0, timeout=20.0)
                yield Live(robot, ctx, viewer, browser, record_dir, release)
        finally:
            viewer.close()


def robot_geoms(live: Live) -> list[int]:
    """Visible geoms of the arm and hand (moving bodies that are not scene objects)."""
    model, env = live.ctx.model, live.robot.env
    objects = {env.object_body_id(n) for n in env.object_names()}
    moving = set(live.viewer.mirror.moving_body_ids.tolist()) - objects
    return [g for g in live.viewer.mirror.geoms if int(model.geom_bodyid[g]) in moving]


def test_page_draws_the_robot(live):
    image = live.browser.screenshot()
    assert distinct_colours(image[VIEW]) > 300, "the 3D view looks blank"
    geoms = robot_geoms(live)
    assert len(geoms) > 10
    live.viewer.mirror.set_colour(geoms, (255, 0, 255))
    try:
        wait_for(lambda: magenta_pixels(live.browser.screenshot()[VIEW]) > 3000, 20, "the robot")
        image = live.browser.screenshot()
    finally:
        live.viewer.mirror.set_colour(geoms, None)
    # The robot is drawn where the simulation has it: around the projected hand.
    hand = live.ctx.data.xpos[live.ctx.model.body("hand").id]
    x, y = project(live.client_camera(), hand).round().astype(int)
    patch = image[max(y - 40, 0) : y + 40, max(x - 40, 0) : x + 40]
    assert magenta_pixels(patch) > 50, f"no robot pixels around the hand at ({x}, {y})"


def test_estop_button_stops_a_moving_arm(live):
    ctx, qvel = live.ctx, live.arm.joint_qvel_indices
    live.browser.click("sway")
    wait_for(lambda: np.max(np.abs(ctx.data.qvel[qvel])) > 0.05, 10, "the arm to move")
    clicked = time.perf_counter()
    live.browser.click("E-STOP")
    wait_for(lambda: not live.viewer.runner.busy, 5, "the task to end")
    stopped = time.perf_counter()
    record = live.viewer.runner.last
    assert record is not None and record.name == "sway"
    assert record.result.status is ExecutionStatus.ESTOPPED
    assert ctx.is_estopped
    assert np.max(np.abs(ctx.data.qvel[qvel])) < 1e-9
    q = live.arm.get_joint_positions()
    time.sleep(0.3)
    assert np.allclose(live.arm.get_joint_positions(), q, atol=1e-12), "the arm kept moving"
    print(f"E-STOP click to task ended: {stopped - clicked:.3f} s")
    wait_for(lambda: "E-STOP ENGAGED" in live.browser.text(), 5, "the E-stop status")
    live.browser.click("Clear E-stop")
    wait_for(lambda: not ctx.is_estopped, 5, "the E-stop to clear")


def test_a_second_task_is_refused_while_one_runs(live):
    live.browser.click("wait")
    wait_for(lambda: live.viewer.runner.busy, 10, "the wait task to start")
    wait_for(lambda: "running" in live.browser.text(), 10, "the running task in the page")
    live.browser.click("sort_one")
    wait_for(lambda: live.viewer.runner.refusals >= 1, 10, "the second click to be refused")
    wait_for(lambda: "still running" in live.browser.text(), 10, "the refusal message")
    live.release.set()
    wait_for(lambda: not live.viewer.runner.busy, 10, "the wait task to end")
    assert live.viewer.runner.last.name == "wait"


def started(live: Live, name: str) -> bool:
    """Whether the task ``name`` runs or has run last."""
    runner = live.viewer.runner
    return any(r is not None and r.name == name for r in (runner.current, runner.last))


def test_scenario_button_runs_and_reports(live):
    # The refusal notice of the previous test may still cover the panel: click until it starts.
    deadline = time.perf_counter() + 30
    while not started(live, "sort_one"):
        assert time.perf_counter() < deadline, "the sort_one button never started its task"
        live.browser.click("sort_one")
        for _ in range(20):
            if started(live, "sort_one"):
                break
            time.sleep(0.25)
    wait_for(lambda: "sort_one: done" in live.browser.text(), 120, "sort_one to finish", 0.25)
    assert live.viewer.runner.last.result is True
    assert live.viewer.preview.count >= 3, "the planned paths were not previewed"
    assert live.viewer.preview.last_points is not None
    wait_for(lambda: "go_home: OK" in live.browser.text(), 10, "the last primitive's result")


def gizmo_handle_pixels(live: Live, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """Pixels of a point on one gizmo arrow and of a point 5 cm further along it."""
    gizmo = live.viewer.teleop.gizmo
    centre, R = np.asarray(gizmo.position), quat_to_matrix(np.asarray(gizmo.wxyz))
    camera = live.client_camera()
    grab = centre + 0.6 * 0.18 * R[:, axis]
    return project(camera, grab), project(camera, grab + 0.05 * R[:, axis])


def test_dragging_the_gizmo_moves_the_arm(live):
    page = live.browser.page
    gizmo = live.viewer.teleop.gizmo
    ee_before, gizmo_before = live.ee(), np.asarray(gizmo.position).copy()
    # The hand points down, so the gizmo's z arrow points down the world z axis.
    start, end = gizmo_handle_pixels(live, 2)
    page.mouse.move(*start)
    page.mouse.down()
    for k in range(1, 5):  # each move waits for the page to take it: keep them few
        page.mouse.move(*(start + (end - start) * k / 4))
    page.mouse.up()
    wait_for(lambda: gizmo_before[2] - gizmo.position[2] > 0.03, 5, "the gizmo to move down")
    target = np.asarray(gizmo.position).copy()
    wait_for(lambda: np.linalg.norm(live.ee()[:3, 3] - target) < 0.005, 10, "the arm to follow")
    assert ee_before[2, 3] - live.ee()[2, 3] > 0.03
    assert live.viewer.drivers["franka"].active
    live.browser.click("Stop teleop")
    wait_for(lambda: not live.viewer.drivers["franka"].active, 5, "teleop to stop")


def test_jog_buttons_move_and_a_recording_is_saved(live):
    live.browser.click("Start recording")
    z0 = live.ee()[2, 3]
    for _ in range(2):
        live.browser.click("+z")
        time.sleep(0.5)
    wait_for(lambda: live.ee()[2, 3] - z0 > 0.02, 5, "the jog to raise the hand")
    live.browser.click("Stop recording")
    wait_for(lambda: "saved" in live.browser.text(), 5, "the recording's file name")
    saved = live.viewer.recording.saved
    assert len(saved) == 1 and saved[0].parent == live.record_dir and saved[0].is_file()
    assert saved[0].name in live.browser.text()
    from mj_manipulator.control.teleop import load_recording

    recording = load_recording(saved[0])
    assert len(recording) > 50 and recording.metadata["arm"] == "franka"
    live.browser.click("Stop teleop")
    wait_for(lambda: not live.viewer.drivers["franka"].active, 5, "teleop to stop")

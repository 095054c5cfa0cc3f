"""Measure the web UI in a real headless Chromium and refresh its screenshots in docs/images.

    uv run python scripts/bench_web.py                      # kinematic Franka, recycling
    uv run python scripts/bench_web.py --physics --json out/web.json

Numbers (one run, printed as a table):

* page load: navigation start to the page's load event, to the control panel shown, to
  the browser registered by the server, and to the robot visible in a screenshot;
* scene updates seen in the browser: websocket messages per second the page received
  (a JS probe wraps ``WebSocket``) while the arm sways, next to the viewer's pose frames
  per second and the page's rendered frames per second;
* control-loop tick p50/p95 with a connected browser and without one (the same run,
  phases interleaved: the page alternates between the viewer and ``about:blank``);
* E-stop latency: from the mouse click on E-STOP to the first tick with the arm stopped
  (all joint velocities zero), and the part of it until the server got the click.

Needs Chromium (``apt-get install chromium``) and the dev extra (playwright).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import threading
import time
from pathlib import Path

import numpy as np

from mj_manipulator.apps.robots import build_robot
from mj_manipulator.apps.web import WebViewer, WebViewerConfig
from mj_manipulator.apps.web.headless import HeadlessBrowser, find_chromium, magenta_pixels
from mj_manipulator.scenarios import load_scenario
from mj_manipulator.trajectory.trajectory import Trajectory

DOCS_IMAGES = Path(__file__).resolve().parents[1] / "docs" / "images"


def sway(arm, dt: float, seconds: float = 600.0) -> Trajectory:
    """A slow sway of the first joint (±0.25 rad, 4 s period) for ``seconds``."""
    t = np.arange(0.0, seconds, dt)
    w = 2 * np.pi / 4.0
    positions = np.tile(arm.get_joint_positions(), (len(t), 1))
    velocities = np.zeros_like(positions)
    positions[:, 0] += 0.25 * np.sin(w * t)
    velocities[:, 0] = 0.25 * w * np.cos(w * t)
    return Trajectory(t, positions, velocities, np.zeros_like(positions), entity=arm.name)


class Stopwatch:
    """Tick hook: the time of the first tick at which the arm stands still under E-stop."""

    def __init__(self, qvel: np.ndarray) -> None:
        self.qvel = qvel
        self.stopped_at: float | None = None

    def __call__(self, ctx) -> None:
        still = np.max(np.abs(ctx.data.qvel[self.qvel])) < 1e-9
        if self.stopped_at is None and ctx.is_estopped and still:
            self.stopped_at = time.perf_counter()


def wait_for(condition, timeout: float, step: float = 0.02) -> bool:
    deadline = time.perf_counter() + timeout
    while not condition():
        if time.perf_counter() > deadline:
            return False
        time.sleep(step)
    return True


def robot_geoms(viewer, robot) -> list[int]:
    env, model = robot.env, robot.env.model
    objects = {env.object_body_id(n) for n in env.object_names()}
    moving = set(viewer.mirror.moving_body_ids.tolist()) - objects
    return [g for g in viewer.mirror.geoms if int(model.geom_bodyid[g]) in moving]


def start_sway(ctx, arm) -> threading.Thread:
    thread = threading.Thread(target=lambda: ctx.execute(sway(arm, ctx.control_dt)), daemon=True)
    thread.start()
    qvel = arm.joint_qvel_indices
    wait_for(lambda: np.max(np.abs(ctx.data.qvel[qvel])) > 0.05, 10)
    return thread


def page_load(browser, viewer, robot) -> dict:
    geoms = robot_geoms(viewer, robot)
    viewer.mirror.set_colour(geoms, (255, 0, 255))  # the robot is found by its colour
    page = browser.page
    t0 = time.perf_counter()
    page.goto(viewer.url)
    loaded = time.perf_counter() - t0
    browser.button("E-STOP").wait_for(timeout=120000)
    panel = time.perf_counter() - t0
    wait_for(lambda: viewer.server.get_clients(), 60)
    connected = time.perf_counter() - t0
    view = (slice(None), slice(0, browser.viewport["width"] - 420))
    wait_for(lambda: magenta_pixels(browser.screenshot()[view]) > 3000, 120, 0.0)
    drawn = time.perf_counter() - t0
    viewer.mirror.set_colour(geoms, None)
    return {"load_event_s": loaded, "panel_s": panel, "connected_s": connected, "robot_s": drawn}


def update_rates(browser, viewer, seconds: float) -> dict:
    pose0, t0 = viewer.stats.pose_frames, time.perf_counter()
    received = browser.frames_per_second(seconds)
    pose1, t1 = viewer.stats.pose_frames, time.perf_counter()
    return {
        "ws_frames_per_s": received,
        "pose_frames_per_s": (pose1 - pose0) / (t1 - t0),
        "render_fps": browser.render_rate(2.0),
        "push_ms_p95": 1e3 * float(np.percentile(viewer.stats.push_seconds[-300:], 95)),
    }


def capture_cost(viewer, ctx, n: int = 5000) -> dict:
    """Wall time of the loop's share: one pose copy, and the throttled hook between copies."""
    buffer = viewer.buffer
    with ctx.paused():
        t0 = time.perf_counter()
        for _ in range(n):
            buffer.capture(ctx.data)
        copy = (time.perf_counter() - t0) / n
        t0 = time.perf_counter()
        for _ in range(n):
            buffer.tick_hook(ctx)
        hook = (time.perf_counter() - t0) / n
    return {"copy_us": 1e6 * copy, "hook_average_us": 1e6 * hook}


def tick_phases(browser, viewer, ctx, seconds: float, rounds: int) -> dict:
    samples: dict[str, list[float]] = {"connected": [], "disconnected": []}
    for _ in range(rounds):
        for phase in ("connected", "disconnected"):
            if phase == "connected":
                browser.page.goto(viewer.url)
                wait_for(lambda: viewer.server.get_clients(), 60)
                browser.warm_up(min_fps=3.0, timeout=20.0)
            else:
                browser.page.goto("about:blank")
                wait_for(lambda: not viewer.server.get_clients(), 10)
            ctx.tick_stats.durations.clear()
            time.sleep(seconds)
            samples[phase] += list(ctx.tick_stats.durations)
    out = {}
    for phase, durations in samples.items():
        arr = 1e3 * np.asarray(durations)
        out[phase] = {
            "ticks": len(arr),
            "p50_ms": float(np.median(arr)),
            "p95_ms": float(np.percentile(arr, 95)),
        }
    return out


def estop_latency(browser, viewer, ctx, arm, trials: int) -> dict:
    totals, to_server = [], []
    for _ in range(trials):
        thread = start_sway(ctx, arm)
        watch = Stopwatch(arm.joint_qvel_indices)
        ctx.add_tick_hook(watch)
        box = browser.button("E-STOP").bounding_box()
        heard = len(viewer.safety.estop_times)
        t0 = time.perf_counter()
        browser.page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
        wait_for(lambda w=watch: w.stopped_at is not None, 30)
        ctx.remove_tick_hook(watch)
        if watch.stopped_at is not None and len(viewer.safety.estop_times) > heard:
            totals.append(watch.stopped_at - t0)
            to_server.append(viewer.safety.estop_times[-1] - t0)
        thread.join(5)
        ctx.clear_estop()
    return {
        "trials": len(totals),
        "click_to_stopped_ms": [1e3 * t for t in totals],
        "median_ms": 1e3 * float(np.median(totals)) if totals else float("nan"),
        "click_to_server_median_ms": 1e3 * float(np.median(to_server))
        if to_server
        else float("nan"),
    }


def screenshots(browser, viewer, folder: Path) -> list[str]:
    folder.mkdir(parents=True, exist_ok=True)
    with contextlib.suppress(Exception):  # the "software WebGL" notice (no GPU)
        browser.close_notice()
    traces = viewer.preview.count
    browser.click("sort_one")  # shot while it runs: the trace of the motion under way
    wait_for(lambda: viewer.preview.count >= traces + 3, 60)
    browser.screenshot(folder / "web-ui.png")
    wait_for(lambda: viewer.runner.last is not None and viewer.runner.last.name == "sort_one", 90)
    browser.click("Start teleop")
    wait_for(lambda: any(d.active for d in viewer.drivers.values()), 20)
    for _ in range(2):
        browser.click("+z")
        time.sleep(0.6)
    time.sleep(1.0)
    browser.screenshot(folder / "web-ui-teleop.png")
    browser.click("Stop teleop")
    return ["web-ui.png", "web-ui-teleop.png"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--physics", action="store_true", help="physics (default: kinematic)")
    parser.add_argument("--seconds", type=float, default=5.0, help="length of each phase")
    parser.add_argument("--rounds", type=int, default=2, help="connected/disconnected pairs")
    parser.add_argument("--trials", type=int, default=5, help="E-stop clicks")
    parser.add_argument("--mesh-cell", type=float, default=0.0, help="mesh simplification (m)")
    parser.add_argument("--screenshots", type=Path, default=DOCS_IMAGES, help="PNG folder")
    parser.add_argument("--no-screenshots", action="store_true")
    parser.add_argument("--json", type=Path, help="write the numbers here")
    args = parser.parse_args(argv)
    if find_chromium() is None:
        print("error: no Chromium (apt-get install chromium)", file=sys.stderr)
        return 2
    scenario = load_scenario("recycling")
    robot = build_robot("franka", scenario, seed=0)
    arm = robot.arms["franka"]
    result: dict = {"physics": args.physics, "mesh_cell": args.mesh_cell}
    with robot.session(physics=args.physics, realtime=True) as ctx:
        ctx.start_background(realtime=True)
        config = WebViewerConfig(port=0, mesh_cell=args.mesh_cell)
        viewer = WebViewer(ctx, robot=robot, tasks=scenario.bind(robot), config=config)
        with viewer, HeadlessBrowser() as browser:
            result["page_load"] = page_load(browser, viewer, robot)
            result["render_fps_after_warm_up"] = browser.warm_up(min_fps=3.0, timeout=30.0)
            thread = start_sway(ctx, arm)
            result["updates"] = update_rates(browser, viewer, args.seconds)
            result["capture"] = capture_cost(viewer, ctx)
            result["ticks"] = tick_phases(browser, viewer, ctx, args.seconds, args.rounds)
            browser.page.goto(viewer.url)
            wait_for(lambda: viewer.server.get_clients(), 60)
            browser.warm_up(min_fps=3.0, timeout=30.0)
            ctx.estop("bench: end of the sway")
            thread.join(5)
            ctx.clear_estop()
            result["estop"] = estop_latency(browser, viewer, ctx, arm, args.trials)
            if not args.no_screenshots:
                result["screenshots"] = screenshots(browser, viewer, args.screenshots)
    result["load_average"] = Path("/proc/loadavg").read_text().split()[:3]
    print(report(result))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2))
    return 0


def report(r: dict) -> str:
    load, up, ticks, stop = r["page_load"], r["updates"], r["ticks"], r["estop"]
    rows = [
        (
            "page load: load event / panel / connected / robot drawn (s)",
            " / ".join(
                f"{load[k]:.2f}" for k in ("load_event_s", "panel_s", "connected_s", "robot_s")
            ),
        ),
        (
            "websocket frames received by the page per s (arm swaying)",
            f"{up['ws_frames_per_s']:.1f}",
        ),
        ("viewer pose frames sent per s", f"{up['pose_frames_per_s']:.1f}"),
        ("browser render rate (frames/s)", f"{up['render_fps']:.1f}"),
        ("viewer push p95 (ms)", f"{up['push_ms_p95']:.2f}"),
        (
            "loop's pose copy / hook call between copies (µs)",
            f"{r['capture']['copy_us']:.1f} / {r['capture']['hook_average_us']:.2f}",
        ),
        (
            "tick p50 / p95, browser connected (ms)",
            f"{ticks['connected']['p50_ms']:.3f} / {ticks['connected']['p95_ms']:.3f}",
        ),
        (
            "tick p50 / p95, no browser (ms)",
            f"{ticks['disconnected']['p50_ms']:.3f} / {ticks['disconnected']['p95_ms']:.3f}",
        ),
        (
            "E-stop click to arm stopped, median (ms)",
            f"{stop['median_ms']:.0f} ({stop['trials']} trials)",
        ),
        ("E-stop click to server, median (ms)", f"{stop['click_to_server_median_ms']:.0f}"),
    ]
    lines = ["| measure | value |", "|---|---|"] + [f"| {a} | {b} |" for a, b in rows]
    lines.append(
        f"\nmode: {'physics' if r['physics'] else 'kinematic'}, mesh_cell {r['mesh_cell']}, "
        f"load average {' '.join(r['load_average'])}"
    )
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())

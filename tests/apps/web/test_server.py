"""WebViewer wiring without a browser: address and busy ports, the tick hook and the
trajectory listener it attaches (and removes), the trace it draws, teleop refusals."""

import numpy as np
import pytest

from conftest import build_franka_can_scene
from mj_manipulator.apps.web import WebViewer, WebViewerConfig, config_from_args
from mj_manipulator.execution.sim_context import SimContext
from mj_manipulator.trajectory.trajectory import Trajectory

pytest.importorskip("viser")


def short_trajectory(arm, dt, seconds=0.4):
    t = np.arange(0.0, seconds, dt)
    q0 = arm.get_joint_positions()
    positions = np.tile(q0, (len(t), 1))
    positions[:, 0] += np.linspace(0.0, 0.1, len(t))
    velocities = np.gradient(positions, dt, axis=0)
    return Trajectory(t, positions, velocities, np.zeros_like(positions), entity=arm.name)


@pytest.fixture
def scene(builtin_panda):
    env, arm = build_franka_can_scene(builtin_panda)
    with SimContext(env.model, env.data, {"franka": arm}, physics=False) as ctx:
        yield ctx, arm


def test_address_and_a_busy_port(scene):
    ctx, _ = scene
    with WebViewer(ctx, config=WebViewerConfig(port=0)) as first:
        assert first.url == f"http://127.0.0.1:{first.port}"
        with WebViewer(ctx, config=WebViewerConfig(port=first.port)) as second:
            assert second.port != first.port  # viser moved to the next free port
            assert second.url.endswith(f":{second.port}")


def test_hooks_are_attached_and_removed(scene):
    ctx, arm = scene
    viewer = WebViewer(ctx, config=WebViewerConfig(port=0, copy_rate_hz=1000.0)).start()
    try:
        copies = viewer.buffer.copies
        for _ in range(5):
            ctx.step()
        assert viewer.buffer.copies > copies
        assert not viewer.frame(), "nothing is pushed without a browser"
        result = ctx.execute(short_trajectory(arm, ctx.control_dt))
        assert result.success and viewer.preview.count == 1
        assert viewer.preview.draw(viewer.buffer.snapshot().qpos)
        end = viewer.preview.last_points[-1]
        assert np.allclose(end, arm.get_ee_pose()[:3, 3], atol=1e-6)
    finally:
        viewer.close()
    copies = viewer.buffer.copies
    ctx.step()
    ctx.execute(short_trajectory(arm, ctx.control_dt))
    assert viewer.buffer.copies == copies and viewer.preview.count == 1


def test_teleop_needs_the_background_loop(scene):
    ctx, _ = scene
    with WebViewer(ctx, config=WebViewerConfig(port=0)) as viewer:
        assert viewer.teleop is not None
        assert not viewer.teleop.start()
        assert "simulation loop running" in viewer.teleop.messages[-1]
        ctx.estop("test")
        assert viewer.runner.run("t", lambda: None) == "the E-stop is engaged; clear it first"
        ctx.clear_estop()


def test_config_is_validated_and_read_from_cli_flags(tmp_path):
    with pytest.raises(ValueError, match="port"):
        WebViewerConfig(port=-1)
    with pytest.raises(ValueError, match="scene_rate_hz"):
        WebViewerConfig(scene_rate_hz=0.0)
    from mj_manipulator.apps.cli import make_parser

    args = make_parser().parse_args(
        ["--viewer", "web", "--port", "9001", "--host", "0.0.0.0", "--record-dir", str(tmp_path)]
    )
    config = config_from_args(args)
    assert (config.port, config.host, config.record_dir) == (9001, "0.0.0.0", str(tmp_path))
    assert make_parser().parse_args(["--realtime"]).realtime


def test_task_buttons_are_added_replaced_and_removed(scene):
    ctx, _ = scene
    with WebViewer(ctx, tasks={"sort_all": lambda: 1}, config=WebViewerConfig(port=0)) as viewer:
        viewer.add_task("sort_one", lambda: 2)
        viewer.add_task("sort_all", lambda: 3)  # same label: the new function, one button
        assert viewer.task_names == ["sort_all", "sort_one"]
        viewer.remove_task("sort_all")
        viewer.remove_task("never_added")
        assert viewer.task_names == ["sort_one"]
        assert viewer.tasks.click("sort_one") is None
        assert viewer.runner.wait(5).result == 2

"""``--viewer web`` from the command line: a headless run served in a browser, and the
console with the viewer started and its address printed."""

import subprocess
import sys


def run_cli(*argv, stdin=None, timeout=240):
    return subprocess.run(
        [sys.executable, "-m", "mj_manipulator", *argv],
        input=stdin,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def test_a_headless_run_can_be_watched():
    proc = run_cli(
        *("--scenario", "recycling", "--run", "sort_one", "--kinematic", "--seed", "1"),
        *("--viewer", "web", "--port", "0"),
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "web viewer: http://127.0.0.1:" in proc.stdout
    assert "placed can_" in proc.stdout


CONSOLE = """\
import urllib.request
print("URL", viewer.url)
print("SERVES", urllib.request.urlopen(viewer.url, timeout=10).status)
print("TASKS", sorted(viewer.tasks.tasks))
exit()
"""


def test_the_console_starts_the_viewer(tmp_path):
    proc = run_cli(
        *("--scenario", "recycling", "--kinematic", "--viewer", "web", "--port", "0"),
        *("--record-dir", str(tmp_path)),
        stdin=CONSOLE,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "web viewer: http://127.0.0.1:" in proc.stdout
    assert "SERVES 200" in proc.stdout
    assert "TASKS ['sort_all', 'sort_one']" in proc.stdout


TWO_CANS = '''"""Two cans and no tote (a test scenario)."""

scene = {"objects": {"can": 2}}


def count_cans(robot):
    """How many cans are on the worktop."""
    return len(robot.find_objects("can"))
'''


def test_switching_scenarios_swaps_the_task_buttons(tmp_path, monkeypatch):
    from mj_manipulator.apps.scenario_picker import ScenarioPicker
    from mj_manipulator.apps.web import WebViewer, WebViewerConfig
    from mj_manipulator.demos.franka_setup import build_franka_robot
    from mj_manipulator.scenarios import load_scenario

    (tmp_path / "two_cans.py").write_text(TWO_CANS)
    monkeypatch.setenv("MJ_MANIPULATOR_SCENARIO_PATH", str(tmp_path))
    recycling = load_scenario("recycling")
    robot = build_franka_robot(recycling, seed=0, model="builtin")
    with (
        robot.session(physics=False) as ctx,
        WebViewer(ctx, robot=robot, config=WebViewerConfig(port=0)) as viewer,
    ):
        namespace = {"viewer": viewer}
        picker = ScenarioPicker(robot, ctx, namespace, out=lambda _line: None)
        picker.load("recycling")
        assert viewer.task_names == ["sort_all", "sort_one"]
        picker.load("two_cans")
        assert viewer.task_names == ["count_cans"]
        assert "sort_all" not in namespace and "count_cans" in namespace

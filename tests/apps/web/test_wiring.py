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


def test_a_headless_run_can_be_watched(panda_dir):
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


def test_the_console_starts_the_viewer(panda_dir, tmp_path):
    proc = run_cli(
        *("--scenario", "recycling", "--kinematic", "--viewer", "web", "--port", "0"),
        *("--record-dir", str(tmp_path)),
        stdin=CONSOLE,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "web viewer: http://127.0.0.1:" in proc.stdout
    assert "SERVES 200" in proc.stdout
    assert "TASKS ['sort_all', 'sort_one']" in proc.stdout

"""The seed a run prints and reports replays that run exactly with ``--seed``."""

from __future__ import annotations

import json
import re
import subprocess
import sys

from batch_support import PAIR, assert_same_run

from mj_manipulator.apps.cli import run_scenario


def _run(seed):
    return run_scenario("franka", PAIR, "sort_all", physics=False, seed=seed).to_dict()


def test_the_same_seed_gives_the_same_run_and_is_the_one_reported():
    first, second = _run(3), _run(3)
    assert first["seed"] == 3 == second["seed"]
    assert_same_run(first, second)


def test_the_seed_printed_without_seed_replays_the_run(tmp_path):
    report_path = tmp_path / "run.json"
    argv = [sys.executable, "-m", "mj_manipulator", "--scenario", PAIR, "--run", "sort_all"]
    proc = subprocess.run(
        [*argv, "--kinematic", "--report", str(report_path)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    printed = int(re.search(r"seed: (\d+)", proc.stdout).group(1))
    original = json.loads(report_path.read_text())
    assert original["seed"] == printed
    assert_same_run(_run(printed), original)

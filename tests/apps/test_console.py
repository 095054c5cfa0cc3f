"""The IPython console: robot, ctx, E-stop and scenario functions bound; the sim keeps ticking."""

import os
import subprocess
import sys

import pytest

from mj_manipulator.apps.console import build_namespace

SCRIPT = """\
import time
t0 = ctx.time
time.sleep(0.6)
print("TICKING", ctx.time > t0 + 0.2)
print("FUNCS", sorted(k for k in ("sort_all", "sort_one") if k in globals()))
print("PICKED", robot.pickup("can"))
print("HOLDING", robot.holding())
estop()
print("ESTOP", ctx.is_estopped)
clear_estop()
release()
print("RELEASED", robot.holding())
exit()
"""


def test_console_session_end_to_end():
    env = dict(os.environ)
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "mj_manipulator",
            "--scenario",
            "recycling",
            "--kinematic",
            "--seed",
            "2",
            "--model",
            "builtin",
        ],
        input=SCRIPT,
        capture_output=True,
        text=True,
        timeout=240,
        env=env,
    )
    out = proc.stdout
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "mj_manipulator console" in out
    assert "TICKING True" in out
    assert "FUNCS ['sort_all', 'sort_one']" in out
    assert "PICKED True" in out
    assert "HOLDING can_" in out
    assert "ESTOP True" in out
    assert "RELEASED None" in out


def test_namespace_has_the_documented_names():
    from mj_manipulator.demos.franka_setup import build_franka_robot
    from mj_manipulator.scenarios import load_scenario

    scenario = load_scenario("recycling")
    robot = build_franka_robot(scenario, seed=0, model="builtin")
    with robot.session(physics=False) as ctx:
        ns = build_namespace(robot, ctx, scenario)
        for name in (
            "robot",
            "ctx",
            "estop",
            "clear_estop",
            "release",
            "scenarios",
            "load",
            "sort_all",
            "sort_one",
        ):
            assert name in ns
        assert "recycling" in ns["scenarios"]()
        ns["estop"]()
        assert ctx.is_estopped
        ns["clear_estop"]()
        with pytest.raises(ValueError, match=r"unknown scenario|scenarios"):
            ns["load"]("no_such_scenario")

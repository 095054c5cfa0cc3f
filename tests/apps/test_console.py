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


# ---------------------------------------------------------------------- the scenario picker
PICKER_SCRIPT = """\
print("LIST", scenarios())
load(1)
print("FUNCS1", sorted(k for k in ("sort_all", "sort_one", "count_spam") if k in globals()))
print("PICKED", robot.pickup("can"))
print("HOLDING", robot.holding())
load("spam_test")
print("FUNCS2", sorted(k for k in ("sort_all", "sort_one", "count_spam") if k in globals()))
print("HOLDING2", robot.holding(), len(ctx.grasp_manager.grasped_objects))
print("ACTIVE", sorted(n for n in robot.env.active_objects() if n != "worktop"))
arm = robot.arms["franka"]
print("HOME", float(abs(arm.get_joint_positions() - arm.config.home).max()) < 1e-2)
print("OPEN", arm.gripper.get_position() < 0.05)
print("SPAM", count_spam())
load(99)
"""

SPAM_SCENARIO = '''"""Two spam cans on the worktop and no tote (a test scenario)."""

scene = {"objects": {"spam_can": 2}}


def count_spam(robot):
    """How many spam cans are on the worktop."""
    return len(robot.find_objects("spam_can"))
'''


def test_picker_session_without_ipython(tmp_path):
    """No --scenario: the numbered picker; load(1) binds recycling; switching resets cleanly.

    IPython is hidden from the subprocess, so this is also the plain-REPL fallback.
    """
    scenarios = tmp_path / "scenarios"
    scenarios.mkdir()
    (scenarios / "spam_test.py").write_text(SPAM_SCENARIO)
    blocker = tmp_path / "no_ipython" / "IPython"
    blocker.mkdir(parents=True)
    (blocker / "__init__.py").write_text("raise ImportError('IPython hidden by the test')\n")
    env = dict(os.environ)
    env["MJ_MANIPULATOR_SCENARIO_PATH"] = str(scenarios)
    env["PYTHONPATH"] = os.pathsep.join(
        [str(blocker.parent), *filter(None, [env.get("PYTHONPATH")])]
    )
    proc = subprocess.run(
        [sys.executable, "-m", "mj_manipulator", "--kinematic", "--seed", "1"],
        input=PICKER_SCRIPT,
        capture_output=True,
        text=True,
        timeout=240,
        env=env,
    )
    out, err = proc.stdout, proc.stderr
    assert proc.returncode == 0, err[-2000:]
    assert "scenario: (none)" in err  # the banner (the plain console writes it to stderr)
    assert "1. recycling" in err and "spam_test" in err
    assert 'uv add "mj-manipulator[console]"' in err and "pip install ipython" in err
    assert "LIST scenarios (load(name) or load(number)):" in out
    assert "Sort every can on the worktop into the yellow tote." in out
    assert "loaded recycling" in out
    assert "FUNCS1 ['sort_all', 'sort_one']" in out
    assert "PICKED True" in out and "HOLDING can_" in out
    assert "loaded spam_test" in out
    assert "FUNCS2 ['count_spam']" in out  # the recycling functions are gone
    assert "HOLDING2 None 0" in out
    assert "ACTIVE ['spam_can_0', 'spam_can_1']" in out  # cans and tote hidden
    assert "HOME True" in out and "OPEN True" in out
    assert "SPAM 2" in out
    assert "no scenario number 99" in err


def test_picker_resolves_names_and_numbers():
    from mj_manipulator.apps.scenario_picker import ScenarioPicker

    picker = ScenarioPicker(robot=None, ctx=None, namespace={})
    listing = picker.scenarios()
    assert "recycling" in listing
    assert repr(listing).splitlines()[0] == "scenarios (load(name) or load(number)):"
    first = listing[0]
    assert picker.resolve(1) == first and picker.resolve("recycling") == "recycling"
    with pytest.raises(ValueError, match="no scenario number 0"):
        picker.resolve(0)
    with pytest.raises(TypeError):
        picker.resolve(True)
    with pytest.raises(TypeError):
        picker.resolve(1.5)

"""python -m mj_manipulator: flags, messages for unknown names, headless runs and reports."""

import io
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from mj_manipulator.apps.cli import main, make_parser, robot_names

PAIR = str(Path(__file__).parents[1] / "data" / "recycling_pair.py")


def test_list_scenarios(capsys):
    assert main(["--list-scenarios"]) == 0
    out = capsys.readouterr().out
    assert "recycling" in out and "yellow tote" in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--robot", "ur10"], "unknown robot 'ur10'; robots: franka, franka_lift, iiwa14, ur5e"),
        (["--scenario", "nope"], "unknown scenario 'nope'; scenarios: recycling"),
        (["--run", "sort_all"], "--run needs --scenario"),
        (["--scenario", "recycling", "--report", "x.json"], "--report needs --run"),
        (["--scenario", "missing/dir/nope.py", "--run", "sort_all"], "no scenario file at"),
    ],
)
def test_bad_arguments_explain_what_exists(argv, message, capsys):
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_unknown_function_lists_the_functions(capsys):
    assert main(["--scenario", "recycling", "--run", "sort_everything"]) == 2
    err = capsys.readouterr().err
    assert "no function 'sort_everything'" in err and "sort_all" in err


def test_parser_flags():
    args = make_parser().parse_args(
        [
            "--robot",
            "iiwa14",
            "--scenario",
            "recycling",
            "--kinematic",
            "--viewer",
            "none",
            "--run",
            "sort_all",
            "--seed",
            "4",
            "--report",
            "r.json",
        ]
    )
    assert (args.robot, args.kinematic, args.seed, args.report) == ("iiwa14", True, 4, "r.json")
    assert args.model == "auto"
    assert make_parser().parse_args(["--model", "builtin"]).model == "builtin"
    with pytest.raises(SystemExit):
        make_parser().parse_args(["--model", "meshes"])
    assert robot_names() == ["franka", "franka_lift", "iiwa14", "ur5e"]


def _offline_env(tmp_path) -> dict[str, str]:
    """No MENAGERIE_ROOT, an empty mujoco-menagerie cache, an unreachable download host."""
    env = {k: v for k, v in os.environ.items() if k != "MENAGERIE_ROOT"}
    env["MENAGERIE_CACHE_DIR"] = str(tmp_path / "cache")
    env["MENAGERIE_BASE_URL"] = "http://127.0.0.1:9/assets"
    return env


def test_model_menagerie_without_the_menagerie_is_a_clear_error(tmp_path):
    argv = ["--scenario", PAIR, "--run", "sort_all", "--model", "menagerie"]
    proc = subprocess.run(
        [sys.executable, "-m", "mj_manipulator", *argv],
        capture_output=True,
        text=True,
        timeout=120,
        env=_offline_env(tmp_path),
    )
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Set MENAGERIE_ROOT to a local MuJoCo Menagerie checkout" in proc.stderr
    assert str(tmp_path) not in proc.stderr  # no machine paths in the message


def test_build_robot_passes_the_model_choice(monkeypatch):
    from mj_manipulator.apps import robots

    calls = []

    def with_model(scenario, *, seed=None, model="auto"):
        calls.append(model)

    def without_model(scenario, *, seed=None):
        calls.append("none")

    module = type(sys)("fake_setups")
    module.with_model, module.without_model = with_model, without_model
    monkeypatch.setitem(sys.modules, "fake_setups", module)
    monkeypatch.setitem(robots.ROBOTS, "a", ("A", "fake_setups", "with_model"))
    monkeypatch.setitem(robots.ROBOTS, "b", ("B", "fake_setups", "without_model"))
    robots.build_robot("a", None, model="builtin")
    robots.build_robot("a", None)
    robots.build_robot("b", None, model="auto")  # a builder without model= still works
    assert calls == ["builtin", "auto", "none"]
    with pytest.raises(ValueError, match="takes no model"):
        robots.build_robot("b", None, model="menagerie")


def test_headless_run_writes_a_json_report(tmp_path):
    """Run without the Menagerie: ``auto`` falls back to the built-in models and says so."""
    report = tmp_path / "run.json"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "mj_manipulator",
            "--scenario",
            PAIR,
            "--run",
            "sort_all",
            "--kinematic",
            "--seed",
            "7",
            "--report",
            str(report),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        env=_offline_env(tmp_path),
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    warnings = [line for line in proc.stderr.splitlines() if "robot models:" in line]
    assert len(warnings) == 1 and "built-in (franka_emika_panda)" in warnings[0], proc.stderr
    assert "verified in place: 2/2" in proc.stdout
    assert "wall time" in proc.stdout and "simulated time" in proc.stdout
    data = json.loads(report.read_text())
    assert data["placed"] == data["total"] == 2
    assert all(o["verdict"] == "in_container" for o in data["objects"])
    for o in data["objects"]:
        assert len(o["position"]) == 3 and len(o["quaternion"]) == 4
    (tote,) = data["containers"]
    assert tote["name"] == "yellow_tote_0" and len(tote["inner_size"]) == 3
    assert sorted(tote["contents"]) == sorted(o["name"] for o in data["objects"])


def test_a_broken_scenario_file_is_an_error_not_a_crash(tmp_path, capsys):
    bad = tmp_path / "broken.py"
    bad.write_text("scene = {'objects': {'can': 1}}\nraise RuntimeError('boom')\n")
    assert main(["--scenario", str(bad), "--run", "sort_all"]) == 2
    err = capsys.readouterr().err
    assert "broken.py" in err and "boom" in err


def test_headless_run_prints_a_line_per_placed_object(capsys):
    argv = ["--scenario", PAIR, "--run", "sort_all", "--kinematic", "--seed", "7"]
    argv += ["--model", "builtin"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    lines = [line for line in out.splitlines() if line.startswith("placed ")]
    assert len(lines) == 2, out
    for k, line in enumerate(lines, start=1):
        match = re.fullmatch(r"placed (can_\d+) in yellow_tote_0 \((\d)/2, (\d+\.\d) s\)", line)
        assert match is not None, line
        assert int(match.group(2)) == k
    assert lines[0].split()[1] != lines[1].split()[1]
    assert out.index(lines[-1]) < out.index("verified in place: 2/2")


def test_placement_printer_counts_places_only():
    from mj_manipulator.apps.progress import PlacementPrinter
    from mj_manipulator.skills.primitive_types import PrimitiveResult

    out = io.StringIO()
    now = iter([10.0, 11.23])
    printer = PlacementPrinter(3, out, clock=lambda: next(now))
    printer(PrimitiveResult(True, "pickup", object_name="can_0"))
    printer(PrimitiveResult(True, "place", "can_0", destination="tote_0"))
    printer(PrimitiveResult(False, "place", "can_1", destination="tote_0", reason="no IK"))
    printer(PrimitiveResult(True, "go_home"))
    assert out.getvalue().splitlines() == [
        "placed can_0 in tote_0 (1/3, 1.2 s)",
        "could not place can_1 in tote_0: no IK",
    ]
    with pytest.raises(ValueError, match="total"):
        PlacementPrinter(-1)


@pytest.mark.parametrize("where", ["missing_dir/run.json", "a_dir"])
def test_an_unwritable_report_path_fails_before_anything_is_built(
    tmp_path, capsys, monkeypatch, where
):
    import mj_manipulator.apps.cli as cli

    (tmp_path / "a_dir").mkdir()
    monkeypatch.setattr(cli, "build_robot", lambda *a, **k: pytest.fail("built the robot"))
    argv = ["--scenario", PAIR, "--run", "sort_all", "--report", str(tmp_path / where)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "--report" in err and ("no directory" in err or "is a directory" in err)
    assert not (tmp_path / "missing_dir").exists()


def test_a_writable_report_path_is_left_as_it_was(tmp_path):
    from mj_manipulator.apps.cli import report_path_problem

    assert report_path_problem(str(tmp_path / "new.json")) is None
    assert not (tmp_path / "new.json").exists()


def test_a_scenario_that_calls_sys_exit_is_reported(tmp_path, capsys):
    exits = tmp_path / "exits.py"
    exits.write_text(
        "import sys\n"
        "scene = {'objects': {'can': 1}, 'fixtures': {}}\n\n"
        "def quit_early(robot):\n"
        "    '''Leave the process.'''\n"
        "    sys.exit(3)\n"
    )
    report = tmp_path / "r.json"
    argv = ["--scenario", str(exits), "--run", "quit_early", "--kinematic", "--report", str(report)]
    assert main(argv) == 1
    out = capsys.readouterr().out
    assert "sys.exit(3)" in out
    assert "sys.exit(3)" in json.loads(report.read_text())["error"]

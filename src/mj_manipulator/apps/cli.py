"""``python -m mj_manipulator``: run a scenario headless or open the interactive console."""

from __future__ import annotations

import argparse
import contextlib
import logging
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

from mj_manipulator.apps.progress import PlacementPrinter
from mj_manipulator.apps.robots import ROBOTS, build_robot, robot_names

logger = logging.getLogger(__name__)

__all__ = ["build_robot", "main", "make_parser", "robot_names", "run_scenario"]

#: Bundled robots by CLI name (see :mod:`mj_manipulator.apps.robots`).
_ROBOTS = ROBOTS


def make_parser() -> argparse.ArgumentParser:
    """The command-line parser."""
    parser = argparse.ArgumentParser(
        prog="python -m mj_manipulator",
        description="Run a manipulation scenario on a bundled robot (headless or interactive).",
    )
    parser.add_argument("--robot", default="franka", help=f"one of: {', '.join(robot_names())}")
    parser.add_argument(
        "--model",
        default="auto",
        choices=["auto", "menagerie", "builtin"],
        help="robot models: the MuJoCo Menagerie if available, else built-in (auto), or force one",
    )
    parser.add_argument("--scenario", help="scenario name (see --list-scenarios) or a .py path")
    parser.add_argument("--list-scenarios", action="store_true", help="list scenarios and exit")
    parser.add_argument("--kinematic", action="store_true", help="kinematic mode (no physics)")
    parser.add_argument(
        "--viewer",
        default="none",
        choices=["none", "mujoco", "web"],
        help="mujoco: desktop window (needs a display); web: browser UI (see docs/web-ui.md)",
    )
    parser.add_argument("--port", type=int, default=8080, help="web viewer port (or next free)")
    parser.add_argument(
        "--host", default="127.0.0.1", help="web viewer address (0.0.0.0: every interface)"
    )
    parser.add_argument("--realtime", action="store_true", help="--run at wall-clock speed")
    parser.add_argument(
        "--record-dir", default=".", metavar="DIR", help="folder for web teleop recordings"
    )
    parser.add_argument("--run", metavar="FUNCTION", help="run a scenario function headless")
    parser.add_argument("--seed", type=int, default=None, help="seed for layout and planning")
    parser.add_argument("--report", metavar="PATH", help="write the run summary as JSON")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more logging")
    commands = parser.add_subparsers(dest="command", metavar="{batch}")
    batch = commands.add_parser(
        "batch", help="run many seeds in parallel (process pool or Ray); see docs/batch.md"
    )
    from mj_manipulator.batch.cli import add_batch_arguments

    add_batch_arguments(batch)
    batch.add_argument("-v", "--verbose", action="count", default=0, help="more logging")
    return parser


def _builder_reference(robot_name: str) -> str:
    """``"module:function"`` of a bundled robot's builder (what batch workers call)."""
    if robot_name not in _ROBOTS:
        raise ValueError(f"unknown robot {robot_name!r}; robots: {', '.join(robot_names())}")
    _, module, builder = _ROBOTS[robot_name]
    return f"{module}:{builder}"


def _print_scenarios(out=None) -> None:
    from mj_manipulator.scenarios import list_scenarios

    out = sys.stdout if out is None else out
    infos = list_scenarios()
    if not infos:
        print("no scenarios found", file=out)
    for info in infos:
        print(f"{info.name:<20} {info.description}", file=out)


def _scenario_names() -> list[str]:
    from mj_manipulator.scenarios import list_scenarios

    return [i.name for i in list_scenarios()]


def run_scenario(
    robot_name: str,
    scenario_name: str,
    function: str,
    *,
    physics: bool = True,
    seed: int | None = None,
    viewer: str = "none",
    progress: TextIO | None = None,
    model: str | None = None,
    realtime: bool = False,
    web: Any | None = None,
) -> Any:
    """Build a robot, run one scenario function to the end and judge the result (RunReport).

    ``model`` picks the robot models: ``"auto"``, ``"menagerie"`` or ``"builtin"`` (None:
    the robot builder's default, ``"auto"`` for the bundled robots).

    With ``progress`` (a text stream) a line is printed there as each place finishes, e.g.
    ``placed can_2 in yellow_tote_0 (3/5, 5.2 s)`` (objects placed so far of the scene's
    graspable objects, wall time since the robot was built). ``viewer="web"`` serves the
    run in a browser (``web``: a ``WebViewerConfig``; the address goes to ``progress``);
    ``realtime`` paces the run to wall-clock time.
    """
    from mj_manipulator.scenarios import load_scenario
    from mj_manipulator.skills.run_report import run_function

    scenario = load_scenario(scenario_name)
    if function not in scenario.functions:
        raise ValueError(
            f"scenario {scenario.name!r} has no function {function!r}; "
            f"functions: {', '.join(sorted(scenario.functions)) or '(none)'}"
        )
    t0 = time.perf_counter()
    robot = build_robot(robot_name, scenario, seed=seed, model=model)
    printer = None
    if progress is not None:
        env = robot.env
        total = sum(1 for n in env.active_objects() if env.object_type(n).is_graspable)
        printer = PlacementPrinter(total, progress)
        robot.add_result_listener(printer)
    try:
        return run_function(
            robot,
            scenario,
            function,
            robot_name=robot_name,
            physics=physics,
            viewer=None if viewer == "web" else viewer,
            realtime=realtime,
            started=t0,
            around=(lambda ctx: _web_viewer(ctx, robot, True, web, progress))
            if viewer == "web"
            else None,
        )
    finally:
        if printer is not None:
            robot.remove_result_listener(printer)


def _web_config(args: argparse.Namespace) -> Any:
    from mj_manipulator.apps.web import config_from_args

    return config_from_args(args)


@contextlib.contextmanager
def _web_viewer(ctx: Any, robot: Any, enabled: bool, config: Any, out: TextIO | None):
    """Serve ``ctx`` in a browser for the duration of the block (when ``enabled``)."""
    if not enabled:
        yield None
        return
    from mj_manipulator.apps.web import WebViewer

    with WebViewer(ctx, robot=robot, config=config) as viewer:
        print(f"web viewer: {viewer.url}", file=out or sys.stdout, flush=True)
        yield viewer


def report_path_problem(path: str) -> str | None:
    """Why a JSON report cannot be written to ``path`` (None when it can), found by trying."""
    target = Path(path)
    if target.is_dir():
        return f"--report {path}: is a directory"
    if not target.parent.is_dir():
        return f"--report {path}: no directory {target.parent}"
    existed = target.exists()
    try:
        with target.open("a"):
            pass
    except OSError as exc:
        return f"--report {path}: cannot write there ({exc.strerror or exc})"
    if not existed:
        target.unlink()
    return None


def run_headless(args: argparse.Namespace) -> int:
    """Run ``--run FUNCTION`` of ``--scenario`` to the end; print (and write) the report."""
    try:
        report = run_scenario(
            args.robot,
            args.scenario,
            args.run,
            physics=not args.kinematic,
            seed=args.seed,
            viewer=args.viewer,
            progress=sys.stdout,
            model=args.model,
            realtime=args.realtime,
            web=_web_config(args) if args.viewer == "web" else None,
        )
    except (ValueError, ImportError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(report.to_text())
    if args.report:
        report.write_json(args.report)
        print(f"report written to {args.report}")
    return 1 if report.error else 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the process exit code."""
    parser = make_parser()
    args = parser.parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    if getattr(args, "command", None) == "batch":
        from mj_manipulator.batch.cli import run_batch_command

        return run_batch_command(args, _builder_reference)
    if args.list_scenarios:
        _print_scenarios()
        return 0
    if args.robot not in _ROBOTS:
        print(
            f"error: unknown robot {args.robot!r}; robots: {', '.join(robot_names())}",
            file=sys.stderr,
        )
        return 2
    if args.scenario is not None and args.scenario.endswith(".py"):
        if not Path(args.scenario).is_file():
            print(f"error: no scenario file at {args.scenario}", file=sys.stderr)
            return 2
    elif args.scenario is not None:
        names = _scenario_names()
        if args.scenario not in names:
            print(
                f"error: unknown scenario {args.scenario!r}; scenarios: {', '.join(names)}",
                file=sys.stderr,
            )
            return 2
    if args.run is not None:
        if args.scenario is None:
            print("error: --run needs --scenario", file=sys.stderr)
            return 2
        problem = report_path_problem(args.report) if args.report else None
        if problem is not None:  # before anything is built
            print(f"error: {problem}", file=sys.stderr)
            return 2
        return run_headless(args)
    if args.report:
        print("error: --report needs --run", file=sys.stderr)
        return 2

    from mj_manipulator.apps.console import run_console

    try:
        return run_console(args)
    except (ImportError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2

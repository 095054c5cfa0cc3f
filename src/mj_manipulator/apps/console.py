"""The interactive scenario console: IPython with the robot, context and scenario bound.

The simulation runs on a background loop thread (paced to wall time) while you type, so the
world keeps moving between commands; every command you issue is submitted to that loop.
Ctrl-C during a command E-stops the robot and returns to the prompt; ``bg(fn)`` runs a command
in a worker thread so ``estop()`` can be typed while it moves; a primitive that fails says why
(see :mod:`~mj_manipulator.apps.console_safety`).
"""

from __future__ import annotations

import argparse
import logging
from typing import Any

from mj_manipulator.apps.console_safety import SafeConsole, background, install
from mj_manipulator.apps.scenario_picker import ScenarioPicker, describe_functions

logger = logging.getLogger(__name__)

_BANNER = """mj_manipulator console — robot: {robot}, scenario: {scenario}, mode: {mode}
  robot.pickup(target=None)   robot.place(destination=None)   robot.go_home()
  robot.find_objects()        robot.holding()                 robot.reset(seed=None)
  estop()  clear_estop()  clear_fault()  release()   ctx (the SimContext)
  scenarios()  load(name or number)   bg(fn, *args): run a command in the background (job.result())
  Ctrl-C during a command E-stops the robot; clear_estop() resumes.
{functions}"""


#: Printed by the plain-Python fallback console.
NO_IPYTHON = (
    "(plain Python console: IPython is not installed; for it, "
    '`uv add "mj-manipulator[console]"` or `pip install ipython`)'
)


def _describe(functions: dict[str, Any]) -> str:
    if not functions:
        return f"{ScenarioPicker.listing()}\n  (no scenario loaded: load(name) or load(number))"
    return describe_functions(functions)


def build_namespace(robot: Any, ctx: Any, scenario: Any) -> dict[str, Any]:
    """Names available at the console prompt (``scenarios()`` and ``load()``: the picker)."""
    namespace: dict[str, Any] = {"robot": robot, "ctx": ctx}

    def estop(reason: str = "console E-stop") -> None:
        """Stop all motion now."""
        ctx.estop(reason)

    def clear_estop() -> None:
        """Release the E-stop."""
        ctx.clear_estop()

    def clear_fault() -> None:
        """Clear a latched fault (and its E-stop) once the robot is healthy again."""
        ctx.clear_fault()

    def release() -> None:
        """Open every gripper and forget held objects."""
        for name in robot.arms:
            ctx.arm(name).release()

    picker = ScenarioPicker(robot, ctx, namespace, scenario)

    def scenarios() -> Any:
        """The available scenarios, numbered (a list of names)."""
        return picker.scenarios()

    def load(name: str | int, seed: int | None = None) -> None:
        """Switch to a scenario by name or number: reset the world, bind its functions."""
        picker.load(name, seed=seed)

    namespace.update(estop=estop, clear_estop=clear_estop, clear_fault=clear_fault)
    namespace.update(release=release, bg=background)
    namespace.update(scenarios=scenarios, load=load)
    return namespace


def run_console(args: argparse.Namespace) -> int:
    """Build the robot, start the background loop and open IPython (or a plain REPL)."""
    from mj_manipulator.apps.robots import build_robot
    from mj_manipulator.scenarios import load_scenario

    scenario = load_scenario(args.scenario) if args.scenario else None
    robot = build_robot(args.robot, scenario, seed=args.seed, model=getattr(args, "model", "auto"))
    physics = not args.kinematic
    viewer = getattr(args, "viewer", "none")
    session_viewer = None if viewer == "web" else viewer
    with robot.session(physics=physics, viewer=session_viewer, realtime=True) as ctx:
        ctx.start_background(realtime=True)
        namespace = build_namespace(robot, ctx, scenario)
        functions = scenario.bind(robot) if scenario is not None else {}
        web = _start_web_viewer(args, ctx, robot, functions) if viewer == "web" else None
        if web is not None:
            namespace["viewer"] = web
        banner = _BANNER.format(
            robot=args.robot,
            scenario=scenario.name if scenario else "(none)",
            mode="physics" if physics else "kinematic",
            functions=_describe(functions),
        )
        if web is not None:
            banner += f"\nweb viewer: {web.url}   (viewer: the WebViewer)"
        try:
            from IPython.terminal.embed import InteractiveShellEmbed
        except ImportError:
            banner += f"\n{NO_IPYTHON}"
            SafeConsole(namespace, robot, ctx).interact(banner=banner, exitmsg="")
        else:
            shell = InteractiveShellEmbed(banner1=banner, user_ns=namespace)
            install(shell, robot, ctx)
            shell()
        if web is not None:
            web.close()
        ctx.stop_background()
    return 0


def _start_web_viewer(args: argparse.Namespace, ctx: Any, robot: Any, functions: dict) -> Any:
    """The browser UI of the console session, with the scenario functions as task buttons."""
    from mj_manipulator.apps.web import WebViewer, config_from_args

    return WebViewer(ctx, robot=robot, tasks=functions, config=config_from_args(args)).start()

"""The console's scenario picker: numbered scenarios, ``load(name or number)``, clean switches.

``python -m mj_manipulator`` without ``--scenario`` opens the console with the list::

    scenarios (load(name) or load(number)):
      1. recycling   Sort every can on the worktop into the yellow tote.

``load("recycling")`` or ``load(1)`` applies that scenario's scene and binds its functions
into the console namespace. Switching to another scenario resets the world first: the old
scene's objects are hidden, grasps are released (grippers open), the robot goes home, and
the old scenario's functions leave the namespace.
"""

from __future__ import annotations

import inspect
import logging
from collections.abc import Callable, MutableMapping
from typing import Any

logger = logging.getLogger(__name__)

__all__ = ["ScenarioList", "ScenarioPicker", "describe_functions"]


def describe_functions(functions: dict[str, Any]) -> str:
    """One line per bound scenario function: its name and the first line of its docstring."""
    lines = []
    for name, fn in sorted(functions.items()):
        doc = (inspect.getdoc(getattr(fn, "func", fn)) or "").split("\n")[0]
        lines.append(f"  {name}()  {doc}")
    return "scenario functions:\n" + "\n".join(lines)


class ScenarioList(list):
    """Scenario names (a list) that show as the numbered picker at the prompt."""

    def __init__(self, names: list[str], descriptions: list[str]) -> None:
        super().__init__(names)
        self.descriptions = list(descriptions)

    def __repr__(self) -> str:
        if not self:
            return "no scenarios found"
        width = max(len(n) for n in self)
        lines = ["scenarios (load(name) or load(number)):"]
        for k, (name, text) in enumerate(zip(self, self.descriptions, strict=True), start=1):
            lines.append(f"  {k}. {name:<{width}}  {text}")
        return "\n".join(lines)

    __str__ = __repr__

    def _repr_pretty_(self, printer: Any, cycle: bool) -> None:
        printer.text(repr(self))


class ScenarioPicker:
    """Loads scenarios into a console ``namespace`` for ``robot`` running in ``ctx``."""

    def __init__(
        self,
        robot: Any,
        ctx: Any,
        namespace: MutableMapping[str, Any],
        scenario: Any | None = None,
        out: Callable[[str], None] = print,
    ) -> None:
        self.robot = robot
        self.ctx = ctx
        self.namespace = namespace
        self.out = out
        self.scenario = scenario
        self._bound: dict[str, Any] = {}
        if scenario is not None:
            self._bind(scenario)

    @staticmethod
    def scenarios() -> ScenarioList:
        """The available scenarios, in picker order."""
        from mj_manipulator.scenarios import list_scenarios

        infos = list_scenarios()
        return ScenarioList([i.name for i in infos], [i.description for i in infos])

    @staticmethod
    def listing() -> str:
        """The numbered list of scenarios, as the console shows it."""
        return repr(ScenarioPicker.scenarios())

    def resolve(self, choice: Any) -> str:
        """The scenario name for a name, a picker number (from 1) or a ``.py`` path."""
        if isinstance(choice, bool):
            raise TypeError("load() takes a scenario name or its number in scenarios()")
        if isinstance(choice, int):
            names = self.scenarios()
            if not 1 <= choice <= len(names):
                raise ValueError(f"no scenario number {choice}; choose 1 to {len(names)}")
            return names[choice - 1]
        if not isinstance(choice, str):
            raise TypeError(f"load() takes a scenario name or number, got {choice!r}")
        return choice

    def load(self, choice: Any, seed: int | None = None) -> Any:
        """Switch to a scenario (name or number): reset the world, apply it, bind its functions."""
        from mj_manipulator.scenarios import load_scenario

        new = load_scenario(self.resolve(choice))  # errors here leave the old scenario intact
        with self.ctx.paused():  # the background loop must not tick while the scene is rebuilt
            self._release_grasps()
            self.robot.reset(new, seed=seed)
        web = self.namespace.get("viewer")  # the browser UI, with --viewer web
        if web is not None:
            for task in self._bound:
                web.remove_task(task)
        self._unbind()
        self.scenario = new
        functions = self._bind(new)
        if web is not None:
            for task, function in functions.items():
                web.add_task(task, function)
        self.out(f"loaded {new.name}: {new.description}")
        self.out(describe_functions(functions))
        return new

    # ------------------------------------------------------------------ helpers
    def _release_grasps(self) -> None:
        """Forget what every arm held (the reset opens the grippers and homes the robot)."""
        for verifier in getattr(self.ctx, "verifiers", {}).values():
            verifier.mark_released()

    def _bind(self, scenario: Any) -> dict[str, Any]:
        functions = scenario.bind(self.robot)
        self.namespace.update(functions)
        self._bound = dict(functions)
        return functions

    def _unbind(self) -> None:
        """Remove the functions of the previous scenario (unless the user rebound the name)."""
        for name, function in self._bound.items():
            if self.namespace.get(name) is function:
                del self.namespace[name]
        self._bound = {}

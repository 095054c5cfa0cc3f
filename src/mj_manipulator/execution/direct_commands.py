"""Joint targets set directly rather than by a task: validated, then gated by the E-stop.

``set_target``, ``step(targets)`` and ``step_cartesian`` of a context come through here.
Every value is checked on the calling thread (finite, the arm's dof, inside its joint limits)
before anything is applied; the E-stop check and the write happen together on the loop, so
an E-stop engaged from another thread can never be overtaken by a target set just before.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from mj_manipulator.execution.commanded import JointCommands
from mj_manipulator.execution.estop import EStop
from mj_manipulator.execution.loop_thread import LoopThread


class DirectCommands:
    """Validated, E-stop-gated joint targets of the arms and entities of one loop.

    ``tolerance()`` gives how far (rad or m) a target may lie outside the joint limits.
    """

    def __init__(
        self, commands: JointCommands, estop: EStop, loop: LoopThread, tolerance: Any
    ) -> None:
        self._commands = commands
        self._estop = estop
        self._loop = loop
        self._tolerance = tolerance

    def set(self, name: str, q: Any, qd: Any, what: str) -> None:
        """Set the target of ``name`` to ``(q, qd)``; ``what`` names the command in refusals."""
        self._commands[name]  # a TypeError/ValueError for a name that is no arm or entity
        self.set_many({name: (q, qd)}, what, lambda n: "q")

    def set_many(
        self, targets: Mapping[str, tuple[Any, Any]], what: str, label: Any = None
    ) -> None:
        """Validate every ``name -> (q, qd)`` first, then set them all on the loop.

        ``label(name)`` names each value in error messages (default ``targets[name]``).
        """
        label = label or (lambda n: f"targets[{n!r}]")
        tol = float(self._tolerance())
        checked = {
            name: self._commands[name].validate(q, qd, label(name), tol)
            for name, (q, qd) in targets.items()
        }
        if checked:
            self._loop.call(lambda: self._apply(checked, what))

    def _apply(self, checked: dict[str, tuple[np.ndarray, np.ndarray]], what: str) -> None:
        self._estop.check(what)
        for name, (q, qd) in checked.items():
            self._commands.set(name, q, qd)

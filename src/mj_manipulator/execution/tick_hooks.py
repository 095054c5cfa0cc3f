"""Callbacks run at the end of every tick (recorders, monitors); a failing one is removed."""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

logger = logging.getLogger(__name__)


class TickHooks:
    """An ordered list of ``hook(ctx)`` callbacks; one that raises is logged and dropped."""

    def __init__(self) -> None:
        self._hooks: list[Callable[[Any], None]] = []

    def add(self, hook: Callable[[Any], None]) -> None:
        """Call ``hook`` after every tick from now on."""
        self._hooks.append(hook)

    def remove(self, hook: Callable[[Any], None]) -> None:
        """Stop calling ``hook`` (nothing happens if it is not registered)."""
        if hook in self._hooks:
            self._hooks.remove(hook)

    def run(self, ctx: Any) -> None:
        """Call every hook with ``ctx``."""
        for hook in list(self._hooks):
            try:
                hook(ctx)
            except Exception:
                logger.exception("tick hook %r failed; removing it", hook)
                self._hooks.remove(hook)

"""E-stop state: a thread-safe latch with the reason it was engaged."""

from __future__ import annotations

import threading


class EStop:
    """Engaged from any thread; stays engaged (and remembers why) until cleared."""

    def __init__(self) -> None:
        self._engaged = threading.Event()
        self.reason = ""

    @property
    def engaged(self) -> bool:
        """True while the E-stop is engaged."""
        return self._engaged.is_set()

    def engage(self, reason: str) -> None:
        """Latch the E-stop with ``reason``."""
        self.reason = reason
        self._engaged.set()

    def clear(self) -> None:
        """Release the E-stop and forget its reason."""
        self._engaged.clear()
        self.reason = ""

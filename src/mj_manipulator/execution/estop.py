"""E-stop and fault latches: thread-safe, each remembering why it was engaged.

A *fault* (a hardware driver that raised, returned NaN or frozen readings, overran its cycle,
or a loop tick that raised) engages the E-stop as well, so every check of ``is_estopped``
stops for it too; it stays latched until it is cleared explicitly, and the E-stop cannot be
released while it is.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

from mj_manipulator.core.results import CommandRefusedError, ExecutionStatus


@dataclass(frozen=True)
class Fault:
    """A latched fault: where it was detected, what happened, and when (context time)."""

    source: str
    message: str
    time: float = 0.0
    #: Hold at the last commanded position instead of the last measured one (the readings
    #: themselves are not trusted, e.g. frozen).
    hold_at_command: bool = False

    def __str__(self) -> str:
        return f"{self.source}: {self.message}"


class EStop:
    """Engaged from any thread; stays engaged (and remembers why) until cleared.

    ``generation`` counts engagements, so the loop can tell a new E-stop from the one it
    already enforced.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._engaged = threading.Event()
        self.reason = ""
        self.generation = 0
        self.fault: Fault | None = None

    @property
    def engaged(self) -> bool:
        """True while the E-stop is engaged."""
        return self._engaged.is_set()

    @property
    def status(self) -> ExecutionStatus:
        """``FAULT`` while a fault is latched, else ``ESTOPPED``."""
        return ExecutionStatus.FAULT if self.fault is not None else ExecutionStatus.ESTOPPED

    def engage(self, reason: str) -> None:
        """Latch the E-stop with ``reason`` (a repeated engage keeps the first reason)."""
        with self._lock:
            if not self._engaged.is_set():
                self.reason = reason
            self.generation += 1
            self._engaged.set()

    def latch_fault(self, fault: Fault) -> bool:
        """Latch ``fault`` and engage the E-stop for it; False when a fault is already latched."""
        with self._lock:
            if self.fault is not None:
                return False
            self.fault = fault
            self.reason = f"fault: {fault}"
            self.generation += 1
            self._engaged.set()
            return True

    def clear(self) -> None:
        """Release the E-stop and forget its reason; refused while a fault is latched."""
        with self._lock:
            if self.fault is not None:
                raise RuntimeError(
                    f"a fault is latched ({self.fault}); call clear_fault() to release it"
                )
            self._engaged.clear()
            self.reason = ""

    def clear_fault(self) -> None:
        """Forget the latched fault and release the E-stop it engaged."""
        with self._lock:
            self.fault = None
            self._engaged.clear()
            self.reason = ""

    def refusal(self) -> str:
        """Why commands are refused right now."""
        if self.fault is not None:
            return f"fault latched ({self.fault}); call clear_fault()"
        return f"E-stop engaged ({self.reason}); call clear_estop()"

    def check(self, what: str) -> None:
        """Raise CommandRefusedError naming ``what`` while the E-stop is engaged."""
        if self._engaged.is_set():
            raise CommandRefusedError(f"{what} refused: {self.refusal()}", self.status)

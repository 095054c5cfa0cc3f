"""Who commands each arm: an ownership registry ordered idle < trajectory < teleop < gripper."""

from __future__ import annotations

import enum
import threading
from collections.abc import Callable
from dataclasses import dataclass


class OwnerLevel(enum.IntEnum):
    """Priority of a controller over an arm; higher levels preempt lower ones."""

    IDLE = 0
    TRAJECTORY = 1
    TELEOP = 2
    GRIPPER = 3


@dataclass
class Ownership:
    """The current owner of one arm."""

    level: OwnerLevel
    token: object
    on_preempt: Callable[[], None] | None = None


class OwnershipRegistry:
    """Thread-safe arbitration of arms between controllers.

    ``acquire`` succeeds when the arm is idle, already owned by the same token, or owned at a
    lower level (the previous owner's ``on_preempt`` callback then runs). It fails when a
    controller at the same or a higher level owns the arm.
    """

    def __init__(self, names: list[str] | tuple[str, ...] = ()) -> None:
        self._lock = threading.Lock()
        self._owners: dict[str, Ownership | None] = {n: None for n in names}

    def add(self, name: str) -> None:
        """Register an arm or entity name (idle)."""
        with self._lock:
            self._owners.setdefault(name, None)

    def _check(self, name: str) -> None:
        if not isinstance(name, str) or name not in self._owners:
            raise ValueError(f"unknown arm {name!r}; known: {sorted(self._owners)}")

    def acquire(
        self,
        name: str,
        level: int,
        token: object,
        on_preempt: Callable[[], None] | None = None,
    ) -> bool:
        """Try to take ``name`` at ``level`` (an ``OwnerLevel``) for ``token``; True on success."""
        preempted = None
        with self._lock:
            self._check(name)
            current = self._owners[name]
            if current is not None and current.token is not token and current.level >= level:
                return False
            if current is not None and current.token is not token:
                preempted = current.on_preempt
            self._owners[name] = Ownership(OwnerLevel(level), token, on_preempt)
        if preempted is not None:
            preempted()
        return True

    def release(self, name: str, token: object) -> None:
        """Give ``name`` back if ``token`` still owns it."""
        with self._lock:
            self._check(name)
            current = self._owners[name]
            if current is not None and current.token is token:
                self._owners[name] = None

    def owner(self, name: str) -> Ownership | None:
        """Current ownership record of ``name`` (None when idle)."""
        with self._lock:
            self._check(name)
            return self._owners[name]

    def level(self, name: str) -> OwnerLevel:
        """Current owner level of ``name`` (IDLE when nobody owns it)."""
        owner = self.owner(name)
        return OwnerLevel.IDLE if owner is None else owner.level

    def release_all(self) -> None:
        """Forget every owner (used by E-stop)."""
        with self._lock:
            for name in self._owners:
                self._owners[name] = None

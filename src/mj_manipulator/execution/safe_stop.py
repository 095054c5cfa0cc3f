"""Enforcing the E-stop on the loop: end every task, hold every joint, free every arm.

The E-stop latch (:mod:`~mj_manipulator.execution.estop`) can be engaged from any thread;
:class:`SafeStop` is what the loop does about it, once per new engagement and then every
tick while it stays engaged: tasks end (``ESTOPPED``, or ``FAULT`` while a fault is latched),
every arm and entity holds at its measured position with zero velocity (at its last command
when the fault says the measurement is not trusted), and the ownership of every arm is
released, so no controller keeps a stale claim (or a stale velocity target) across the stop.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable

from mj_manipulator.core.results import ExecutionStatus
from mj_manipulator.execution.commanded import JointCommands
from mj_manipulator.execution.estop import EStop, Fault
from mj_manipulator.execution.loop_thread import LoopThread
from mj_manipulator.execution.ownership import OwnershipRegistry
from mj_manipulator.execution.scheduler import TaskScheduler

logger = logging.getLogger(__name__)


def hold_joints(commanded: JointCommands, estop: EStop, names: Iterable[str] | None = None) -> None:
    """Hold ``names`` (default: all) at rest where they are measured to be, or at their last
    command while a latched fault says the readings are stale."""
    fault = estop.fault
    if fault is not None and fault.hold_at_command:
        commanded.hold_targets(names)
    else:
        commanded.hold(names)


class SafeStop:
    """Applies the E-stop of one loop to its tasks, joint targets and arm ownership.

    ``send_hold()`` sends the current (hold) targets to the executors; it runs at once when
    the E-stop is engaged while nobody ticks, so a robot is stopped without waiting for a tick.
    """

    def __init__(
        self,
        estop: EStop,
        scheduler: TaskScheduler,
        commanded: JointCommands,
        ownership: OwnershipRegistry,
        loop: LoopThread,
        send_hold: Callable[[], None],
    ) -> None:
        self._estop = estop
        self._scheduler = scheduler
        self._commanded = commanded
        self._ownership = ownership
        self._loop = loop
        self._send_hold = send_hold
        self._held_generation = 0

    def engage(self, reason: str) -> None:
        """Latch the E-stop (any thread), cancel every task and stop now if nobody ticks."""
        self._estop.engage(reason)
        self._scheduler.cancel_all(self._estop.status, reason)
        logger.warning("E-stop engaged: %s", reason)
        self.enforce_now()

    def latch(self, fault: Fault) -> None:
        """Latch ``fault`` (the first one wins) and stop for it."""
        if self._estop.latch_fault(fault):
            self._scheduler.cancel_all(ExecutionStatus.FAULT, f"fault: {fault}")
            logger.error("fault latched: %s", fault)
            self.enforce_now()

    def enforce_now(self) -> None:
        """Enforce at once when nobody is ticking (a running tick enforces it itself)."""
        lock = self._loop.tick_lock
        if self._loop.ticking or not lock.acquire(blocking=False):
            return
        try:
            if not self._loop.ticking:
                self.enforce()
                self._send_hold()
        finally:
            lock.release()

    def enforce(self) -> bool:
        """On the loop: stop everything while the E-stop is engaged; True when it is."""
        estop = self._estop
        if not estop.engaged:
            return False
        self._scheduler.finish_all(estop.status, estop.reason or "E-stop")
        generation = estop.generation
        if generation != self._held_generation:
            self._held_generation = generation
            hold_joints(self._commanded, estop)
            self._ownership.release_all()
            logger.debug("E-stop enforced (generation %d): %s", generation, estop.reason)
        return True

"""The checked link to a robot driver: every call guarded, every reading validated.

A :class:`~mj_manipulator.execution.hardware.HardwareContext` talks to its driver only
through :class:`DriverLink`. Each call that raises, takes longer than ``cycle_timeout``
(an overrun) or returns something unusable (NaN, the wrong shape, not an array) becomes a
:class:`~mj_manipulator.execution.estop.Fault` handed to ``on_fault``; so do a driver that
reports itself disconnected and joint readings that stay bit-for-bit frozen while the
command moves on (the robot moves, its measurement does not show it). Invalid readings are
never written anywhere: the caller keeps the last valid one. No command with NaN or inf is
ever sent. Once a fault is latched the link keeps talking to the driver (it is what sends
the hold) but stops reporting further failures until :meth:`DriverLink.reset`.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from mj_manipulator.core import validation as check
from mj_manipulator.core.validation import real_array
from mj_manipulator.execution.estop import Fault

logger = logging.getLogger(__name__)

_FAILED = object()


@dataclass
class HardwareFaultConfig:
    """When a hardware context declares a fault."""

    #: Longest a single driver call (send, read, wait for the cycle) may take (s).
    cycle_timeout: float = 0.5
    #: Cycles of bit-identical joint readings, while the command moves, that mean frozen.
    frozen_cycles: int = 25
    #: How far (rad or m) the command must move during those cycles to count as moving.
    frozen_motion: float = 0.01

    def __post_init__(self) -> None:
        self.cycle_timeout = check.positive(self.cycle_timeout, "cycle_timeout")
        self.frozen_cycles = check.integer(self.frozen_cycles, "frozen_cycles", minimum=2)
        self.frozen_motion = check.positive(self.frozen_motion, "frozen_motion")


@dataclass
class _Freshness:
    """Frozen-reading detector of one arm or entity."""

    last: np.ndarray | None = None
    same: int = 0
    command_ref: np.ndarray | None = None


@dataclass
class DriverLink:
    """Guarded calls to ``driver``; ``on_fault(fault)`` latches, ``clock()`` gives the time."""

    driver: Any
    on_fault: Callable[[Fault], None]
    clock: Callable[[], float]
    config: HardwareFaultConfig = field(default_factory=HardwareFaultConfig)
    faulted: bool = False
    _fresh: dict[str, _Freshness] = field(default_factory=dict)

    # ------------------------------------------------------------------ faults
    def fault(self, source: str, message: str, *, hold_at_command: bool = False) -> None:
        """Report a fault (only the first until :meth:`reset`)."""
        if self.faulted:
            logger.debug("driver %s (already faulted): %s", source, message)
            return
        self.faulted = True
        self.on_fault(Fault(source, message, self.clock(), hold_at_command))

    def reset(self) -> None:
        """Forget the fault and the frozen-reading history (after the fault was cleared)."""
        self.faulted = False
        self._fresh.clear()

    def _call(self, source: str, fn: Callable[..., Any], *args: Any) -> Any:
        """``fn(*args)``, or ``_FAILED`` after reporting why it is a fault."""
        start = time.perf_counter()
        try:
            value = fn(*args)
        except Exception as exc:
            self.fault(source, f"raised {type(exc).__name__}: {exc}")
            return _FAILED
        elapsed = time.perf_counter() - start
        if elapsed > self.config.cycle_timeout:
            self.fault(
                source,
                f"took {elapsed:.3f} s, over the cycle_timeout of {self.config.cycle_timeout} s"
                " (cycle overrun)",
            )
        return value

    # ------------------------------------------------------------------ calls
    def send(self, name: str, q: np.ndarray, qd: np.ndarray) -> None:
        """Send a joint command; a non-finite one is never sent (a fault instead)."""
        if not (np.isfinite(q).all() and np.isfinite(qd).all()):
            self.fault(f"send_joint_command({name!r})", "refused to send a NaN or inf command")
            return
        self._call(f"send_joint_command({name!r})", self.driver.send_joint_command, name, q, qd)

    def wait_for_cycle(self, dt: float) -> None:
        """Wait for the robot's next cycle; a disconnected driver is a fault."""
        self._call("wait_for_cycle", self.driver.wait_for_cycle, dt)
        if not self.connected():
            self.fault("driver", "reports it is disconnected")

    def connected(self) -> bool:
        """The driver's ``connected`` flag (or method); True when it has none."""
        flag = getattr(self.driver, "connected", True)
        try:
            return bool(flag() if callable(flag) else flag)
        except Exception:
            return False

    def read_joints(self, name: str, dof: int) -> tuple[np.ndarray, np.ndarray] | None:
        """Validated (q, qd) of one arm or entity, or None (a fault was reported)."""
        source = f"read_joint_state({name!r})"
        reading = self._call(source, self.driver.read_joint_state, name)
        if reading is _FAILED:
            return None
        problem, q, qd = _joint_reading(reading, dof)
        if problem is not None:
            self.fault(source, problem)
            return None
        return q, qd

    def check_fresh(self, name: str, q: np.ndarray, command: np.ndarray) -> None:
        """Fault when readings stay identical while the command moves by ``frozen_motion``."""
        state = self._fresh.setdefault(name, _Freshness())
        if (
            state.last is not None
            and state.command_ref is not None
            and np.array_equal(q, state.last)
        ):
            state.same += 1
            moved = float(np.max(np.abs(command - state.command_ref), initial=0.0))
            if state.same >= self.config.frozen_cycles and moved > self.config.frozen_motion:
                self.fault(
                    f"read_joint_state({name!r})",
                    f"readings frozen for {state.same} cycles while the command moved "
                    f"{moved:.3g} away",
                    hold_at_command=True,
                )
        else:
            state.same = 0
            state.command_ref = np.array(command, dtype=float)
        state.last = q.copy()

    def read_gripper(self, name: str) -> Any | None:
        """The gripper reading (finite position), or None (a fault was reported)."""
        source = f"read_gripper({name!r})"
        reading = self._call(source, self.driver.read_gripper, name)
        if reading is _FAILED:
            return None
        position = getattr(reading, "position", None)
        try:
            ok = position is not None and np.isfinite(float(position))
        except (TypeError, ValueError):
            ok = False
        if not ok:
            self.fault(source, f"returned an unusable gripper position {position!r}")
            return None
        return reading

    def command_gripper(self, name: str, fraction: float) -> bool:
        """Command the gripper; False when that failed (a fault was reported)."""
        return (
            self._call(f"command_gripper({name!r})", self.driver.command_gripper, name, fraction)
            is not _FAILED
        )

    def read_wrench(self, name: str) -> np.ndarray:
        """A finite wrench; RuntimeError (after reporting a fault) when there is none."""
        source = f"read_wrench({name!r})"
        wrench = self._call(source, self.driver.read_wrench, name)
        if wrench is not _FAILED and wrench is not None:
            arr = np.asarray(wrench, dtype=float).reshape(-1)
            if arr.shape == (6,) and np.isfinite(arr).all():
                return arr
            self.fault(source, f"returned an unusable wrench {wrench!r}")
        raise RuntimeError(f"{source}: no valid wrench (hardware fault)")

    def read_object_poses(self) -> dict[str, np.ndarray] | None:
        """Perceived object poses (finite 4x4 only), or None without perception or on a fault."""
        perceive = getattr(self.driver, "read_object_poses", None)
        if perceive is None:
            return None
        poses = self._call("read_object_poses", perceive)
        if poses is _FAILED:
            return None
        out = {}
        for obj, pose in dict(poses).items():
            arr = np.asarray(pose, dtype=float)
            if arr.shape == (4, 4) and np.isfinite(arr).all():
                out[obj] = arr
            else:
                logger.warning("read_object_poses: dropping an unusable pose of %r", obj)
        return out

    def probe(self, dofs: dict[str, int]) -> str | None:
        """Why the driver is not healthy right now (None when every joint reads well)."""
        if not self.connected():
            return "the driver reports it is disconnected"
        for name, dof in dofs.items():
            try:
                reading = self.driver.read_joint_state(name)
            except Exception as exc:
                return f"read_joint_state({name!r}) raised {type(exc).__name__}: {exc}"
            problem, _, _ = _joint_reading(reading, dof)
            if problem is not None:
                return f"read_joint_state({name!r}) {problem}"
        return None


def _joint_reading(reading: Any, dof: int) -> tuple[str | None, np.ndarray, np.ndarray]:
    """(problem or None, q, qd) of a driver's joint reading."""
    empty = np.zeros(0)
    try:
        q_raw, qd_raw = reading
        q = real_array(q_raw, "positions", finite=False)
        qd = real_array(qd_raw, "velocities", finite=False)
    except (TypeError, ValueError) as exc:
        return f"returned an unusable reading ({exc})", empty, empty
    for label, arr in (("positions", q), ("velocities", qd)):
        if arr.shape != (dof,):
            return f"returned {label} of shape {arr.shape}, expected ({dof},)", empty, empty
        if not np.isfinite(arr).all():
            return f"returned NaN or inf {label}", empty, empty
    return None, q.copy(), qd.copy()

"""The loop side of the browser view: a tick hook that copies poses into a preallocated buffer.

The simulation loop must not slow down for a viewer, so its share of the work is a few
``np.copyto`` calls: at most ``rate_hz`` times a second (wall clock) the hook copies body
positions and orientations, ``qpos`` and (when asked) contact points under a short lock.
The viewer's own thread takes a :class:`PoseSnapshot` from the buffer and does everything
else (diffing, messages, kinematics) there.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

#: Contact points kept per copy (the rest are dropped from the view, never from the sim).
MAX_CONTACTS = 256


@dataclass
class PoseSnapshot:
    """A consistent copy of the simulation's poses at one tick."""

    version: int
    sim_time: float
    xpos: np.ndarray  # (nbody, 3) world positions
    xquat: np.ndarray  # (nbody, 4) world orientations (w, x, y, z)
    qpos: np.ndarray  # (nq,)
    contacts: np.ndarray  # (ncontact, 3) contact positions (empty unless requested)


class PoseBuffer:
    """Poses copied from ``MjData`` by the loop thread and read by the viewer thread.

    Call :meth:`capture` from the thread that owns the simulation (it is the tick hook);
    :meth:`snapshot` may be called from any thread and returns copies.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        *,
        rate_hz: float = 60.0,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        if not rate_hz > 0:
            raise ValueError(f"rate_hz must be > 0, got {rate_hz}")
        self._lock = threading.Lock()
        self._xpos = np.zeros((model.nbody, 3))
        self._xquat = np.zeros((model.nbody, 4))
        self._xquat[:, 0] = 1.0
        self._qpos = np.zeros(model.nq)
        self._contacts = np.zeros((MAX_CONTACTS, 3))
        self._ncontacts = 0
        self._version = 0
        self._sim_time = 0.0
        self._period = 1.0 / float(rate_hz)
        self._clock = clock
        self._next_copy = -np.inf
        self.copy_contacts = False
        self.copies = 0

    @property
    def version(self) -> int:
        """Number of copies taken so far (a snapshot with a new version has new poses)."""
        return self._version

    def capture(self, data: mujoco.MjData) -> None:
        """Copy the poses of ``data`` now (on the thread that owns the simulation)."""
        with self._lock:
            np.copyto(self._xpos, data.xpos)
            np.copyto(self._xquat, data.xquat)
            np.copyto(self._qpos, data.qpos)
            n = 0
            if self.copy_contacts:
                n = min(int(data.ncon), MAX_CONTACTS)
                if n:
                    np.copyto(self._contacts[:n], data.contact.pos[:n])
            self._ncontacts = n
            self._sim_time = float(data.time)
            self._version += 1
        self.copies += 1

    def tick_hook(self, ctx: Any) -> None:
        """SimContext tick hook: copy at most ``rate_hz`` times a second of wall time."""
        now = self._clock()
        if now < self._next_copy:
            return
        self._next_copy = now + self._period
        self.capture(ctx.data)

    def snapshot(self) -> PoseSnapshot:
        """Copies of the latest poses (any thread)."""
        with self._lock:
            return PoseSnapshot(
                version=self._version,
                sim_time=self._sim_time,
                xpos=self._xpos.copy(),
                xquat=self._xquat.copy(),
                qpos=self._qpos.copy(),
                contacts=self._contacts[: self._ncontacts].copy(),
            )

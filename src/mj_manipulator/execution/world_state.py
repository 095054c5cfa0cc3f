"""The simulated world apart from the commanded joints: physics steps per tick, saved states,
keyframes, and settling free objects.

The functions that change ``MjData`` run on the loop (the context calls them through its
thread hand-off) and leave its derived quantities up to date.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable
from typing import Any

import mujoco
import numpy as np

from mj_manipulator.core import validation as check
from mj_manipulator.core.free_joints import free_qpos_adr

logger = logging.getLogger(__name__)

#: Longest settling one call simulates (s).
MAX_SETTLE_SECONDS = 3600.0

#: The part of the state a reset restores: everything the integrator advances.
STATE_SPEC = int(mujoco.mjtState.mjSTATE_INTEGRATION)


def substeps_per_tick(model: mujoco.MjModel, control_dt: float) -> int:
    """Physics steps per control period (warns when ``control_dt`` is not a multiple)."""
    steps = control_dt / model.opt.timestep
    substeps = max(1, round(steps))
    if abs(steps - substeps) > 1e-6:
        logger.warning(
            "control_dt %.4f is not a multiple of timestep %.4f; using %d substeps",
            control_dt,
            model.opt.timestep,
            substeps,
        )
    return substeps


def get_state(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """The integration state of ``data`` (time, qpos, qvel, act, ...) as a flat array."""
    state = np.empty(mujoco.mj_stateSize(model, STATE_SPEC))
    mujoco.mj_getState(model, data, state, STATE_SPEC)
    return state


def set_state(model: mujoco.MjModel, data: mujoco.MjData, state: np.ndarray) -> None:
    """Restore a state from :func:`get_state` and recompute the derived quantities."""
    mujoco.mj_setState(model, data, state, STATE_SPEC)
    mujoco.mj_forward(model, data)


def keyframe_id(model: mujoco.MjModel, name: str) -> int:
    """Id of the keyframe ``name``; a ValueError lists the keyframes when there is none."""
    if not isinstance(name, str):
        raise TypeError(f"name must be a keyframe name (str), got {name!r}")
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, name)
    if key < 0:
        names = [model.key(i).name for i in range(model.nkey)]
        raise ValueError(f"no keyframe named {name!r}; keyframes: {names}")
    return key


def reset_to_keyframe(model: mujoco.MjModel, data: mujoco.MjData, key: int) -> None:
    """Reset ``data`` to keyframe ``key`` and recompute the derived quantities."""
    mujoco.mj_resetDataKeyframe(model, data, key)
    mujoco.mj_forward(model, data)


def pinned_indices(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """(qpos, qvel) addresses of every joint that is not a free joint."""
    qpos, qvel = [], []
    for j in range(model.njnt):
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
            continue
        qpos.append(int(model.jnt_qposadr[j]))
        qvel.append(int(model.jnt_dofadr[j]))
    return np.asarray(qpos, dtype=int), np.asarray(qvel, dtype=int)


def settle_free_objects(
    model: mujoco.MjModel, data: mujoco.MjData, seconds: float, held: Iterable[str] = ()
) -> None:
    """Step physics for ``seconds`` with every joint and the ``held`` objects pinned.

    Only the other free bodies move: a released object falls and comes to rest where
    physics puts it, while the robot and what it still holds stay exactly where they are.
    """
    qpos_pin, qvel_pin = pinned_indices(model)
    pinned_q = data.qpos[qpos_pin].copy()
    held_q = {}
    for obj in set(held):
        adr = free_qpos_adr(model, obj)
        if adr is not None:
            held_q[adr] = data.qpos[adr : adr + 7].copy()
    n = max(1, round(seconds / model.opt.timestep))
    for _ in range(n):
        mujoco.mj_step(model, data)
        data.qpos[qpos_pin] = pinned_q
        data.qvel[qvel_pin] = 0.0
        for adr, q in held_q.items():
            data.qpos[adr : adr + 7] = q
    mujoco.mj_forward(model, data)


class WorldResets:
    """Resets and settling of one context's world, each run through ``call`` on its loop.

    ``hold`` makes every commanded joint hold where the reset left it.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        call: Callable[[Callable[[], None]], Any],
        hold: Callable[[], None],
    ) -> None:
        self.model = model
        self.data = data
        self._call = call
        self._hold = hold
        self.initial_state: np.ndarray | None = None

    def capture(self) -> None:
        """Remember the current state as the one :meth:`reset` restores."""
        self.initial_state = get_state(self.model, self.data)

    def reset(self) -> None:
        """Restore the captured state and hold there."""
        if self.initial_state is None:
            raise RuntimeError("reset_state() needs the context to be entered first")
        state = self.initial_state

        def _reset() -> None:
            set_state(self.model, self.data, state)
            self._hold()

        self._call(_reset)

    def reset_to_keyframe(self, name: str) -> None:
        """Reset to the keyframe ``name`` and hold there."""
        key = keyframe_id(self.model, name)

        def _reset() -> None:
            reset_to_keyframe(self.model, self.data, key)
            self._hold()

        self._call(_reset)

    def settle(self, seconds: float, held: Callable[[], Iterable[str]]) -> None:
        """Settle free objects for ``seconds``; ``held()`` names the objects to keep in place."""
        seconds = check.non_negative(seconds, "seconds")
        if seconds > MAX_SETTLE_SECONDS:
            raise ValueError(f"seconds must be <= {MAX_SETTLE_SECONDS}, got {seconds}")
        self._call(lambda: settle_free_objects(self.model, self.data, seconds, held()))

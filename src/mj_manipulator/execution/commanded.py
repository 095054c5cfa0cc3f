"""The joints the loop commands: one record per arm or entity, with its target and executor."""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from mj_manipulator.core.validation import real_array
from mj_manipulator.execution.executor import JointExecutor, KinematicExecutor, PhysicsExecutor


@dataclass
class Commanded:
    """One arm or entity the loop commands every tick, and its current target."""

    name: str
    qpos_indices: np.ndarray
    qvel_indices: np.ndarray
    actuator_ids: np.ndarray
    executor: JointExecutor
    target_q: np.ndarray
    target_qd: np.ndarray
    source: Any = None
    #: Joint position limits a target must respect (-inf/inf where unlimited).
    lower: np.ndarray | None = None
    upper: np.ndarray | None = None
    #: Joint speed limits (None when the item has no ``config.kinematic_limits``).
    velocity_limits: np.ndarray | None = None

    @property
    def dof(self) -> int:
        """Number of commanded joints."""
        return len(self.qpos_indices)

    def hold_here(self, data: mujoco.MjData) -> None:
        """Make the current joint positions the target, at rest."""
        self.target_q = data.qpos[self.qpos_indices].copy()
        self.target_qd = np.zeros_like(self.target_q)

    def hold_target(self) -> None:
        """Keep the current target position, at rest (when the measurement is not trusted)."""
        self.target_qd = np.zeros_like(self.target_q)

    def validate(
        self, q: Any, qd: Any = None, name: str = "q", tolerance: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(q, qd)`` as finite float vectors of this dof, ``q`` inside the joint limits.

        Raises TypeError/ValueError naming ``name`` (and ``name`` + ``"d"`` for ``qd``).
        """
        q = real_array(q, name, shape=(self.dof,)).copy()
        qd = np.zeros(self.dof) if qd is None else real_array(qd, f"{name}d", shape=(self.dof,))
        if self.lower is not None and self.upper is not None:
            outside = np.flatnonzero((q < self.lower - tolerance) | (q > self.upper + tolerance))
            if outside.size:
                j = int(outside[0])
                raise ValueError(
                    f"{name}[{j}] = {q[j]:.6g} is outside the joint limits of {self.name!r} "
                    f"[{self.lower[j]:.6g}, {self.upper[j]:.6g}]"
                )
        return q, np.array(qd, dtype=float)


def joint_limits(
    model: mujoco.MjModel, item: Any, qpos_indices: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) position limits of an arm (its own) or entity (the model's joint ranges)."""
    limits: Any = getattr(item, "get_joint_limits", None)
    if callable(limits):
        pair: Any = limits()
        lower, upper = pair
        return np.asarray(lower, dtype=float).copy(), np.asarray(upper, dtype=float).copy()
    lower = np.full(len(qpos_indices), -np.inf)
    upper = np.full(len(qpos_indices), np.inf)
    joint_of = {int(a): j for j, a in enumerate(model.jnt_qposadr)}
    for k, adr in enumerate(qpos_indices):
        j = joint_of.get(int(adr))
        if j is not None and model.jnt_limited[j]:
            lower[k], upper[k] = model.jnt_range[j]
    return lower, upper


def commanded_joints(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    name: str,
    item: Any,
    *,
    physics: bool,
    velocity_feedforward: bool = True,
    lookahead: float = 0.0,
) -> Commanded:
    """The record for ``item`` (an arm or entity with joint indices), holding where it is.

    Physics mode drives its position servos (:class:`PhysicsExecutor`); kinematic mode
    writes the joints directly (:class:`KinematicExecutor`).
    """
    try:
        qpos = np.asarray(item.joint_qpos_indices, dtype=int)
        qvel = np.asarray(item.joint_qvel_indices, dtype=int)
        acts = np.asarray(getattr(item, "actuator_ids", ()), dtype=int)
    except AttributeError as exc:
        raise TypeError(
            f"{name!r} must expose joint_qpos_indices, joint_qvel_indices and actuator_ids"
        ) from exc
    executor: JointExecutor
    if physics:
        executor = PhysicsExecutor(
            model,
            data,
            qpos,
            qvel,
            acts,
            velocity_feedforward=velocity_feedforward,
            lookahead=lookahead,
        )
    else:
        executor = KinematicExecutor(model, data, qpos, qvel, acts)
    q = data.qpos[qpos].copy()
    lower, upper = joint_limits(model, item, qpos)
    limits = getattr(getattr(item, "config", None), "kinematic_limits", None)
    speed = getattr(limits, "velocity", None)
    vmax = None if speed is None else np.asarray(speed, dtype=float).copy()
    if vmax is not None and vmax.shape != q.shape:
        vmax = None
    return Commanded(
        name, qpos, qvel, acts, executor, q, np.zeros_like(q), item, lower, upper, vmax
    )


class JointCommands:
    """Every commanded arm and entity by name: the targets a loop sets, holds and sends."""

    def __init__(self, data: mujoco.MjData) -> None:
        self._data = data
        self._by_name: dict[str, Commanded] = {}

    def add(self, cmd: Commanded) -> None:
        """Command one more arm or entity."""
        self._by_name[cmd.name] = cmd

    def __getitem__(self, name: str) -> Commanded:
        if not isinstance(name, str):
            raise TypeError(f"name must be an arm or entity name (str), got {name!r}")
        try:
            return self._by_name[name]
        except KeyError:
            known = sorted(self._by_name)
            raise ValueError(f"unknown arm or entity {name!r}; known: {known}") from None

    def check(self, names: Iterable[str]) -> None:
        """Raise ValueError when one of ``names`` is not commanded here."""
        for name in names:
            self[name]  # raises for an unknown name

    def __contains__(self, name: object) -> bool:
        return name in self._by_name

    def __iter__(self) -> Iterator[str]:
        return iter(self._by_name)

    def values(self) -> Iterable[Commanded]:
        """The records, in the order they were added (arms first, then entities)."""
        return self._by_name.values()

    def dofs(self) -> dict[str, int]:
        """Joint count of every arm and entity."""
        return {name: cmd.dof for name, cmd in self._by_name.items()}

    def hold(self, names: Iterable[str] | None = None) -> None:
        """Hold ``names`` (default: all) where they are now, at rest."""
        for name in names if names is not None else self._by_name:
            self._by_name[name].hold_here(self._data)

    def hold_targets(self, names: Iterable[str] | None = None) -> None:
        """Hold ``names`` (default: all) at their current target positions, at rest."""
        for name in names if names is not None else self._by_name:
            self._by_name[name].hold_target()

    def set(self, name: str, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Set the (position, velocity) target of ``name``; no velocity means at rest."""
        cmd = self[name]
        cmd.target_q = np.asarray(q, dtype=float).copy()
        cmd.target_qd = np.zeros_like(cmd.target_q) if qd is None else np.asarray(qd, float).copy()

    def apply(self) -> None:
        """Send every current target to its executor."""
        for cmd in self._by_name.values():
            cmd.executor.apply(cmd.target_q, cmd.target_qd)


def by_name(items: Mapping[str, Any] | Iterable[Any], what: str) -> dict[str, Any]:
    """Arms or entities given as a mapping, or as a list of objects with a ``.name``."""
    if isinstance(items, Mapping):
        return dict(items)
    out: dict[str, Any] = {}
    for item in items:
        name = getattr(item, "name", None)
        if not isinstance(name, str):
            raise TypeError(f"{what} given as a list must have a .name; got {item!r}")
        out[name] = item
    return out


def first_grasp_manager(items: Iterable[Any]) -> Any | None:
    """The first ``grasp_manager`` any of ``items`` carries, or None."""
    for item in items:
        gm = getattr(item, "grasp_manager", None)
        if gm is not None:
            return gm
    return None

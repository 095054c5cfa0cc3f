"""Snapshots of an Environment: the simulation state plus the model fields hiding changes."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True, eq=False)
class EnvironmentState:
    """Everything :meth:`Environment.restore` needs to bring an Environment back exactly.

    Holds the integration state of ``MjData`` and, for registered objects, which are active
    and the model fields that hiding changes (geom contype/conaffinity/rgba, body gravcomp).
    Arrays are read-only copies.
    """

    time: float
    qpos: np.ndarray
    qvel: np.ndarray
    act: np.ndarray
    ctrl: np.ndarray
    mocap_pos: np.ndarray
    mocap_quat: np.ndarray
    qacc_warmstart: np.ndarray
    qfrc_applied: np.ndarray
    xfrc_applied: np.ndarray
    eq_active: np.ndarray
    object_names: tuple[str, ...]
    active_objects: tuple[str, ...]
    geom_contype: np.ndarray
    geom_conaffinity: np.ndarray
    geom_rgba: np.ndarray
    body_gravcomp: np.ndarray


DATA_FIELDS = (
    "qpos",
    "qvel",
    "act",
    "ctrl",
    "mocap_pos",
    "mocap_quat",
    "qacc_warmstart",
    "qfrc_applied",
    "xfrc_applied",
    "eq_active",
)
"""The ``MjData`` arrays a snapshot copies (with ``time``)."""


def _frozen(array: np.ndarray) -> np.ndarray:
    out = np.array(array, copy=True)
    out.flags.writeable = False
    return out


def capture_state(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    object_names: Iterable[str],
    active_objects: Iterable[str],
    registry_geoms: np.ndarray,
    registry_bodies: np.ndarray,
) -> EnvironmentState:
    """Read-only copy of ``data``'s state and of the registry's geom and body model fields."""
    fields = {f: _frozen(getattr(data, f)) for f in DATA_FIELDS}
    return EnvironmentState(
        time=float(data.time),
        **fields,
        object_names=tuple(object_names),
        active_objects=tuple(active_objects),
        geom_contype=_frozen(model.geom_contype[registry_geoms]),
        geom_conaffinity=_frozen(model.geom_conaffinity[registry_geoms]),
        geom_rgba=_frozen(model.geom_rgba[registry_geoms]),
        body_gravcomp=_frozen(model.body_gravcomp[registry_bodies]),
    )


def registry_fields_match(
    model: mujoco.MjModel,
    state: EnvironmentState,
    registry_geoms: np.ndarray,
    registry_bodies: np.ndarray,
) -> bool:
    """True when the registered objects' collision and gravity model fields equal ``state``'s."""
    return (
        np.array_equal(model.geom_contype[registry_geoms], state.geom_contype)
        and np.array_equal(model.geom_conaffinity[registry_geoms], state.geom_conaffinity)
        and np.array_equal(model.body_gravcomp[registry_bodies], state.body_gravcomp)
    )


def write_state(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    state: EnvironmentState,
    registry_geoms: np.ndarray,
    registry_bodies: np.ndarray,
) -> None:
    """Write ``state`` into ``data`` and the registry's model fields (no ``mj_forward``)."""
    for f in DATA_FIELDS:
        getattr(data, f)[...] = getattr(state, f)
    data.time = state.time
    model.geom_contype[registry_geoms] = state.geom_contype
    model.geom_conaffinity[registry_geoms] = state.geom_conaffinity
    model.geom_rgba[registry_geoms] = state.geom_rgba
    model.body_gravcomp[registry_bodies] = state.body_gravcomp

"""Contact classification: geom groups, contact kinds and the collision threshold per pair.

Every geom belongs to one of four groups (``ENVIRONMENT``, ``ARM``, ``GRIPPER``, ``HELD``;
see :mod:`~mj_manipulator.collision.checker`). A contact between two groups has a
:class:`ContactKind`, and it is a collision when its signed distance is below that pair of
groups' threshold (``-inf``: always allowed; ``-penetration_tolerance`` for a held object
resting on the environment; ``0`` otherwise).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import mujoco
import numpy as np

from mj_manipulator.core.mujoco_model import display_name

#: Default allowance (m) for a held object pressing into a surface it rests on.
#: MuJoCo's default soft contacts let a resting 0.3 kg can sink 0.12 mm and a 2 kg box
#: 1.3 mm into a table (measured, timestep 2 ms); 2 mm covers objects up to the Franka's
#: payload while staying far below any real interpenetration of cm-sized objects.
DEFAULT_PENETRATION_TOLERANCE = 0.002

#: Geom groups, as indices into the tables below.
ENVIRONMENT, ARM, GRIPPER, HELD = 0, 1, 2, 3
#: Name of each group, by index.
GROUP_NAMES = ("environment", "arm", "gripper", "held")


class ContactKind(StrEnum):
    """How a contact between two geom groups is treated."""

    ENVIRONMENT = "environment"  # environment ↔ environment: ignored
    ROBOT_ENVIRONMENT = "robot_environment"  # arm or gripper ↔ environment: collision
    SELF = "self"  # robot ↔ robot: collision
    HELD_ARM = "held_arm"  # held object ↔ arm link: collision
    HELD_ENVIRONMENT = "held_environment"  # collision beyond the penetration tolerance
    GRIPPER_HELD = "gripper_held"  # allowed
    HELD_HELD = "held_held"  # allowed
    HIDDEN = "hidden"  # a geom with contype = conaffinity = 0 (explicit pair): ignored


@dataclass(frozen=True)
class ContactInfo:
    """One MuJoCo contact, by names, with its penetration depth and classification."""

    geom1: str
    geom2: str
    body1: str
    body2: str
    geom1_id: int
    geom2_id: int
    penetration: float
    kind: ContactKind
    in_collision: bool


def kind_table() -> list[list[ContactKind]]:
    """Contact kind of each pair of groups, indexed ``[group1][group2]``."""
    E, R, S = ContactKind.ENVIRONMENT, ContactKind.ROBOT_ENVIRONMENT, ContactKind.SELF
    HA, HE = ContactKind.HELD_ARM, ContactKind.HELD_ENVIRONMENT
    GH, HH = ContactKind.GRIPPER_HELD, ContactKind.HELD_HELD
    #        ENV  ARM  GRIP HELD
    return [
        [E, R, R, HE],  # ENV
        [R, S, S, HA],  # ARM
        [R, S, S, GH],  # GRIPPER
        [HE, HA, GH, HH],  # HELD
    ]


def threshold_table(tolerance: float) -> np.ndarray:
    """(4, 4) signed-distance thresholds below which a contact between two groups collides."""
    kinds = kind_table()
    table = np.zeros((4, 4))
    for i in range(4):
        for j in range(4):
            k = kinds[i][j]
            if k in (ContactKind.ENVIRONMENT, ContactKind.GRIPPER_HELD, ContactKind.HELD_HELD):
                table[i, j] = -np.inf
            elif k is ContactKind.HELD_ENVIRONMENT:
                table[i, j] = -tolerance
    return table


def classify_contacts(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    geom_group: np.ndarray,
    threshold: np.ndarray,
    *,
    include_allowed: bool = True,
) -> list[ContactInfo]:
    """The contacts in ``data`` (after ``mj_collision``), named and classified.

    ``geom_group`` gives each geom's group, ``threshold`` is a :func:`threshold_table`.
    With ``include_allowed=False`` only the contacts that count as collisions are listed.
    """
    kinds = kind_table()
    out = []
    for i in range(data.ncon):
        c = data.contact[i]
        g1, g2 = int(c.geom1), int(c.geom2)
        a, b = int(geom_group[g1]), int(geom_group[g2])
        hidden = not (model.geom_contype[g1] or model.geom_conaffinity[g1]) or not (
            model.geom_contype[g2] or model.geom_conaffinity[g2]
        )
        kind = ContactKind.HIDDEN if hidden else kinds[a][b]
        bad = (not hidden) and bool(c.dist < threshold[a, b])
        if not bad and not include_allowed:
            continue
        body1, body2 = int(model.geom_bodyid[g1]), int(model.geom_bodyid[g2])
        out.append(
            ContactInfo(
                geom1=display_name(model, mujoco.mjtObj.mjOBJ_GEOM, g1, "geom"),
                geom2=display_name(model, mujoco.mjtObj.mjOBJ_GEOM, g2, "geom"),
                body1=display_name(model, mujoco.mjtObj.mjOBJ_BODY, body1, "body"),
                body2=display_name(model, mujoco.mjtObj.mjOBJ_BODY, body2, "body"),
                geom1_id=g1,
                geom2_id=g2,
                penetration=float(-c.dist),
                kind=kind,
                in_collision=bad,
            )
        )
    return out

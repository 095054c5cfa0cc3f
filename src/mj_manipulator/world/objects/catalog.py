"""The project's object catalog: one ObjectType record per kind of object, looked up by name."""

from __future__ import annotations

import logging

from mj_manipulator.world.objects.types import CATEGORIES, ObjectType

logger = logging.getLogger(__name__)

_CARDBOARD_FRICTION = (0.8, 0.005, 0.0001)
_PLASTIC_FRICTION = (0.6, 0.005, 0.0001)

# Graspable objects use condim 4 so contacts also resist spinning about the contact normal
# (a parallel-jaw grasp otherwise lets the object pivot between the pads).
_BUILTIN_TYPES: tuple[ObjectType, ...] = (
    ObjectType(
        name="can",
        category="graspable",
        shape="cylinder",
        size=(0.033, 0.123),
        # An empty 355 ml aluminium can weighs about 15 g and a full one about 370 g.
        # 0.1 kg (a part-filled can) keeps the object-to-finger mass ratio moderate, so
        # squeezed contacts stay well conditioned, while every gripper lifts it easily.
        mass=0.1,
        friction=(1.0, 0.005, 0.0001),
        rgba=(0.75, 0.1, 0.1, 1.0),
        condim=4,
        description="drink can (cylinder)",
    ),
    ObjectType(
        name="spam_can",
        category="graspable",
        shape="box",
        # YCB 010 potted meat can: 97 x 50 mm footprint, 82 mm tall, 370 g.
        size=(0.097, 0.050, 0.082),
        mass=0.370,
        friction=(1.0, 0.005, 0.0001),
        rgba=(0.15, 0.3, 0.7, 1.0),
        condim=4,
        description="potted meat can (box), YCB 010 dimensions",
    ),
    ObjectType(
        name="cracker_box",
        category="graspable",
        shape="box",
        # YCB 003 cracker box: 158 x 60 mm footprint, 210 mm tall, 411 g.
        size=(0.158, 0.060, 0.210),
        mass=0.411,
        friction=_CARDBOARD_FRICTION,
        rgba=(0.8, 0.2, 0.1, 1.0),
        condim=4,
        description="cracker box, YCB 003 dimensions",
    ),
    ObjectType(
        name="sugar_box",
        category="graspable",
        shape="box",
        # YCB 004 sugar box: 89 x 38 mm footprint, 175 mm tall, 514 g.
        size=(0.089, 0.038, 0.175),
        mass=0.514,
        friction=_CARDBOARD_FRICTION,
        rgba=(0.95, 0.9, 0.6, 1.0),
        condim=4,
        description="sugar box, YCB 004 dimensions",
    ),
    ObjectType(
        name="ball",
        category="graspable",
        shape="sphere",
        # Tennis-ball size and mass.
        size=(0.0335,),
        mass=0.058,
        friction=(1.0, 0.005, 0.001),
        rgba=(0.8, 0.9, 0.2, 1.0),
        condim=4,
        description="tennis-ball sized sphere",
    ),
    ObjectType(
        name="yellow_tote",
        category="container",
        shape="box",
        size=(0.60, 0.38, 0.29),
        # Moulded polypropylene totes of this size weigh roughly 2 kg.
        mass=2.0,
        friction=_PLASTIC_FRICTION,
        rgba=(0.95, 0.8, 0.1, 1.0),
        wall_thickness=0.02,
        floor_thickness=0.02,
        description="open storage tote, 600 x 380 x 290 mm outer",
    ),
    ObjectType(
        name="recycle_bin",
        category="container",
        shape="box",
        size=(0.40, 0.30, 0.32),
        mass=1.5,
        friction=_PLASTIC_FRICTION,
        rgba=(0.1, 0.35, 0.75, 1.0),
        wall_thickness=0.012,
        floor_thickness=0.015,
        description="open recycling bin, 400 x 300 x 320 mm outer",
    ),
    ObjectType(
        name="worktop",
        category="fixture",
        shape="box",
        size=(0.80, 0.60, 0.04),
        mass=15.0,
        friction=(0.8, 0.005, 0.0001),
        rgba=(0.55, 0.42, 0.3, 1.0),
        description="flat plate for objects to stand on; its top face is at z = 0.04",
    ),
)

_REGISTRY: dict[str, ObjectType] = {t.name: t for t in _BUILTIN_TYPES}


def object_types(category: str | None = None) -> list[str]:
    """Names of the known object types, sorted; optionally only one category."""
    if category is not None and category not in CATEGORIES:
        raise ValueError(f"category must be one of {CATEGORIES} or None, got {category!r}")
    return sorted(n for n, t in _REGISTRY.items() if category is None or t.category == category)


def get_object_type(name: str | ObjectType) -> ObjectType:
    """The ObjectType called ``name``; an ObjectType passes through unchanged."""
    if isinstance(name, ObjectType):
        return name
    if not isinstance(name, str):
        raise TypeError(f"name must be an object type name (str), got {type(name).__name__}")
    try:
        return _REGISTRY[name]
    except KeyError:
        known = ", ".join(object_types())
        raise ValueError(f"unknown object type {name!r}; known types: {known}") from None


def register_object_type(object_type: ObjectType, *, replace: bool = False) -> None:
    """Add a project-specific ObjectType to the catalog (``replace`` to overwrite one)."""
    if not isinstance(object_type, ObjectType):
        raise TypeError(f"object_type must be an ObjectType, got {type(object_type).__name__}")
    if object_type.name in _REGISTRY and not replace:
        raise ValueError(
            f"object type {object_type.name!r} already exists; pass replace=True to overwrite"
        )
    _REGISTRY[object_type.name] = object_type
    logger.debug("registered object type %s", object_type.name)

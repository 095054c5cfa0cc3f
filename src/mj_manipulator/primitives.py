"""Pick, place and go-home with recovery (from :mod:`mj_manipulator.skills.primitives`)."""

from mj_manipulator.skills.primitives import (
    AttemptRecord,
    PrimitiveConfig,
    PrimitiveResult,
    go_home,
    pickup,
    place,
)

__all__ = ["AttemptRecord", "PrimitiveConfig", "PrimitiveResult", "go_home", "pickup", "place"]

"""Sort every can on the worktop into the yellow tote.

Portable: uses only RobotBase methods (``pickup``, ``place``, ``go_home``, ``find_objects``,
``holding``), so the same file runs on any robot whose setup reports a worktop.

The tote stands at (0.0, 0.45, 0.0) in the worktop frame (x away from the robot, y to
its left, z = 0 on the surface): level with the worktop centre, on the robot's left,
its bottom on the surface height. On the catalog worktop (0.80 x 0.60 m) it overlaps
the left edge by 4 cm and leaves the rest of the surface for the cans; for a Franka
whose worktop centre is about 0.5 m in front of its base that is roughly 0.67 m from
the base, well inside the arm's reach for a top-down drop.
"""

from __future__ import annotations

import logging
from collections import Counter

logger = logging.getLogger(__name__)

TOTE_POSITION_WORKTOP = [0.0, 0.45, 0.0]

scene = {
    "objects": {"can": 5},
    "fixtures": {"yellow_tote": [TOTE_POSITION_WORKTOP]},
}

_DESTINATION = "yellow_tote"
_OBJECT_TYPE = "can"


def _attempt(action, *args) -> bool:
    """Call a robot method; a raised exception counts as a failure instead of ending the run."""
    try:
        return bool(action(*args))
    except Exception:
        logger.exception(
            "%s%r raised; counted as a failure", getattr(action, "__name__", action), args
        )
        return False


def _held(robot) -> str | None:
    """Name of the object the robot holds (``holding`` may be a property or a method)."""
    try:
        held = getattr(robot, "holding", None)
        if callable(held):
            held = held()
    except Exception:
        logger.exception("robot.holding raised")
        return None
    if isinstance(held, (list, tuple)):
        held = held[0] if held else None
    return held if isinstance(held, str) and held else None


def _visible(robot, object_type: str) -> list[str]:
    try:
        return list(robot.find_objects(object_type) or [])
    except Exception:
        logger.exception("robot.find_objects(%r) raised", object_type)
        return []


def sort_one(robot, target: str = _OBJECT_TYPE, destination: str = _DESTINATION) -> bool:
    """Pick up one ``target`` (a name or a type) and place it in ``destination``; go home."""
    ok = _attempt(robot.pickup, target) and _attempt(robot.place, destination)
    _attempt(robot.go_home)
    return ok


def sort_all(
    robot,
    object_type: str = _OBJECT_TYPE,
    destination: str = _DESTINATION,
    max_attempts_per_object: int = 2,
) -> dict:
    """Put every ``object_type`` into ``destination``; stop when none is left or nothing works.

    Works in passes: each pass tries every remaining object once. The run ends when no
    object is left, when a whole pass sorts nothing (every remaining pickup or place
    failed), or when each remaining object has failed ``max_attempts_per_object`` times,
    so it always terminates. Returns a summary dict: ``sorted`` and ``failed`` names,
    ``remaining`` count, ``attempts``, ``pickup_failures``, ``place_failures``, ``passes``.
    """
    if isinstance(max_attempts_per_object, bool) or not isinstance(max_attempts_per_object, int):
        raise TypeError(f"max_attempts_per_object must be an int, got {max_attempts_per_object!r}")
    if max_attempts_per_object < 1:
        raise ValueError(f"max_attempts_per_object must be >= 1, got {max_attempts_per_object}")
    failures: Counter[str] = Counter()
    done: list[str] = []
    summary = {"attempts": 0, "pickup_failures": 0, "place_failures": 0, "passes": 0}

    def deliver(name: str) -> bool:
        if _attempt(robot.place, destination):
            done.append(name)
            return True
        failures[name] += 1
        summary["place_failures"] += 1
        return False

    already_held = _held(robot)
    if already_held is not None:
        logger.info("sort_all: already holding %s; placing it first", already_held)
        summary["attempts"] += 1
        deliver(already_held)
        _attempt(robot.go_home)

    while True:
        candidates = [
            name
            for name in _visible(robot, object_type)
            if name not in done and failures[name] < max_attempts_per_object
        ]
        if not candidates:
            break
        summary["passes"] += 1
        sorted_this_pass = 0
        for name in candidates:
            summary["attempts"] += 1
            if not _attempt(robot.pickup, name):
                failures[name] += 1
                summary["pickup_failures"] += 1
                _attempt(robot.go_home)
                continue
            sorted_this_pass += deliver(_held(robot) or name)
            _attempt(robot.go_home)
        if sorted_this_pass == 0:
            logger.info("sort_all: a whole pass over %d objects sorted nothing", len(candidates))
            break

    _attempt(robot.go_home)
    left = [name for name in _visible(robot, object_type) if name not in done]
    result = {
        "sorted": done,
        "failed": sorted(n for n in left if failures[n] > 0),
        "remaining": len(left),
        **summary,
    }
    logger.info(
        "sort_all: sorted %d, %d left (%d attempts)", len(done), len(left), summary["attempts"]
    )
    return result

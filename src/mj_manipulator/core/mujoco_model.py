"""Small queries over a MuJoCo model: names to ids, body-tree walks, spec subtree edits.

MuJoCo orders bodies so that every parent precedes its children; the subtree walks rely on
that to mark a subtree in one forward pass.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator

import mujoco
import numpy as np

_COUNTS = {
    mujoco.mjtObj.mjOBJ_BODY: "nbody",
    mujoco.mjtObj.mjOBJ_JOINT: "njnt",
    mujoco.mjtObj.mjOBJ_GEOM: "ngeom",
    mujoco.mjtObj.mjOBJ_SITE: "nsite",
    mujoco.mjtObj.mjOBJ_ACTUATOR: "nu",
    mujoco.mjtObj.mjOBJ_SENSOR: "nsensor",
    mujoco.mjtObj.mjOBJ_KEY: "nkey",
}


def names_of(model: mujoco.MjModel, obj: mujoco.mjtObj) -> list[str]:
    """Every non-empty name of one object kind, in id order."""
    count = int(getattr(model, _COUNTS.get(obj, ""), 0) or 0)
    names = (mujoco.mj_id2name(model, obj, i) for i in range(count))
    return [n for n in names if n]


def _plural(noun: str) -> str:
    return noun[:-1] + "ies" if noun.endswith("y") else noun + "s"


def name_to_id(
    model: mujoco.MjModel, obj: mujoco.mjtObj, name: str, what: str, *, argument: str = ""
) -> int:
    """MuJoCo id of a named object, or a ValueError listing the names that exist.

    ``what`` names the kind ("joint", "body"); ``argument``, when given, prefixes the
    message with the argument the name came from (``"left_finger: no body named ..."``).
    """
    lead = f"{argument}: " if argument else ""
    if not isinstance(name, str):
        raise TypeError(f"{lead}{what} name must be a string, got {type(name).__name__}")
    idx = mujoco.mj_name2id(model, obj, name)
    if idx < 0:
        known = names_of(model, obj)[:30]
        raise ValueError(f"{lead}no {what} named {name!r} in the model; {_plural(what)}: {known}")
    return int(idx)


def display_name(model: mujoco.MjModel, obj: mujoco.mjtObj, idx: int, prefix: str) -> str:
    """The object's name, or ``prefix`` followed by its id when it has none."""
    name = mujoco.mj_id2name(model, obj, int(idx))
    return name if name else f"{prefix}{idx}"


def subtree_mask(
    model: mujoco.MjModel, roots: int | Iterable[int], *, include_roots: bool = True
) -> np.ndarray:
    """Boolean mask over bodies: the ``roots`` and every body below them."""
    root_ids = [int(roots)] if isinstance(roots, (int, np.integer)) else [int(r) for r in roots]
    mask = np.zeros(model.nbody, dtype=bool)
    mask[root_ids] = True
    parent = model.body_parentid
    for b in range(1, model.nbody):
        if mask[parent[b]]:
            mask[b] = True
    if not include_roots:
        mask[root_ids] = False
    return mask


def subtree_bodies(model: mujoco.MjModel, roots: int | Iterable[int]) -> np.ndarray:
    """Sorted ids of the ``roots`` and every body below them."""
    return np.flatnonzero(subtree_mask(model, roots))


def body_path(model: mujoco.MjModel, body: int, ancestor: int) -> list[int] | None:
    """Bodies from ``body`` up to ``ancestor`` (excluded), or None when it is not an ancestor.

    ``body_path(m, b, b)`` is ``[]``; the world (body 0) is an ancestor of every body.
    """
    b, ancestor = int(body), int(ancestor)
    path: list[int] = []
    while b != ancestor:
        if b == 0:
            return None
        path.append(b)
        b = int(model.body_parentid[b])
    return path


def is_descendant(model: mujoco.MjModel, body: int, ancestor: int) -> bool:
    """True when ``body`` is ``ancestor`` or lies below it in the body tree."""
    return body_path(model, body, ancestor) is not None


def rigidly_attached(model: mujoco.MjModel, body: int, ancestor: int) -> bool:
    """True when ``body`` lies below ``ancestor`` with no joint on the way (they move as one)."""
    path = body_path(model, body, ancestor)
    return path is not None and not any(model.body_jntnum[b] for b in path)


def spec_body(spec: mujoco.MjSpec, name: str, *, argument: str = "") -> mujoco.MjsBody:
    """The spec body named ``name``, or a ValueError listing the bodies (as :func:`name_to_id`)."""
    body = spec.body(name)
    if body is None:
        lead = f"{argument}: " if argument else ""
        names = [b.name for b in spec.bodies if b.name]
        raise ValueError(f"{lead}no body named {name!r} in the spec; bodies: {names[:30]}")
    return body


def spec_subtree(spec: mujoco.MjSpec, root_body: str) -> Iterator[mujoco.MjsBody]:
    """The spec body named ``root_body`` and every body below it (depth first)."""
    stack = [spec_body(spec, root_body, argument="root_body")]
    while stack:
        b = stack.pop()
        yield b
        stack.extend(b.bodies)


def add_subtree_gravcomp(spec: mujoco.MjSpec, root_body: str, value: float = 1.0) -> int:
    """Set ``gravcomp`` on ``root_body`` and every body below it; returns how many bodies."""
    count = 0
    for body in spec_subtree(spec, root_body):
        body.gravcomp = value
        count += 1
    return count

"""Namespaced blackboard keys shared by the manipulation nodes, and the setup helper.

Every node of one arm reads and writes keys under one namespace ``ns`` (for example
``"/franka"``), so trees for two arms can share the global py_trees blackboard without
seeing each other's data. :data:`KEYS` lists every key a node may touch; the node reference
in ``docs/behavior-trees.md`` says who reads and who writes each one.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING

import py_trees

if TYPE_CHECKING:  # pragma: no cover
    from mj_manipulator.core.protocols import ExecutionContext
    from mj_manipulator.skills.primitive_types import ManipulationRobot

#: Setup keys (written by :func:`setup_blackboard`) and data keys (written by nodes).
SETUP_KEYS = ("robot", "context", "arm", "target", "destination")
DATA_KEYS = (
    "object",
    "grasp_tsrs",
    "pregrasp_tsrs",
    "place_tsrs",
    "path",
    "trajectory",
    "goal_config",
    "held",
)
KEYS = SETUP_KEYS + DATA_KEYS

_NAMESPACE = re.compile(r"^(/[A-Za-z_][A-Za-z0-9_]*)+$")


def validate_namespace(ns: str) -> str:
    """Return ``ns`` if it is an absolute namespace like ``"/franka"`` or ``"/bimanual/left"``."""
    if not isinstance(ns, str):
        raise TypeError(f"ns must be a string such as '/franka', got {type(ns).__name__}")
    if not _NAMESPACE.match(ns):
        raise ValueError(
            f"ns must look like '/name' or '/name/sub' (letters, digits, '_'), got {ns!r}"
        )
    return ns


def key(ns: str, name: str) -> str:
    """Absolute blackboard key of ``name`` in namespace ``ns`` (``key('/franka', 'arm')``)."""
    if name not in KEYS:
        raise ValueError(f"name must be one of {list(KEYS)}, got {name!r}")
    return f"{validate_namespace(ns)}/{name}"


def namespace_client(ns: str, name: str | None = None) -> py_trees.blackboard.Client:
    """A blackboard client with write access to every key of namespace ``ns``."""
    ns = validate_namespace(ns)
    client = py_trees.blackboard.Client(name=name or f"setup{ns}", namespace=ns)
    for k in KEYS:
        client.register_key(key=k, access=py_trees.common.Access.WRITE)
    return client


def setup_blackboard(
    ns: str,
    robot: ManipulationRobot,
    ctx: ExecutionContext,
    arm_name: str,
    *,
    target: str | None = None,
    destination: str | None = None,
) -> py_trees.blackboard.Client:
    """Point namespace ``ns`` at one arm of ``robot`` driven through ``ctx``; clear its data.

    ``target`` is what pickup should grasp (instance name, type name, or None for the
    nearest graspable object); ``destination`` is where place should put it (container or
    surface, instance or type name; None for the first destination of the scene). The data
    keys are reset (``held`` to what the arm holds now), so a tree starts from a clean slate.
    Returns a client with write access to every key of the namespace.
    """
    arms = getattr(robot, "arms", None)
    if arms is None:
        raise TypeError(f"robot must be a RobotBase with .arms, got {type(robot).__name__}")
    if arm_name not in arms:
        raise ValueError(f"arm_name: unknown arm {arm_name!r}; arms: {sorted(arms)}")
    if ctx is None:
        raise ValueError("ctx must be an execution context (e.g. from robot.session())")
    client = namespace_client(ns)
    client.robot = robot
    client.context = ctx
    client.arm = arm_name
    client.target = target
    client.destination = destination
    for k in DATA_KEYS:
        setattr(client, k, None)
    client.held = robot.holding(arm_name)
    return client


__all__ = [
    "DATA_KEYS",
    "KEYS",
    "SETUP_KEYS",
    "key",
    "namespace_client",
    "setup_blackboard",
    "validate_namespace",
]

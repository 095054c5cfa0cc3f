"""The registry of bundled robots the CLI, the console and batch runs can build by name."""

from __future__ import annotations

import importlib
from typing import Any

from mj_manipulator.core import model_cache

#: CLI name -> (display name, setup module, builder function). Add your own with
#: :func:`register_robot`; the builder is called as ``builder(scenario, seed=seed)``.
ROBOTS: dict[str, tuple[str, str, str]] = {
    "franka": ("Franka", "mj_manipulator.demos.franka_setup", "build_franka_robot"),
    "iiwa14": ("iiwa14", "mj_manipulator.demos.iiwa14_setup", "build_iiwa14_robot"),
    "franka_lift": (
        "Franka on a lift",
        "mj_manipulator.demos.franka_lift_setup",
        "build_franka_lift_robot",
    ),
}


def register_robot(name: str, display_name: str, module: str, builder: str) -> None:
    """Make ``--robot name`` build ``module.builder(scenario, seed=...)``."""
    if not name or not isinstance(name, str):
        raise ValueError(f"name must be a non-empty string, got {name!r}")
    ROBOTS[name] = (display_name, module, builder)


def robot_names() -> list[str]:
    """Names accepted by ``--robot``."""
    return sorted(ROBOTS)


def build_robot(name: str, scenario: Any = None, *, seed: int | None = None) -> Any:
    """Build a bundled robot by CLI name, with object pools sized for ``scenario``.

    Its model comes from the compiled-model cache when an earlier run built the same one
    (:mod:`mj_manipulator.core.model_cache`; ``MJM_MODEL_CACHE=0`` turns that off).
    """
    if name not in ROBOTS:
        raise ValueError(f"unknown robot {name!r}; robots: {', '.join(robot_names())}")
    _, module, builder = ROBOTS[name]
    with model_cache.enabled():
        return getattr(importlib.import_module(module), builder)(scenario, seed=seed)

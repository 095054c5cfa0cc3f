"""The registry of bundled robots the CLI, the console and batch runs can build by name."""

from __future__ import annotations

import importlib
import inspect
from typing import Any

from mj_manipulator.core import model_cache

#: CLI name -> (display name, setup module, builder function). Add your own with
#: :func:`register_robot`; the builder is called as ``builder(scenario, seed=seed)``, plus
#: ``model=`` (``"auto"``, ``"menagerie"`` or ``"builtin"``) when one is asked for.
ROBOTS: dict[str, tuple[str, str, str]] = {
    "franka": ("Franka", "mj_manipulator.demos.franka_setup", "build_franka_robot"),
    "iiwa14": ("iiwa14", "mj_manipulator.demos.iiwa14_setup", "build_iiwa14_robot"),
    "ur5e": ("UR5e", "mj_manipulator.demos.ur5e_setup", "build_ur5e_robot"),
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


def build_robot(
    name: str, scenario: Any = None, *, seed: int | None = None, model: str | None = None
) -> Any:
    """Build a bundled robot by CLI name, with object pools sized for ``scenario``.

    ``model`` (``"auto"``, ``"menagerie"``, ``"builtin"``) picks where the robot model comes
    from; None leaves it to the builder (the bundled ones default to ``"auto"``). The model
    comes from the compiled-model cache when an earlier run built the same one
    (:mod:`mj_manipulator.core.model_cache`; ``MJM_MODEL_CACHE=0`` turns that off).
    """
    if name not in ROBOTS:
        raise ValueError(f"unknown robot {name!r}; robots: {', '.join(robot_names())}")
    _, module, builder = ROBOTS[name]
    build = getattr(importlib.import_module(module), builder)
    if model is not None and model != "auto" and not _takes_model(build):
        raise ValueError(f"robot {name!r} has one model; its builder takes no model={model!r}")
    with model_cache.enabled():
        if model is None or not _takes_model(build):
            return build(scenario, seed=seed)
        return build(scenario, seed=seed, model=model)


def _takes_model(build: Any) -> bool:
    """Whether a builder accepts ``model=`` (registered builders may predate it)."""
    try:
        parameters = inspect.signature(build).parameters.values()
    except (TypeError, ValueError):
        return True
    return any(p.name == "model" or p.kind is p.VAR_KEYWORD for p in parameters)

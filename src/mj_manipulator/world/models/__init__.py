"""Built-in robot models: the bundled robots written with ``mujoco.MjSpec`` from primitives.

This subpackage owns robot models that need no MuJoCo Menagerie checkout, no meshes and no
network: the Franka Emika Panda with its hand, the KUKA LBR iiwa 14, the UR5e and a Robotiq
2F-85-class gripper. Each is built in code from its kinematics, limits, inertias and servo
gains (the Menagerie's values) and a collision envelope of spheres, capsules, cylinders
and boxes fitted around the Menagerie meshes. Every name the rest of the library looks up
(bodies, joints, actuators, tendons, sites, the ``home`` keyframe) is the Menagerie's, so
the robot factories, gripper classes and setup helpers work on these models unchanged.
Models are keyed by their Menagerie folder names; :func:`builtin_model_spec` gives the bare
robot, :func:`builtin_scene_spec` the robot in a scene like the Menagerie ``scene.xml``, and
:func:`builtin_entry_spec` any entry point by its Menagerie name (``scene``, ``panda``, ``hand``).
:mod:`.envelope` measures how closely primitive geoms follow a reference model's meshes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco

from mj_manipulator.world.models.iiwa14 import iiwa14_spec
from mj_manipulator.world.models.panda import panda_hand_spec, panda_spec
from mj_manipulator.world.models.robotiq_2f85 import (
    BUILTIN_2F85_TRAJECTORY,
    BUILTIN_2F85_TRAJECTORY_JOINTS,
    attach_builtin_2f85,
    robotiq_2f85_spec,
)
from mj_manipulator.world.models.scene import add_scene
from mj_manipulator.world.models.ur5e import ur5e_spec


@dataclass(frozen=True)
class _SceneView:
    """Where a scene's default camera looks (the Menagerie ``scene.xml`` settings)."""

    centre: tuple[float, float, float]
    extent: float
    azimuth: float


@dataclass(frozen=True)
class _Model:
    """One built-in model: its builder, scene view, and its entry points by Menagerie name."""

    build: Callable[[], mujoco.MjSpec]
    view: _SceneView
    robot_entry: str
    extra_entries: tuple[tuple[str, Callable[[], mujoco.MjSpec]], ...] = ()


#: Entry point of every model's scene (the Menagerie's ``scene.xml``, its default).
SCENE_ENTRY = "scene"

_MODELS: dict[str, _Model] = {
    "franka_emika_panda": _Model(
        panda_spec, _SceneView((0.3, 0.0, 0.4), 1.0, 120.0), "panda", (("hand", panda_hand_spec),)
    ),
    "kuka_iiwa_14": _Model(iiwa14_spec, _SceneView((0.2, 0.0, 0.2), 1.0, -120.0), "iiwa14"),
    "universal_robots_ur5e": _Model(ur5e_spec, _SceneView((0.3, 0.0, 0.4), 0.8, 120.0), "ur5e"),
    "robotiq_2f85": _Model(robotiq_2f85_spec, _SceneView((0.0, 0.0, 0.05), 0.3, 60.0), "2f85"),
}


def builtin_model_names() -> tuple[str, ...]:
    """Names of the built-in models (the Menagerie folder names)."""
    return tuple(_MODELS)


def _entry(name: str) -> _Model:
    if not isinstance(name, str) or name not in _MODELS:
        raise ValueError(f"no built-in model named {name!r}; built-in models: {list(_MODELS)}")
    return _MODELS[name]


def builtin_model_spec(name: str) -> mujoco.MjSpec:
    """A fresh spec of the bare robot ``name`` (no floor or lights)."""
    return _entry(name).build()


def builtin_scene_spec(name: str) -> mujoco.MjSpec:
    """A fresh spec of robot ``name`` in a scene: floor, lights, sky, ground texture."""
    model = _entry(name)
    spec = model.build()
    view = model.view
    return add_scene(spec, centre=view.centre, extent=view.extent, azimuth=view.azimuth)


def builtin_entry_names(name: str) -> tuple[str, ...]:
    """Entry points of ``name``, named like the Menagerie's: ``scene``, the robot, extras."""
    model = _entry(name)
    return (SCENE_ENTRY, model.robot_entry, *(e for e, _ in model.extra_entries))


def builtin_entry_spec(name: str, entry: str | None = None) -> mujoco.MjSpec:
    """A fresh spec of one entry point of ``name`` (default: the scene), e.g. ``"hand"``."""
    model = _entry(name)
    if entry is None or entry == SCENE_ENTRY:
        return builtin_scene_spec(name)
    if entry == model.robot_entry:
        return model.build()
    for extra, build in model.extra_entries:
        if extra == entry:
            return build()
    raise ValueError(
        f"built-in model {name!r} has no entry point {entry!r}; entries: "
        f"{', '.join(builtin_entry_names(name))}"
    )


__all__ = [
    "BUILTIN_2F85_TRAJECTORY",
    "BUILTIN_2F85_TRAJECTORY_JOINTS",
    "SCENE_ENTRY",
    "attach_builtin_2f85",
    "builtin_entry_names",
    "builtin_entry_spec",
    "builtin_model_names",
    "builtin_model_spec",
    "builtin_scene_spec",
    "iiwa14_spec",
    "panda_hand_spec",
    "panda_spec",
    "robotiq_2f85_spec",
    "ur5e_spec",
]

"""Built-in robot models: the bundled robots written with ``mujoco.MjSpec`` from primitives.

This subpackage owns robot models that need no MuJoCo Menagerie checkout, no meshes and no
network: the Franka Emika Panda with its hand, the KUKA LBR iiwa 14, the UR5e and a Robotiq
2F-85-class gripper. Each is built in code from its kinematics, limits, inertias and servo
gains (the Menagerie's values) and a collision envelope of spheres, capsules, cylinders
and boxes fitted around the Menagerie meshes. Every name the rest of the library looks up
(bodies, joints, actuators, tendons, sites, the ``home`` keyframe) is the Menagerie's, so
the robot factories, gripper classes and setup helpers work on these models unchanged.
Models are keyed by their Menagerie folder names; :func:`builtin_model_spec` gives the bare
robot, :func:`builtin_scene_spec` the robot in a scene like the Menagerie ``scene.xml``.
:mod:`.envelope` measures how closely primitive geoms follow a reference model's meshes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco

from mj_manipulator.world.models.iiwa14 import iiwa14_spec
from mj_manipulator.world.models.panda import panda_spec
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


_MODELS: dict[str, tuple[Callable[[], mujoco.MjSpec], _SceneView]] = {
    "franka_emika_panda": (panda_spec, _SceneView((0.3, 0.0, 0.4), 1.0, 120.0)),
    "kuka_iiwa_14": (iiwa14_spec, _SceneView((0.2, 0.0, 0.2), 1.0, -120.0)),
    "universal_robots_ur5e": (ur5e_spec, _SceneView((0.3, 0.0, 0.4), 0.8, 120.0)),
    "robotiq_2f85": (robotiq_2f85_spec, _SceneView((0.0, 0.0, 0.05), 0.3, 60.0)),
}


def builtin_model_names() -> tuple[str, ...]:
    """Names of the built-in models (the Menagerie folder names)."""
    return tuple(_MODELS)


def _entry(name: str) -> tuple[Callable[[], mujoco.MjSpec], _SceneView]:
    if not isinstance(name, str) or name not in _MODELS:
        raise ValueError(f"no built-in model named {name!r}; built-in models: {list(_MODELS)}")
    return _MODELS[name]


def builtin_model_spec(name: str) -> mujoco.MjSpec:
    """A fresh spec of the bare robot ``name`` (no floor or lights)."""
    build, _ = _entry(name)
    return build()


def builtin_scene_spec(name: str) -> mujoco.MjSpec:
    """A fresh spec of robot ``name`` in a scene: floor, lights, sky, ground texture."""
    build, view = _entry(name)
    spec = build()
    return add_scene(spec, centre=view.centre, extent=view.extent, azimuth=view.azimuth)


__all__ = [
    "BUILTIN_2F85_TRAJECTORY",
    "BUILTIN_2F85_TRAJECTORY_JOINTS",
    "attach_builtin_2f85",
    "builtin_model_names",
    "builtin_model_spec",
    "builtin_scene_spec",
    "iiwa14_spec",
    "panda_spec",
    "robotiq_2f85_spec",
    "ur5e_spec",
]

"""The scene around a built-in robot: floor, lights, sky and ground, like the Menagerie scenes."""

from __future__ import annotations

import mujoco
import numpy as np

from mj_manipulator.world.models.parts import Vec3, f64


def add_scene(
    spec: mujoco.MjSpec,
    *,
    centre: Vec3 = (0.3, 0.0, 0.4),
    extent: float = 1.0,
    azimuth: float = 120.0,
    elevation: float = -20.0,
) -> mujoco.MjSpec:
    """Add a floor, lights, a gradient sky and a checker ground, like the Menagerie scenes."""
    spec.stat.center = f64(*centre)
    spec.stat.extent = extent
    headlight = spec.visual.headlight
    headlight.diffuse = np.full(3, 0.6, dtype=np.float32)
    headlight.ambient = np.full(3, 0.3, dtype=np.float32)
    headlight.specular = np.zeros(3, dtype=np.float32)
    spec.visual.rgba.haze = np.array([0.15, 0.25, 0.35, 1.0], dtype=np.float32)
    spec.visual.global_.azimuth = azimuth
    spec.visual.global_.elevation = elevation
    sky = spec.add_texture(name="skybox", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX)
    sky.builtin = mujoco.mjtBuiltin.mjBUILTIN_GRADIENT
    sky.rgb1, sky.rgb2 = f64(0.3, 0.5, 0.7), f64(0.0, 0.0, 0.0)
    sky.width, sky.height = 64, 384  # a smooth gradient; 512 x 3072 costs 40 ms to build
    ground = spec.add_texture(name="groundplane", type=mujoco.mjtTexture.mjTEXTURE_2D)
    ground.builtin = mujoco.mjtBuiltin.mjBUILTIN_CHECKER
    ground.mark = mujoco.mjtMark.mjMARK_EDGE
    ground.rgb1, ground.rgb2 = f64(0.2, 0.3, 0.4), f64(0.1, 0.2, 0.3)
    ground.markrgb = f64(0.8, 0.8, 0.8)
    ground.width, ground.height = 300, 300
    material = spec.add_material(name="groundplane")
    material.textures = ["", "groundplane"] + [""] * 8
    material.texuniform = True
    material.texrepeat = np.array([5.0, 5.0], dtype=np.float32)
    material.reflectance = 0.2
    spec.worldbody.add_light(name="top", pos=[0.0, 0.0, 2.0])
    sun = spec.worldbody.add_light(pos=[0.0, 0.0, 1.5], dir=[0.0, 0.0, -1.0])
    sun.type = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    floor = spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE)
    floor.size = f64(0.0, 0.0, 0.05)
    floor.material = "groundplane"
    return spec

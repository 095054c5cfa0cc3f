"""Measure the open gripper in its grasp-site frame: pad centre, inner-face gap, housing front."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from mj_manipulator.apps.gripper_validation.scene import BareGripperScene

__all__ = ["GeometryMeasurement", "geom_support", "measure_gripper_geometry"]


def geom_support(model: mujoco.MjModel, data: mujoco.MjData, geom: int, direction) -> float:
    """Largest ``direction · x`` over the points ``x`` of one geom (world frame, after forward).

    Meshes use their vertices (the convex hull MuJoCo collides with); planes and height fields
    are unbounded and return ``inf``.
    """
    u = np.asarray(direction, dtype=float)
    centre = data.geom_xpos[geom]
    R = data.geom_xmat[geom].reshape(3, 3)
    size = model.geom_size[geom]
    local = R.T @ u  # the direction in the geom frame
    kind = model.geom_type[geom]
    base = float(centre @ u)
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return base + size[0] * np.linalg.norm(u)
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return base + float(np.abs(local) @ size)
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return base + size[1] * abs(local[2]) + size[0] * np.linalg.norm(u)
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return base + size[1] * abs(local[2]) + size[0] * np.hypot(local[0], local[1])
    if kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        return base + float(np.linalg.norm(size * local))
    if kind == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = model.geom_dataid[geom]
        start = model.mesh_vertadr[mesh]
        vertices = model.mesh_vert[start : start + model.mesh_vertnum[mesh]]
        return base + float(np.max(vertices @ local))
    return float("inf")


def _geom_span(model, data, geom: int, axis: np.ndarray, origin: np.ndarray) -> tuple[float, float]:
    """(lowest, highest) coordinate of a geom along a unit ``axis`` measured from ``origin``."""
    offset = float(origin @ axis)
    low = -geom_support(model, data, geom, -axis) - offset
    high = geom_support(model, data, geom, axis) - offset
    return low, high


@dataclass(frozen=True)
class GeometryMeasurement:
    """Gripper geometry at full open, lengths in metres in the grasp-site frame."""

    finger_length: float
    max_aperture: float
    housing_front: float
    housing_front_geom: str
    palm_offset_from_mount: float
    pad_separation_xyz: tuple[float, float, float]
    pad_midpoint_in_site: tuple[float, float, float]
    opening_axis: str = "y"


def measure_gripper_geometry(scene: BareGripperScene) -> GeometryMeasurement:
    """Measure pad centre, inner-face gap and housing front of the open gripper in ``scene``."""
    model, data = scene.model, scene.data
    T = scene.site_pose()
    origin, axes = T[:3, 3], T[:3, :3]
    approach = axes[:, 2]

    def span(geoms, axis):
        lows, highs = zip(
            *(_geom_span(model, data, int(g), axis, origin) for g in geoms), strict=True
        )
        return min(lows), max(highs)

    centres = []
    for pads in (scene.left_pad_geoms, scene.right_pad_geoms):
        centre = np.array([np.mean(span(pads, axes[:, k])) for k in range(3)])
        centres.append(centre)
    left, right = centres
    separation = _xyz(np.abs(left - right))
    finger_length = 0.5 * (left[2] + right[2])

    # The gap is measured along the site axis the pads actually separate on (y when the site is
    # oriented right). The pad group on the + side faces - and the other way round.
    k = 1 if separation[1] >= separation[0] else 0
    opening = axes[:, k]
    plus, minus = (
        (scene.left_pad_geoms, scene.right_pad_geoms)
        if left[k] >= right[k]
        else (scene.right_pad_geoms, scene.left_pad_geoms)
    )
    aperture = span(plus, opening)[0] - span(minus, opening)[1]

    fronts = [
        (_geom_span(model, data, int(g), approach, origin)[1], int(g)) for g in scene.housing_geoms
    ]
    if not fronts:
        raise ValueError(
            f"setup {scene.setup.name!r}: no collision geom is rigidly fixed to the mount body"
        )
    front, front_geom = max(fronts)
    mount_origin = data.xpos[scene.mount_id]
    palm_offset = front + float((origin - mount_origin) @ approach)
    return GeometryMeasurement(
        finger_length=float(finger_length),
        max_aperture=float(aperture),
        housing_front=float(front),
        housing_front_geom=scene.geom_label(front_geom),
        palm_offset_from_mount=float(palm_offset),
        pad_separation_xyz=separation,
        pad_midpoint_in_site=_xyz(0.5 * (left + right)),
        opening_axis="xy"[k],
    )


def _xyz(v: np.ndarray) -> tuple[float, float, float]:
    """A 3-vector as a tuple of three floats."""
    return float(v[0]), float(v[1]), float(v[2])

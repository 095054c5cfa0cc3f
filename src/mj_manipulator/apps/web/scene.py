"""Scene mirroring: one viser frame per MuJoCo body, its visible geoms as meshes under it.

:class:`SceneMirror` builds the nodes once from the model (primitives tessellated, meshes
from ``mesh_vert`` / ``mesh_face``, colours from ``geom_rgba`` or the material) and then
moves the frames of the bodies that can move from :class:`~.pose_buffer.PoseSnapshot`
copies: only bodies whose pose changed are sent. Environment objects follow
``env.is_active`` (a hidden pool object is parked under the floor and is not drawn), a
ground grid marks z = 0, and contact points can be shown. It is used both by the live
viewer and by scripts that draw a model of their own (``scripts/visualize_grasps.py``).
"""

from __future__ import annotations

import logging
from collections.abc import Iterable
from typing import Any

import mujoco
import numpy as np

from mj_manipulator.apps.web.geometry import (
    geom_local_pose,
    geom_look,
    geom_mesh,
    simplify_mesh,
    visible_geoms,
)
from mj_manipulator.apps.web.pose_buffer import PoseSnapshot

logger = logging.getLogger(__name__)

#: A body is resent when it moved more than this (m) or turned more than ~this (rad).
POSITION_TOLERANCE = 1e-5
ORIENTATION_TOLERANCE = 1e-5
CONTACT_RGB = (230, 30, 30)
GRID_NAME = "/grid"


def body_node_name(root: str, body: int) -> str:
    """Scene-tree name of the frame of ``body``."""
    return f"{root}/b{body}"


def geom_node_name(root: str, body: int, geom: int) -> str:
    """Scene-tree name of the mesh of ``geom`` (a child of its body's frame)."""
    return f"{root}/b{body}/g{geom}"


def moving_bodies(model: mujoco.MjModel) -> np.ndarray:
    """Ids of bodies that can move: not welded to the world, or mocap bodies."""
    ids = [
        b
        for b in range(1, model.nbody)
        if int(model.body_weldid[b]) != 0 or int(model.body_mocapid[b]) >= 0
    ]
    return np.asarray(ids, dtype=int)


def add_geom_mesh(
    scene: Any,
    name: str,
    model: mujoco.MjModel,
    geom: int,
    *,
    rgb: tuple[int, int, int] | None = None,
    opacity: float | None = None,
    position: np.ndarray | None = None,
    wxyz: np.ndarray | None = None,
    shadows: bool = True,
    mesh_cell: float = 0.0,
) -> Any | None:
    """Add one geom's mesh as a viser node; None for geom types that are not drawn.

    Colour and opacity default to the model's; the pose defaults to the geom's pose in
    its body frame (so the node belongs under the body's frame). ``mesh_cell`` > 0 merges
    mesh vertices closer than about that (m) (see :func:`~.geometry.simplify_mesh`).
    """
    triangles = geom_mesh(model, geom)
    if triangles is None:
        return None
    if mesh_cell > 0 and int(model.geom_type[geom]) == mujoco.mjtGeom.mjGEOM_MESH:
        triangles = simplify_mesh(*triangles, mesh_cell)
    look = geom_look(model, geom)
    local_pos, local_quat = geom_local_pose(model, geom)
    alpha = look.opacity if opacity is None else opacity
    vertices, faces = triangles
    kind = int(model.geom_type[geom])
    return scene.add_mesh_simple(
        name,
        np.asarray(vertices, dtype=np.float32),
        np.asarray(faces, dtype=np.uint32),
        color=look.rgb if rgb is None else rgb,
        opacity=None if alpha >= 1.0 else alpha,
        flat_shading=kind == mujoco.mjtGeom.mjGEOM_BOX,
        side="double" if kind == mujoco.mjtGeom.mjGEOM_PLANE else "front",
        position=local_pos if position is None else position,
        wxyz=local_quat if wxyz is None else wxyz,
        cast_shadow=shadows,
        receive_shadow=shadows,
    )


class SceneMirror:
    """The viser scene of one MjModel, kept in step with snapshots of its data.

    ``scene`` is a viser ``SceneApi`` (``server.scene``); ``env`` (optional) is the
    :class:`~mj_manipulator.world.environment.Environment` whose pool objects are shown
    only while active; ``shadows`` lets meshes cast and receive shadows (each costs a
    render pass: turn them off for software rendering); ``mesh_cell`` (m) simplifies
    meshes for slow clients; ``geoms`` picks the geoms drawn (default: the visible ones).
    Call :meth:`update` from one thread (the viewer's).
    """

    def __init__(
        self,
        scene: Any,
        model: mujoco.MjModel,
        snapshot: PoseSnapshot,
        *,
        env: Any | None = None,
        root: str = "/mj",
        grid: bool = True,
        shadows: bool = True,
        mesh_cell: float = 0.0,
        geoms: Iterable[int] | None = None,
    ) -> None:
        self.scene = scene
        self.model = model
        self.env = env
        self.root = root
        self.frames: dict[int, Any] = {}
        self.geoms: dict[int, Any] = {}
        by_body: dict[int, list[int]] = {}
        for g in visible_geoms(model) if geoms is None else [int(g) for g in geoms]:
            by_body.setdefault(int(model.geom_bodyid[g]), []).append(g)
        for body, geoms in sorted(by_body.items()):
            self.frames[body] = scene.add_frame(
                body_node_name(root, body),
                show_axes=False,
                position=snapshot.xpos[body],
                wxyz=snapshot.xquat[body],
            )
            for g in geoms:
                name = geom_node_name(root, body, g)
                handle = add_geom_mesh(scene, name, model, g, shadows=shadows, mesh_cell=mesh_cell)
                if handle is not None:
                    self.geoms[g] = handle
        moving = moving_bodies(model)
        self._moving = np.asarray([b for b in moving if b in self.frames], dtype=int)
        self._sent_pos = snapshot.xpos[self._moving].copy()
        self._sent_quat = snapshot.xquat[self._moving].copy()
        self._objects = self._object_bodies(env)
        self._visible: dict[str, bool] = {}
        self.grid = (
            scene.add_grid(
                GRID_NAME, 6.0, 6.0, cell_size=0.1, section_size=1.0, position=(0, 0, 0.001)
            )
            if grid
            else None
        )
        self._contacts: Any | None = None
        self.show_contacts = False
        self.bodies_sent = 0
        self.update_visibility()
        logger.debug("mirrored %d geoms on %d bodies", len(self.geoms), len(self.frames))

    def _object_bodies(self, env: Any | None) -> dict[str, int]:
        if env is None or not hasattr(env, "object_names"):
            return {}
        return {name: int(env.object_body_id(name)) for name in env.object_names()}

    @property
    def moving_body_ids(self) -> np.ndarray:
        """Bodies whose frames :meth:`update` keeps moving."""
        return self._moving.copy()

    def invalidate(self) -> None:
        """Treat every moving body as moved at the next :meth:`update` (a browser connected)."""
        self._sent_pos[:] = np.inf

    def update(self, snapshot: PoseSnapshot) -> int:
        """Send the poses of the bodies that moved since the last update; returns how many."""
        if self._moving.size == 0:
            return 0
        pos = snapshot.xpos[self._moving]
        quat = snapshot.xquat[self._moving]
        moved = np.any(np.abs(pos - self._sent_pos) > POSITION_TOLERANCE, axis=1)
        moved |= np.any(np.abs(quat - self._sent_quat) > ORIENTATION_TOLERANCE, axis=1)
        indices = np.flatnonzero(moved)
        for i in indices:
            frame = self.frames[int(self._moving[i])]
            frame.position = pos[i]
            frame.wxyz = quat[i]
        self._sent_pos[indices] = pos[indices]
        self._sent_quat[indices] = quat[indices]
        self.bodies_sent += len(indices)
        return len(indices)

    def update_visibility(self) -> None:
        """Show active environment objects and hide parked ones."""
        if self.env is None:
            return
        for name, body in self._objects.items():
            frame = self.frames.get(body)
            if frame is None:
                continue
            active = bool(self.env.is_active(name))
            if self._visible.get(name) != active:
                frame.visible = active
                self._visible[name] = active

    def hidden_objects(self) -> list[str]:
        """Environment objects currently not drawn."""
        return sorted(n for n, shown in self._visible.items() if not shown)

    def set_contacts(self, points: np.ndarray) -> None:
        """Draw contact points (an (N, 3) array); an empty array hides them."""
        points = np.asarray(points, dtype=np.float32).reshape(-1, 3)
        if len(points) == 0:
            if self._contacts is not None:
                self._contacts.visible = False
            return
        if self._contacts is None:
            self._contacts = self.scene.add_point_cloud(
                f"{self.root}_contacts",
                points=points,
                colors=CONTACT_RGB,
                point_size=0.012,
                point_shape="circle",
                precision="float32",
            )
        else:
            self._contacts.points = points
            self._contacts.visible = True

    def set_colour(self, geoms: Iterable[int], rgb: tuple[int, int, int] | None) -> None:
        """Recolour geoms (None restores the model's colour)."""
        for g in geoms:
            handle = self.geoms.get(int(g))
            if handle is not None:
                handle.color = geom_look(self.model, int(g)).rgb if rgb is None else rgb

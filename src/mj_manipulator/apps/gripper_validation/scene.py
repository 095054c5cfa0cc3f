"""The bare gripper on a mocap body, fully open, optionally with one catalog object."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from mj_manipulator.apps.gripper_validation.setups import GripperSetup, get_gripper_setup
from mj_manipulator.core.mujoco_model import rigidly_attached, subtree_bodies
from mj_manipulator.core.transforms import (
    make_pose,
    pose_from_pos_quat,
    pose_inverse,
    pose_to_pos_quat,
)
from mj_manipulator.world.objects import ObjectType, add_object_to_spec, get_object_type

__all__ = ["OBJECT_BODY", "PENETRATION_TOLERANCE", "BareGripperScene", "GraspContact"]

#: A contact deeper than this (m) counts as the gripper being in collision with the object.
PENETRATION_TOLERANCE = 1e-4
#: Body name of the catalog object added to the validation scene.
OBJECT_BODY = "validation_object"


def _is_collision_geom(model: mujoco.MjModel, geom: int) -> bool:
    return bool(model.geom_contype[geom] or model.geom_conaffinity[geom])


@dataclass(frozen=True)
class GraspContact:
    """One gripper geom penetrating the object at a sampled grasp."""

    geom: int
    label: str
    penetration: float


class BareGripperScene:
    """A bare, fully open gripper on a mocap body (gravity off), optionally with one catalog
    object whose geometric centre is fixed at the world origin.

    ``place_site(T_world_site)`` teleports the gripper so that its grasp site lands on a pose;
    ``object_contacts()`` lists the gripper geoms that then penetrate the object.
    """

    def __init__(self, setup: str | GripperSetup, object_type: str | ObjectType | None = None):
        self.setup = get_gripper_setup(setup)
        self.object_type = None if object_type is None else get_object_type(object_type)
        spec = self.setup.load_spec()
        if not isinstance(spec, mujoco.MjSpec):
            raise TypeError(
                f"setup.load_spec must return a mujoco.MjSpec, got {type(spec).__name__}"
            )
        mount = spec.body(self.setup.mount_body)
        if mount is None:
            raise ValueError(f"mount_body: no body named {self.setup.mount_body!r} in the spec")
        mount.mocap = True
        spec.option.gravity = np.zeros(3)
        site = spec.site(self.setup.site_name)
        if site is None:
            site = mount.add_site(name=self.setup.site_name)
        site.pos = np.array(self.setup.grasp_site_pos)
        site.quat = np.array(self.setup.grasp_site_quat)
        if self.object_type is not None:
            pose = make_pose(translation=-np.asarray(self.object_type.center))
            add_object_to_spec(spec, self.object_type, OBJECT_BODY, pose, mount="free")
        try:
            self.model = spec.compile()
        except ValueError as exc:  # MuJoCo reports compile errors as ValueError
            raise ValueError(
                f"setup {self.setup.name!r}: the spec does not compile: {exc}"
            ) from exc
        self.data = mujoco.MjData(self.model)
        model = self.model

        self.mount_id = model.body(self.setup.mount_body).id
        self.site_id = model.site(self.setup.site_name).id
        site_body = int(model.site_bodyid[self.site_id])
        if site_body != self.mount_id:
            raise ValueError(
                f"site {self.setup.site_name!r} must be on the mount body "
                f"{self.setup.mount_body!r}, it is on {model.body(site_body).name!r}"
            )
        self.mocap_id = int(model.body_mocapid[self.mount_id])
        self.T_mount_site = pose_from_pos_quat(
            model.site_pos[self.site_id], model.site_quat[self.site_id]
        )
        self._T_site_mount = pose_inverse(self.T_mount_site)

        for joint, value in self.setup.open_qpos.items():
            jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint)
            if jid < 0:
                raise ValueError(f"open_qpos: no joint named {joint!r} in the gripper model")
            self.data.qpos[model.jnt_qposadr[jid]] = float(value)

        gripper_bodies = subtree_bodies(model, self.mount_id)
        geoms = [g for g in range(model.ngeom) if _is_collision_geom(model, g)]
        in_gripper = set(gripper_bodies)
        self.gripper_geoms = np.array([g for g in geoms if model.geom_bodyid[g] in in_gripper])
        self.housing_geoms = np.array(
            [
                g
                for g in self.gripper_geoms
                if rigidly_attached(model, int(model.geom_bodyid[g]), self.mount_id)
            ],
            dtype=int,
        )
        self.left_pad_geoms = self._pad_geoms(
            self.setup.left_pad_body, "left_pad_body", self.setup.left_pad_geoms
        )
        self.right_pad_geoms = self._pad_geoms(
            self.setup.right_pad_body, "right_pad_body", self.setup.right_pad_geoms
        )
        if self.object_type is not None:
            body = model.body(OBJECT_BODY).id
            self.object_geoms = np.array([g for g in geoms if model.geom_bodyid[g] == body])
        else:
            self.object_geoms = np.zeros(0, dtype=int)
        self._is_gripper = np.zeros(model.ngeom, dtype=bool)
        self._is_gripper[self.gripper_geoms] = True
        self._is_object = np.zeros(model.ngeom, dtype=bool)
        self._is_object[self.object_geoms] = True
        self.place_site(np.eye(4))

    def _pad_geoms(self, body_name: str, what: str, names: tuple[str, ...] = ()) -> np.ndarray:
        model = self.model
        bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body_name)
        if bid < 0:
            raise ValueError(f"{what}: no body named {body_name!r} in the gripper model")
        on_body = [g for g in self.gripper_geoms if model.geom_bodyid[g] == bid]
        if names:
            named = {model.geom(int(g)).name: int(g) for g in on_body}
            missing = [n for n in names if n not in named]
            if missing:
                raise ValueError(f"{what}: body {body_name!r} has no collision geoms {missing}")
            return np.array([named[n] for n in names], dtype=int)
        primitive = [g for g in on_body if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH]
        chosen = primitive or on_body
        if not chosen:
            raise ValueError(f"{what}: body {body_name!r} has no collision geoms")
        return np.array(chosen, dtype=int)

    def geom_label(self, geom: int) -> str:
        """Readable name of a geom: its name, else ``body:type`` (plus the mesh name)."""
        model = self.model
        name = model.geom(geom).name
        if name:
            return name
        body = model.body(model.geom_bodyid[geom]).name
        kind = mujoco.mjtGeom(model.geom_type[geom]).name.removeprefix("mjGEOM_").lower()
        if model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_MESH:
            kind = f"mesh {model.mesh(model.geom_dataid[geom]).name}"
        index = geom - int(model.body_geomadr[model.geom_bodyid[geom]])
        return f"{body}:{kind}#{index}"

    def site_pose(self) -> np.ndarray:
        """Current world pose (4x4) of the grasp site."""
        T = np.eye(4)
        T[:3, :3] = self.data.site_xmat[self.site_id].reshape(3, 3)
        T[:3, 3] = self.data.site_xpos[self.site_id]
        return T

    def mount_pose_for(self, T_world_site) -> np.ndarray:
        """World pose of the mount body that puts the grasp site at ``T_world_site``."""
        return np.asarray(T_world_site, dtype=float) @ self._T_site_mount

    def place_site(self, T_world_site) -> None:
        """Teleport the gripper so its grasp site is at ``T_world_site`` and run ``mj_forward``."""
        pos, quat = pose_to_pos_quat(self.mount_pose_for(T_world_site))
        self.data.mocap_pos[self.mocap_id] = pos
        self.data.mocap_quat[self.mocap_id] = quat
        mujoco.mj_forward(self.model, self.data)

    def object_contacts(self, tolerance: float = PENETRATION_TOLERANCE) -> list[GraspContact]:
        """Gripper geoms penetrating the object deeper than ``tolerance``, deepest first.

        Each geom appears once, with its deepest contact.
        """
        n = self.data.ncon
        if n == 0 or len(self.object_geoms) == 0:
            return []
        pairs = self.data.contact.geom[:n]
        dist = self.data.contact.dist[:n]
        first_obj = self._is_object[pairs[:, 0]] & self._is_gripper[pairs[:, 1]]
        second_obj = self._is_object[pairs[:, 1]] & self._is_gripper[pairs[:, 0]]
        hits = (first_obj | second_obj) & (dist < -tolerance)
        deepest: dict[int, float] = {}
        for i in np.flatnonzero(hits):
            g = int(pairs[i, 1] if first_obj[i] else pairs[i, 0])
            deepest[g] = max(deepest.get(g, 0.0), float(-dist[i]))
        contacts = [GraspContact(g, self.geom_label(g), depth) for g, depth in deepest.items()]
        contacts.sort(key=lambda c: -c.penetration)
        return contacts

"""Check a parallel-jaw gripper's declared constants and grasp templates against its MuJoCo model.

The check runs on the *bare* gripper: its root body becomes a mocap body (so it can be
teleported), gravity is off, the fingers are set fully open and only ``mj_forward`` is called,
so nothing ever moves by itself. Two kinds of evidence are collected:

1. Geometry, measured in the ``grasp_site`` frame (z approach, y opening) from the compiled
   collision geoms (meshes through their vertices, i.e. the convex hull MuJoCo collides with):

   * the pad centre along the approach (the measured ``FINGER_LENGTH``),
   * the gap between the pads' inner faces (the measured ``MAX_APERTURE``),
   * the forward-most point of the housing (every collision geom rigidly fixed to the root
     body, i.e. with no joint in between), which must coincide with the site: the site is the
     palm,
   * the housing front measured from the root body (the measured ``PALM_OFFSET_FROM_MOUNT``),
   * that the pads separate along the site's y axis.

2. A deterministic sweep: for every catalog object and every grasp template of the hand that
   applies to its shape, ``samples`` poses are drawn from a generator seeded by
   ``(seed, object name, template index)``; the open gripper's grasp site is teleported to each
   pose with the object's centre at the world origin, and every gripper-object contact deeper
   than ``PENETRATION_TOLERANCE`` counts as a collision. The pads' midpoint must also lie inside
   the object (the object is between the pads).

The gripper passes when every check holds: all constants within ``CONSTANT_TOLERANCE`` (1 mm)
and no sampled grasp in collision.
"""

from __future__ import annotations

import dataclasses
import logging
import zlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from mj_manipulator.core.mujoco_model import rigidly_attached, subtree_bodies
from mj_manipulator.core.transforms import (
    make_pose,
    pose_from_pos_quat,
    pose_inverse,
    pose_to_pos_quat,
    quat_to_matrix,
)
from mj_manipulator.grippers import franka, robotiq
from mj_manipulator.grippers._robotiq_2f85_trajectory import (
    ROBOTIQ_2F85_TRAJECTORY,
    ROBOTIQ_2F85_TRAJECTORY_JOINTS,
)
from mj_manipulator.tsr.hands import ParallelJawGripper, get_hand
from mj_manipulator.tsr.template import TSRTemplate
from mj_manipulator.world.objects import (
    ObjectType,
    add_object_to_spec,
    get_object_type,
    object_types,
)

__all__ = [
    "CONSTANT_TOLERANCE",
    "PENETRATION_TOLERANCE",
    "BareGripperScene",
    "Check",
    "GeometryMeasurement",
    "GraspContact",
    "GripperSetup",
    "LabelledTemplate",
    "TemplateSweep",
    "ValidationReport",
    "geom_support",
    "get_gripper_setup",
    "grasp_templates_for",
    "gripper_setups",
    "measure_gripper_geometry",
    "register_gripper_setup",
    "sample_template_poses",
    "validate_gripper",
]

logger = logging.getLogger(__name__)

#: Largest allowed difference between a declared constant and its measured value (m).
CONSTANT_TOLERANCE = 1e-3
#: A contact deeper than this (m) counts as the gripper being in collision with the object.
PENETRATION_TOLERANCE = 1e-4
#: Body name of the catalog object added to the validation scene.
OBJECT_BODY = "validation_object"


# ---------------------------------------------------------------------------------- registry


@dataclass(frozen=True)
class GripperSetup:
    """How to build one bare gripper for validation: spec loader, grasp site, hand, open pose.

    ``load_spec`` returns the gripper's own MjSpec (root body ``mount_body`` directly under the
    world). The validator puts a site ``site_name`` on ``mount_body`` at ``grasp_site_pos`` /
    ``grasp_site_quat`` (replacing the pose of an existing site of that name). The pads are the
    collision geoms of ``left_pad_body`` / ``right_pad_body`` (their primitive geoms when they
    have any, otherwise all of them). ``open_qpos`` sets the mechanism joints to fully open.
    ``hand_overrides`` go to :func:`~mj_manipulator.tsr.hands.get_hand` (e.g. to try a
    different ``finger_length``).
    """

    name: str
    hand_type: str
    load_spec: Callable[[], mujoco.MjSpec]
    mount_body: str
    grasp_site_pos: tuple[float, float, float]
    grasp_site_quat: tuple[float, float, float, float]
    left_pad_body: str
    right_pad_body: str
    open_qpos: Mapping[str, float] = field(default_factory=dict)
    hand_overrides: Mapping[str, float] = field(default_factory=dict)
    site_name: str = "grasp_site"

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"name must be a non-empty str, got {self.name!r}")
        if not callable(self.load_spec):
            raise TypeError(f"load_spec must be callable, got {type(self.load_spec).__name__}")
        pos = np.asarray(self.grasp_site_pos, dtype=float)
        quat = np.asarray(self.grasp_site_quat, dtype=float)
        if pos.shape != (3,) or not np.all(np.isfinite(pos)):
            raise ValueError(f"grasp_site_pos must be 3 finite numbers, got {self.grasp_site_pos}")
        if quat.shape != (4,) or not np.isfinite(quat).all() or np.linalg.norm(quat) < 1e-9:
            raise ValueError(
                f"grasp_site_quat must be a non-zero (w, x, y, z) quaternion, "
                f"got {self.grasp_site_quat}"
            )
        object.__setattr__(self, "grasp_site_pos", tuple(float(v) for v in pos))
        object.__setattr__(self, "grasp_site_quat", tuple(float(v) for v in quat))
        object.__setattr__(self, "open_qpos", dict(self.open_qpos))
        object.__setattr__(self, "hand_overrides", dict(self.hand_overrides))

    def hand(self) -> ParallelJawGripper:
        """The grasp-template generator whose declared constants are being checked."""
        return get_hand(self.hand_type, **self.hand_overrides)

    def with_site_moved(self, forward: float) -> GripperSetup:
        """A copy with the grasp site moved ``forward`` metres along its own approach axis."""
        approach = quat_to_matrix(self.grasp_site_quat)[:, 2]
        pos = np.asarray(self.grasp_site_pos) + float(forward) * approach
        return dataclasses.replace(self, grasp_site_pos=tuple(pos))

    def with_hand_overrides(self, **overrides: float) -> GripperSetup:
        """A copy whose hand is built with these constructor overrides (e.g. finger_length)."""
        return dataclasses.replace(self, hand_overrides={**self.hand_overrides, **overrides})


def _load_franka_hand_spec() -> mujoco.MjSpec:
    from mj_manipulator.world.menagerie import menagerie_file

    return mujoco.MjSpec.from_file(str(menagerie_file("franka_emika_panda", "hand.xml")))


_SETUPS: dict[str, GripperSetup] = {
    "franka": GripperSetup(
        name="franka",
        hand_type="franka",
        load_spec=_load_franka_hand_spec,
        mount_body=franka.FRANKA_HAND_BODY,
        grasp_site_pos=(0.0, 0.0, franka.FRANKA_PALM_OFFSET_FROM_HAND),
        grasp_site_quat=(1.0, 0.0, 0.0, 0.0),
        left_pad_body="left_finger",
        right_pad_body="right_finger",
        open_qpos={
            "finger_joint1": franka.FRANKA_FINGER_TRAVEL,
            "finger_joint2": franka.FRANKA_FINGER_TRAVEL,
        },
    ),
    "robotiq_2f85": GripperSetup(
        name="robotiq_2f85",
        hand_type="robotiq_2f85",
        load_spec=robotiq.load_robotiq_2f85_spec,
        mount_body=robotiq.ROBOTIQ_2F85_MOUNT_BODY,
        grasp_site_pos=(0.0, 0.0, robotiq.ROBOTIQ_2F85_PALM_OFFSET_FROM_MOUNT),
        # base_mount opens the fingers along x: -90 degrees about z maps the palm's y onto it.
        grasp_site_quat=(float(np.sqrt(0.5)), 0.0, 0.0, -float(np.sqrt(0.5))),
        left_pad_body="left_pad",
        right_pad_body="right_pad",
        open_qpos=dict(
            zip(ROBOTIQ_2F85_TRAJECTORY_JOINTS, ROBOTIQ_2F85_TRAJECTORY[0, 1:], strict=True)
        ),
    ),
}


def gripper_setups() -> list[str]:
    """Names of the registered bare-gripper setups, sorted."""
    return sorted(_SETUPS)


def get_gripper_setup(name: str | GripperSetup) -> GripperSetup:
    """The registered setup called ``name``; a GripperSetup passes through unchanged."""
    if isinstance(name, GripperSetup):
        return name
    if not isinstance(name, str):
        raise TypeError(f"name must be a gripper name (str), got {type(name).__name__}")
    try:
        return _SETUPS[name]
    except KeyError:
        raise ValueError(
            f"unknown gripper {name!r}; known grippers: {', '.join(gripper_setups())}"
        ) from None


def register_gripper_setup(setup: GripperSetup, *, replace: bool = False) -> None:
    """Add a bare-gripper setup to the registry (``replace`` to overwrite one)."""
    if not isinstance(setup, GripperSetup):
        raise TypeError(f"setup must be a GripperSetup, got {type(setup).__name__}")
    if setup.name in _SETUPS and not replace:
        raise ValueError(f"gripper {setup.name!r} is already registered (pass replace=True)")
    _SETUPS[setup.name] = setup


# ---------------------------------------------------------------------------------- geometry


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
        spec.option.gravity = [0.0, 0.0, 0.0]
        site = spec.site(self.setup.site_name)
        if site is None:
            site = mount.add_site(name=self.setup.site_name)
        site.pos = list(self.setup.grasp_site_pos)
        site.quat = list(self.setup.grasp_site_quat)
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
        self.left_pad_geoms = self._pad_geoms(self.setup.left_pad_body, "left_pad_body")
        self.right_pad_geoms = self._pad_geoms(self.setup.right_pad_body, "right_pad_body")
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

    def _pad_geoms(self, body_name: str, what: str) -> np.ndarray:
        model = self.model
        bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body_name)
        if bid < 0:
            raise ValueError(f"{what}: no body named {body_name!r} in the gripper model")
        on_body = [g for g in self.gripper_geoms if model.geom_bodyid[g] == bid]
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
    separation = tuple(float(v) for v in np.abs(left - right))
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
        pad_midpoint_in_site=tuple(float(v) for v in 0.5 * (left + right)),
        opening_axis="xy"[k],
    )


# ---------------------------------------------------------------------------------- templates


@dataclass(frozen=True)
class LabelledTemplate:
    """A grasp template with a label unique within its object (``name#k`` for repeats)."""

    label: str
    template: TSRTemplate


def grasp_templates_for(
    hand: ParallelJawGripper, object_type: str | ObjectType
) -> tuple[list[LabelledTemplate], list[str]]:
    """All grasp templates of ``hand`` for an object's shape, and the generators that gave none.

    Templates are in the object's centre frame (as the hand produces them).
    """
    obj = get_object_type(object_type)
    if obj.shape == "cylinder":
        generators = {
            "grasp_cylinder_side": lambda: hand.grasp_cylinder_side(obj.radius, obj.height),
            "grasp_cylinder_top": lambda: hand.grasp_cylinder_top(obj.radius, obj.height),
            "grasp_cylinder_bottom": lambda: hand.grasp_cylinder_bottom(obj.radius, obj.height),
        }
    elif obj.shape == "box":
        h = obj.half_extents
        generators = {
            "grasp_box_face_x": lambda: hand.grasp_box_face_x(h),
            "grasp_box_face_y": lambda: hand.grasp_box_face_y(h),
            "grasp_box_top": lambda: hand.grasp_box_top(h),
            "grasp_box_bottom": lambda: hand.grasp_box_bottom(h),
        }
    elif obj.shape == "sphere":
        generators = {"grasp_sphere": lambda: hand.grasp_sphere(obj.radius)}
    else:  # pragma: no cover - ObjectType validates its shape
        raise ValueError(f"object_type: unsupported shape {obj.shape!r}")
    labelled: list[LabelledTemplate] = []
    empty: list[str] = []
    seen: dict[str, int] = {}
    for generator_name, make in generators.items():
        templates = make()
        if not templates:
            empty.append(generator_name)
        for template in templates:
            k = seen.get(template.name, 0)
            seen[template.name] = k + 1
            labelled.append(LabelledTemplate(f"{template.name}#{k}", template))
    return labelled, empty


def sample_template_poses(
    template: TSRTemplate, object_name: str, index: int, samples: int, seed: int
) -> np.ndarray:
    """``samples`` palm poses (n, 4, 4) of a template with the object centre at the identity.

    The generator is seeded by ``(seed, object name, template index)``, so a template's samples
    do not change when other objects or templates are added or left out.
    """
    key = [int(seed), zlib.crc32(object_name.encode()), int(index)]
    return template.in_object_frame().sample_batch(np.random.default_rng(key), samples)


def _inside_object(obj: ObjectType, points: np.ndarray) -> np.ndarray:
    """Which points (n, 3), in the object's centre frame, lie inside the object."""
    if obj.shape == "cylinder":
        radial = np.hypot(points[:, 0], points[:, 1]) <= obj.radius
        return radial & (np.abs(points[:, 2]) <= 0.5 * obj.height)
    if obj.shape == "box":
        return np.all(np.abs(points) <= np.asarray(obj.half_extents), axis=1)
    return np.linalg.norm(points, axis=1) <= obj.radius


# ---------------------------------------------------------------------------------- report


@dataclass(frozen=True)
class Check:
    """One pass/fail line of a validation report."""

    name: str
    passed: bool
    message: str


@dataclass(frozen=True)
class TemplateSweep:
    """Collision results of the sampled grasps of one template on one object."""

    object_name: str
    template: str
    samples: int
    collisions: int
    straddled: int
    worst_penetration: float = 0.0
    worst_geom: str = ""

    @property
    def passed(self) -> bool:
        """True when no sample collides and the object is between the pads in every sample."""
        return self.collisions == 0 and self.straddled == self.samples

    def line(self) -> str:
        """One human-readable summary line."""
        mark = "PASS" if self.passed else "FAIL"
        text = (
            f"[{mark}] {self.object_name} / {self.template}: "
            f"{self.collisions}/{self.samples} in collision, "
            f"object between the pads in {self.straddled}/{self.samples}"
        )
        if self.collisions:
            text += f"; worst {self.worst_penetration * 1e3:.1f} mm by {self.worst_geom}"
        return text


@dataclass(frozen=True)
class ValidationReport:
    """Everything :func:`validate_gripper` found; ``passed`` is the overall verdict."""

    gripper: str
    hand_type: str
    samples: int
    seed: int
    geometry: GeometryMeasurement
    checks: tuple[Check, ...]
    sweeps: tuple[TemplateSweep, ...]
    skipped: tuple[str, ...] = ()

    @property
    def total_samples(self) -> int:
        """Number of sampled grasps across all templates."""
        return sum(s.samples for s in self.sweeps)

    @property
    def total_collisions(self) -> int:
        """Number of sampled grasps in which the gripper penetrates the object."""
        return sum(s.collisions for s in self.sweeps)

    @property
    def total_straddled(self) -> int:
        """Number of sampled grasps with the object between the pads."""
        return sum(s.straddled for s in self.sweeps)

    @property
    def passed(self) -> bool:
        """True when every geometry check and every template sweep passed."""
        return all(c.passed for c in self.checks) and all(s.passed for s in self.sweeps)

    def check(self, name: str) -> Check:
        """The geometry check called ``name`` (e.g. ``"FINGER_LENGTH"``)."""
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(f"no check named {name!r}; checks: {[c.name for c in self.checks]}")

    def failures(self) -> list[str]:
        """Messages of the failed checks, then the failed template sweeps."""
        return [c.message for c in self.checks if not c.passed] + [
            s.line() for s in self.sweeps if not s.passed
        ]

    def result_line(self) -> str:
        """The closing ``RESULT: PASS ✓ — …`` or ``RESULT: FAIL ✗ — …`` line."""
        n, hit = self.total_samples, self.total_collisions
        if self.passed:
            return (
                f"RESULT: PASS ✓ — {hit}/{n} grasps in collision, declared FINGER_LENGTH "
                f"within {CONSTANT_TOLERANCE * 1e3:.0f} mm of the measured pad centre, declared "
                f"MAX_APERTURE within {CONSTANT_TOLERANCE * 1e3:.0f} mm of the measured "
                "inner-face gap"
            )
        problems = [f"{hit}/{n} grasps in collision"]
        if self.total_straddled != n:
            problems.append(f"object outside the pads in {n - self.total_straddled}/{n}")
        problems += [f"{c.name} wrong" for c in self.checks if not c.passed]
        return "RESULT: FAIL ✗ — " + ", ".join(problems)

    def to_text(self) -> str:
        """The human summary printed by ``scripts/validate_gripper.py``."""
        lines = [
            f"Gripper {self.gripper!r} (hand type {self.hand_type!r})",
            "Geometry, fully open, in the grasp_site frame:",
        ]
        lines += [f"  [{'PASS' if c.passed else 'FAIL'}] {c.message}" for c in self.checks]
        lines.append(f"Grasp sweep ({self.samples} samples per template, seed {self.seed}):")
        lines += [f"  {s.line()}" for s in self.sweeps]
        lines += [f"  [note] {s}" for s in self.skipped]
        lines.append(self.result_line())
        return "\n".join(lines)


def _mm(value: float) -> str:
    return f"{round(value * 1e3, 1) + 0.0:.1f} mm"  # + 0.0 turns -0.0 into 0.0


def _signed_mm(value: float) -> str:
    return f"{round(value * 1e3, 1) + 0.0:+.1f} mm"


def _geometry_checks(hand: ParallelJawGripper, g: GeometryMeasurement) -> list[Check]:
    tol = CONSTANT_TOLERANCE
    checks = []
    sx, sy, _ = g.pad_separation_xyz
    if g.opening_axis == "y":
        checks.append(
            Check(
                "opening axis",
                True,
                f"opening axis: the pads separate along grasp_site y "
                f"({_mm(sy)}; {_mm(sx)} along x)",
            )
        )
    else:
        checks.append(
            Check(
                "opening axis",
                False,
                f"opening axis: the pads separate along grasp_site x ({_mm(sx)}), not y "
                f"({_mm(sy)}) — rotate grasp_site by 90° about its z axis",
            )
        )

    front = g.housing_front
    if abs(front) <= tol:
        checks.append(
            Check(
                "housing",
                True,
                f"housing: forward-most point {_mm(front)} from grasp_site "
                f"({g.housing_front_geom}) — the site is at the palm",
            )
        )
    elif front > 0:
        checks.append(
            Check(
                "housing",
                False,
                f"housing intrudes {_mm(front)} past grasp_site ({g.housing_front_geom}) — "
                f"move grasp_site forward by {_mm(front)}",
            )
        )
    else:
        checks.append(
            Check(
                "housing",
                False,
                f"housing: grasp_site is {_mm(-front)} ahead of the housing's forward-most point "
                f"({g.housing_front_geom}) — move grasp_site back by {_mm(-front)} to the palm",
            )
        )
    site_hint = ""
    if abs(front) > tol:
        site_hint = (
            f" (after moving grasp_site to the palm it measures {g.finger_length - front:.4f} m)"
        )

    aperture_what = "inner-face gap"
    if g.opening_axis != "y":
        aperture_what += f" (along grasp_site {g.opening_axis})"
    for name, declared, measured, what, hint in (
        ("FINGER_LENGTH", hand.finger_length, g.finger_length, "pad centre", site_hint),
        ("MAX_APERTURE", hand.max_aperture, g.max_aperture, aperture_what, ""),
        (
            "PALM_OFFSET_FROM_MOUNT",
            hand.palm_offset_from_mount,
            g.palm_offset_from_mount,
            "housing front from the mount origin",
            "",
        ),
    ):
        delta = declared - measured
        if abs(delta) <= tol:
            message = (
                f"{name}: declared {_mm(declared)}, measured {what} {_mm(measured)} "
                f"(Δ {_signed_mm(delta)})"
            )
            checks.append(Check(name, True, message))
        else:
            message = (
                f"{name}: declared {declared:.4f} m but the measured {what} is "
                f"{measured:.4f} m (off by {_signed_mm(delta)}) — set {name} = "
                f"{measured:.4f}{hint}"
            )
            checks.append(Check(name, False, message))
    return checks


def _sweep_object(
    setup: GripperSetup,
    hand: ParallelJawGripper,
    object_name: str,
    samples: int,
    seed: int,
) -> tuple[list[TemplateSweep], list[str]]:
    obj = get_object_type(object_name)
    templates, empty = grasp_templates_for(hand, obj)
    notes = [
        f"{object_name}: {name} gives no template (too wide for the open hand, "
        "or its faces out of the pads' reach)"
        for name in empty
    ]
    if not templates:
        return [], notes
    scene = BareGripperScene(setup, obj)
    scene.place_site(np.eye(4))
    midpoint = np.append(np.asarray(measure_gripper_geometry(scene).pad_midpoint_in_site), 1.0)
    sweeps = []
    for index, item in enumerate(templates):
        poses = sample_template_poses(item.template, object_name, index, samples, seed)
        inside = _inside_object(obj, (poses @ midpoint)[:, :3])
        collisions, worst, worst_geom = 0, 0.0, ""
        for T in poses:
            scene.place_site(T)
            contacts = scene.object_contacts()
            if contacts:
                collisions += 1
                if contacts[0].penetration > worst:
                    worst, worst_geom = contacts[0].penetration, contacts[0].label
        sweeps.append(
            TemplateSweep(
                object_name=object_name,
                template=item.label,
                samples=samples,
                collisions=collisions,
                straddled=int(np.count_nonzero(inside)),
                worst_penetration=worst,
                worst_geom=worst_geom,
            )
        )
    return sweeps, notes


def validate_gripper(
    name: str | GripperSetup,
    *,
    samples: int = 50,
    seed: int = 0,
    objects: Sequence[str] | None = None,
) -> ValidationReport:
    """Measure a bare gripper's geometry, compare it with its hand's declared constants and
    sweep sampled grasps of every template over catalog objects (default: every graspable one).
    """
    setup = get_gripper_setup(name)
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise ValueError(f"samples must be a positive integer, got {samples!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    if objects is None:
        objects = object_types("graspable")
    elif isinstance(objects, str):
        raise TypeError("objects must be a sequence of object type names, not one str")
    objects = [get_object_type(o).name for o in objects]

    hand = setup.hand()
    scene = BareGripperScene(setup)
    geometry = measure_gripper_geometry(scene)
    checks = _geometry_checks(hand, geometry)
    sweeps: list[TemplateSweep] = []
    notes: list[str] = []
    for object_name in objects:
        found, skipped = _sweep_object(setup, hand, object_name, int(samples), int(seed))
        sweeps += found
        notes += skipped
    report = ValidationReport(
        gripper=setup.name,
        hand_type=setup.hand_type,
        samples=int(samples),
        seed=int(seed),
        geometry=geometry,
        checks=tuple(checks),
        sweeps=tuple(sweeps),
        skipped=tuple(notes),
    )
    logger.info("%s: %s", setup.name, report.result_line())
    return report

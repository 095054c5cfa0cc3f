"""Building blocks of the built-in robot models: shapes, inertias, joints and link chains.

A robot module describes its links as data (:class:`Link`: frame, joint, inertia, collision
and visual :class:`Shape`\\ s) and hands the chain to :func:`add_chain`, which adds the bodies
to an ``mujoco.MjSpec``; :mod:`.actuation` adds servos, tendons and couplings, :mod:`.scene`
the floor and lights. Collision geoms go to group 3 and visual geoms to group 2 with
contype = conaffinity = 0, the layout of the MuJoCo Menagerie models. Visual geoms carry no
mass: every body gets an explicit inertia.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace

import mujoco
import numpy as np

#: Geom group of collision geoms (hidden by default in the viewer, as in the Menagerie).
COLLISION_GROUP = 3
#: Geom group of visual geoms.
VISUAL_GROUP = 2
#: Colour of collision geoms when they are made visible.
COLLISION_RGBA = (0.5, 0.5, 0.5, 1.0)

_GEOM_TYPES = {
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
    "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "box": mujoco.mjtGeom.mjGEOM_BOX,
}

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


def f64(*values: float) -> np.ndarray:
    """The values as a float64 array (what the MjSpec vector attributes take)."""
    return np.array(values, dtype=float)


def _snap(value: float) -> float:
    """``value`` with rounding noise removed around 0, ±1 and ±sqrt(0.5)."""
    for target in (0.0, 1.0, -1.0, math.sqrt(0.5), -math.sqrt(0.5)):
        if abs(value - target) < 1e-12:
            return target
    return value


def quat_about(axis: str, degrees: float) -> Quat:
    """Unit quaternion (w, x, y, z) of a rotation by ``degrees`` about ``"x"``, ``"y"`` or ``"z"``.

    Multiples of 90° come out with exact zeros and exact ``sqrt(0.5)`` entries, so the
    joint axes of the compiled model are exact and analytic IK decompositions hold.
    """
    half = math.radians(degrees) / 2.0
    quat = [_snap(math.cos(half)), 0.0, 0.0, 0.0]
    quat["xyz".index(axis) + 1] = _snap(math.sin(half))
    return (quat[0], quat[1], quat[2], quat[3])


@dataclass(frozen=True)
class Shape:
    """One primitive geom: a sphere, capsule, cylinder (``a`` to ``b``, radius) or box."""

    kind: str
    a: Vec3
    b: Vec3 | None = None
    radius: float = 0.0
    half: Vec3 | None = None
    quat: Quat = (1.0, 0.0, 0.0, 0.0)
    #: Colour index into the robot's palette (visual geoms only).
    colour: int = 0
    name: str = ""

    def __post_init__(self) -> None:
        if self.kind not in _GEOM_TYPES:
            raise ValueError(f"shape kind must be one of {list(_GEOM_TYPES)}, got {self.kind!r}")


def capsule(a: Vec3, b: Vec3, radius: float, colour: int = 0, name: str = "") -> Shape:
    """Capsule of ``radius`` around the segment ``a`` -> ``b``."""
    return Shape("capsule", a, b, radius, colour=colour, name=name)


def cylinder(a: Vec3, b: Vec3, radius: float, colour: int = 0, name: str = "") -> Shape:
    """Flat-ended cylinder of ``radius`` from ``a`` to ``b``."""
    return Shape("cylinder", a, b, radius, colour=colour, name=name)


def sphere(centre: Vec3, radius: float, colour: int = 0, name: str = "") -> Shape:
    """Sphere of ``radius`` at ``centre``."""
    return Shape("sphere", centre, None, radius, colour=colour, name=name)


def box(
    centre: Vec3, half: Vec3, colour: int = 0, quat: Quat = (1.0, 0.0, 0.0, 0.0), name: str = ""
) -> Shape:
    """Box with half-sizes ``half`` at ``centre`` (rotated by ``quat``)."""
    return Shape("box", centre, None, 0.0, half, quat, colour, name)


def recolour(shapes: Iterable[Shape], colour: int) -> tuple[Shape, ...]:
    """The same shapes with one palette colour (e.g. visual copies of collision shapes)."""
    return tuple(replace(s, colour=colour, name="") for s in shapes)


@dataclass(frozen=True)
class Inertia:
    """Mass (kg), centre of mass and inertia (kg m²) in the body frame.

    ``moments`` is either the three principal moments (with ``quat`` the principal axes)
    or the six entries ``Ixx, Iyy, Izz, Ixy, Ixz, Iyz`` of the full tensor.
    """

    mass: float
    com: Vec3
    moments: tuple[float, ...]
    quat: Quat = (1.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Joint:
    """A hinge (or slide) joint of a link, with its limits and passive dynamics."""

    name: str
    lower: float
    upper: float
    axis: Vec3 = (0.0, 0.0, 1.0)
    armature: float = 0.0
    damping: float = 0.0
    slide: bool = False
    pos: Vec3 = (0.0, 0.0, 0.0)
    #: Passive spring towards q = 0 (N m/rad or N/m).
    stiffness: float = 0.0


@dataclass(frozen=True)
class Link:
    """One body of a chain: its frame in the parent, joint, inertia and shapes."""

    name: str
    pos: Vec3
    quat: Quat
    inertia: Inertia
    joint: Joint | None = None
    collision: tuple[Shape, ...] = ()
    visual: tuple[Shape, ...] = ()
    #: Name of the parent body; None means the previous link of the chain.
    parent: str | None = None
    sites: tuple[tuple[str, Vec3, Quat], ...] = ()


@dataclass
class Palette:
    """Visual colours of one robot, indexed by :attr:`Shape.colour`."""

    colours: Sequence[tuple[float, float, float, float]]


def add_shape(
    body: mujoco.MjsBody,
    shape: Shape,
    *,
    visual: bool,
    rgba: Sequence[float] = COLLISION_RGBA,
    name: str = "",
) -> mujoco.MjsGeom:
    """Add ``shape`` to ``body`` as a collision geom or (``visual``) a massless visual geom."""
    geom = body.add_geom()
    geom.type = _GEOM_TYPES[shape.kind]
    if shape.name or name:
        geom.name = shape.name or name
    if shape.kind in ("capsule", "cylinder"):
        if shape.b is None:
            raise ValueError(f"{shape.kind} needs both end points")
        geom.fromto = f64(*shape.a, *shape.b)
        geom.size = f64(shape.radius, 0.0, 0.0)
    elif shape.kind == "sphere":
        geom.pos = f64(*shape.a)
        geom.size = f64(shape.radius, 0.0, 0.0)
    else:
        if shape.half is None:
            raise ValueError("box needs half sizes")
        geom.pos = f64(*shape.a)
        geom.quat = f64(*shape.quat)
        geom.size = f64(*shape.half)
    geom.rgba = np.asarray(rgba, dtype=np.float32)
    if visual:
        geom.contype = 0
        geom.conaffinity = 0
        geom.group = VISUAL_GROUP
        geom.mass = 0.0
        geom.density = 0.0
    else:
        geom.group = COLLISION_GROUP
    return geom


def add_chain(
    spec: mujoco.MjSpec,
    parent: mujoco.MjsBody,
    links: Iterable[Link],
    palette: Palette,
) -> dict[str, mujoco.MjsBody]:
    """Add ``links`` below ``parent``, each below the previous one unless it names a parent.

    A named parent is looked up among the links added so far, then in ``spec``.
    """
    bodies: dict[str, mujoco.MjsBody] = {}
    previous = parent
    for link in links:
        mount = previous if link.parent is None else bodies.get(link.parent, spec.body(link.parent))
        if mount is None:
            raise ValueError(f"link {link.name!r}: no parent body named {link.parent!r}")
        body = mount.add_body(name=link.name, pos=list(link.pos), quat=list(link.quat))
        _set_inertia(body, link.inertia)
        if link.joint is not None:
            _add_joint(body, link.joint)
        for shape in link.collision:
            add_shape(body, shape, visual=False)
        for shape in link.visual:
            add_shape(body, shape, visual=True, rgba=palette.colours[shape.colour])
        for site_name, pos, quat in link.sites:
            site = body.add_site(name=site_name, pos=list(pos), quat=list(quat))
            site.size = f64(0.001, 0.001, 0.001)
            site.group = 4
        bodies[link.name] = body
        previous = body
    return bodies


def _set_inertia(body: mujoco.MjsBody, inertia: Inertia) -> None:
    body.explicitinertial = True
    body.mass = inertia.mass
    body.ipos = f64(*inertia.com)
    if len(inertia.moments) == 6:
        body.fullinertia = f64(*inertia.moments)
    elif len(inertia.moments) == 3:
        body.inertia = f64(*inertia.moments)
        body.iquat = f64(*inertia.quat)
    else:
        raise ValueError(f"moments must have 3 or 6 entries, got {len(inertia.moments)}")


def _add_joint(body: mujoco.MjsBody, joint: Joint) -> mujoco.MjsJoint:
    jnt = body.add_joint()
    jnt.name = joint.name
    jnt.type = mujoco.mjtJoint.mjJNT_SLIDE if joint.slide else mujoco.mjtJoint.mjJNT_HINGE
    jnt.axis = f64(*joint.axis)
    jnt.pos = f64(*joint.pos)
    jnt.range = f64(joint.lower, joint.upper)
    jnt.limited = mujoco.mjtLimited.mjLIMITED_TRUE
    jnt.armature = joint.armature
    jnt.damping = f64(joint.damping, 0.0, 0.0)
    if joint.stiffness:
        jnt.stiffness = f64(joint.stiffness, 0.0, 0.0)
    return jnt


def add_excludes(spec: mujoco.MjSpec, pairs: Iterable[tuple[str, str]]) -> None:
    """Exclude contacts between each pair of bodies."""
    for first, second in pairs:
        exclude = spec.add_exclude()
        exclude.bodyname1 = first
        exclude.bodyname2 = second


def add_key(spec: mujoco.MjSpec, name: str, qpos: Sequence[float], ctrl: Sequence[float]) -> None:
    """Add a keyframe with joint positions and actuator controls."""
    key = spec.add_key()
    key.name = name
    key.qpos = [float(v) for v in qpos]
    key.ctrl = [float(v) for v in ctrl]


def new_robot_spec(model_name: str) -> mujoco.MjSpec:
    """An empty spec with the options the Menagerie robots use (radians, implicitfast)."""
    spec = mujoco.MjSpec()
    spec.modelname = model_name
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    return spec

"""KUKA LBR iiwa 14 R820 with a bare flange, built from primitives (Menagerie names).

Kinematics, joint limits, the position servos (``actuator1`` .. ``actuator7``, kp 2000,
kd 200, no force limit), the link masses and inertias, the contact excludes and the
``home`` keyframe are those of the Menagerie ``kuka_iiwa_14``; ``attachment_site`` sits on
the flange of ``link7`` (z = 0.045, z outwards) like the Menagerie one.

Collision geometry: the Menagerie collides the iiwa through spheres; here each link is a
short chain of cylinders, capsules and spheres fitted around the Menagerie visual meshes
(the real outer surface). Visual geoms are the same primitives, orange on links 2, 4 and
6, grey elsewhere.
"""

from __future__ import annotations

import math

import mujoco

from mj_manipulator.world.models.actuation import Servo, add_servos
from mj_manipulator.world.models.parts import (
    Inertia,
    Joint,
    Link,
    Palette,
    add_chain,
    add_excludes,
    add_key,
    box,
    capsule,
    cylinder,
    new_robot_spec,
    quat_about,
    recolour,
    sphere,
)

IIWA14_MODEL_NAME = "iiwa14"
GREY, ORANGE, LIGHT = 0, 1, 2
IIWA14_PALETTE = Palette(
    [(0.4, 0.4, 0.4, 1.0), (1.0, 0.423529, 0.0392157, 1.0), (0.6, 0.6, 0.6, 1.0)]
)
#: Menagerie ``home`` keyframe.
IIWA14_HOME = (0.0, 0.785398, 0.0, -1.5708, 0.0, 0.0, 0.0)
#: Position of ``attachment_site`` on ``link7`` (the flange), metres.
IIWA14_FLANGE_Z = 0.045

_ID = (1.0, 0.0, 0.0, 0.0)
_H = math.sqrt(0.5)
#: Half turn about (0, 1, 1)/sqrt(2): the frame change between consecutive iiwa links.
_FLIP = (0.0, 0.0, _H, _H)
_PLUS_X = quat_about("x", 90)
_KP, _KD = 2000.0, 200.0
_J1, _J2, _J7 = 2.96706, 2.0944, 3.05433


def _joint(name: str, limit: float) -> Joint:
    return Joint(name, -limit, limit)


_BASE = (
    cylinder((0.0, 0.0, 0.0), (0.0, 0.0, 0.1575), 0.1215),
    box((-0.108, 0.0, 0.0788), (0.028, 0.0885, 0.0788)),
)
_LINK1 = (
    cylinder((0.0, -0.004, -0.01), (0.0, -0.004, 0.065), 0.09),
    sphere((-0.002, -0.03, 0.092), 0.0905),
    sphere((0.0, -0.039, 0.188), 0.094),
    sphere((0.0, -0.026, 0.208), 0.089),
)
_LINK2 = (
    capsule((0.0, -0.0006, 0.0322), (0.0018, 0.0044, 0.0442), 0.092),
    capsule((-0.0019, 0.0655, 0.0437), (0.002, 0.0891, 0.0227), 0.0835),
    cylinder((0.0, 0.135, 0.0085), (0.0, 0.2045, 0.0085), 0.077),
)
_LINK3 = (
    cylinder((0.0, 0.005, -0.01), (0.0, 0.005, 0.0847), 0.0735),
    sphere((0.0, 0.0268, 0.1194), 0.093),
    capsule((0.0, 0.0262, 0.2161), (0.0007, 0.0505, 0.2009), 0.0735),
)
_LINK4 = (
    capsule((0.0, 0.0, 0.0223), (0.0, 0.0129, 0.0518), 0.0725),
    capsule((-0.0023, 0.0638, 0.0461), (0.0003, 0.1102, 0.014), 0.069),
    cylinder((0.0, 0.1253, 0.0069), (0.0, 0.1845, 0.0069), 0.0755),
)
_LINK5 = (
    cylinder((0.0, 0.0019, -0.01), (0.0, 0.0019, 0.075), 0.0705),
    capsule((0.0, 0.0056, 0.0764), (-0.0011, 0.0423, 0.1135), 0.065),
    sphere((-0.0009, 0.0717, 0.2027), 0.067),
)
_LINK6 = (
    capsule((0.0, -0.0054, -0.0178), (0.0, -0.0253, 0.0097), 0.068),
    cylinder((0.0, -0.005, -0.0074), (0.0, 0.0809, -0.0074), 0.0745),
)
_LINK7 = (cylinder((0.0, 0.0, -0.0099), (0.0, 0.0, IIWA14_FLANGE_Z), 0.052),)

LINKS = (
    Link("base", (0.0, 0.0, 0.0), _ID, Inertia(5.0, (-0.1, 0.0, 0.07), (0.05, 0.06, 0.03)),
         collision=_BASE, visual=_BASE),
    Link("link1", (0.0, 0.0, 0.1575), _ID,
         Inertia(5.76, (0.0, -0.03, 0.12), (0.0333, 0.033, 0.0123)),
         _joint("joint1", _J1), _LINK1, _LINK1),
    Link("link2", (0.0, 0.0, 0.2025), _FLIP,
         Inertia(6.35, (0.0003, 0.059, 0.042), (0.0305, 0.0304, 0.011), _FLIP),
         _joint("joint2", _J2), _LINK2, recolour(_LINK2, ORANGE)),
    Link("link3", (0.0, 0.2045, 0.0), _FLIP,
         Inertia(3.5, (0.0, 0.03, 0.13), (0.025, 0.0238, 0.0076)),
         _joint("joint3", _J1), _LINK3,
         (*_LINK3, cylinder((0.0, 0.0, 0.0), (0.0, 0.0, 0.012), 0.0745, LIGHT))),
    Link("link4", (0.0, 0.0, 0.2155), _PLUS_X,
         Inertia(3.5, (0.0, 0.067, 0.034), (0.017, 0.0164, 0.006), _PLUS_X),
         _joint("joint4", _J2), _LINK4, recolour(_LINK4, ORANGE)),
    Link("link5", (0.0, 0.1845, 0.0), _FLIP,
         Inertia(3.5, (0.0001, 0.021, 0.076), (0.01, 0.0087, 0.00449)),
         _joint("joint5", _J1), _LINK5,
         (*_LINK5, cylinder((0.0, 0.0019, 0.0), (0.0, 0.0019, 0.012), 0.0715, LIGHT))),
    Link("link6", (0.0, 0.0, 0.2155), _PLUS_X,
         Inertia(1.8, (0.0, 0.0006, 0.0004), (0.0049, 0.0047, 0.0036), _PLUS_X),
         _joint("joint6", _J2), _LINK6, recolour(_LINK6, ORANGE)),
    Link("link7", (0.0, 0.081, 0.0), _FLIP,
         Inertia(1.2, (0.0, 0.0, 0.02), (0.001, 0.001, 0.001)),
         _joint("joint7", _J7), _LINK7, _LINK7,
         sites=(("attachment_site", (0.0, 0.0, IIWA14_FLANGE_Z), _ID),)),
)  # fmt: skip

SERVOS = tuple(
    Servo(f"actuator{i}", f"joint{i}", _KP, _KD, link.joint.lower, link.joint.upper)
    for i, link in enumerate(LINKS[1:], start=1)
    if link.joint is not None
)
#: The Menagerie's contact excludes (neighbouring links whose housings overlap).
EXCLUDES = (
    ("base", "link1"),
    ("base", "link2"),
    ("base", "link3"),
    ("link1", "link3"),
    ("link3", "link5"),
    ("link4", "link7"),
    ("link5", "link7"),
)


def iiwa14_spec() -> mujoco.MjSpec:
    """The iiwa 14 on its base: bodies ``base``, ``link1`` .. ``link7``, flange site."""
    spec = new_robot_spec(IIWA14_MODEL_NAME)
    add_chain(spec, spec.worldbody, LINKS, IIWA14_PALETTE)
    add_servos(spec, SERVOS)
    add_excludes(spec, EXCLUDES)
    add_key(spec, "home", IIWA14_HOME, IIWA14_HOME)
    return spec

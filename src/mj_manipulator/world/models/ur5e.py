"""Universal Robots UR5e with a bare tool flange, built from primitives (Menagerie names).

Kinematics (including the base yawed 90° about z), joint limits, armature, the position
servos (``shoulder_pan`` .. ``wrist_3``: kp 2000 / kd 400 / 150 N m on the size-3 joints,
kp 500 / kd 100 / 28 N m on the wrist), the link masses and inertias and the ``home``
keyframe are those of the Menagerie ``universal_robots_ur5e``; ``attachment_site`` sits on
the tool flange of ``wrist_3_link`` with z out of the flange, like the Menagerie one.

Collision geometry: the joint housings and link tubes are cylinders fitted around the
Menagerie visual meshes (the Menagerie itself collides the UR5e through a few capsules);
short cylinders cover the flared necks between housings and tubes. Visual geoms are the same
cylinders: blue-grey housings, light-grey tubes, dark base.
"""

from __future__ import annotations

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
    cylinder,
    new_robot_spec,
    quat_about,
    recolour,
)

UR5E_MODEL_NAME = "ur5e"
BLUE, GREY, DARK = 0, 1, 2
UR5E_PALETTE = Palette(
    [(0.49, 0.678, 0.8, 1.0), (0.82, 0.82, 0.82, 1.0), (0.033, 0.033, 0.033, 1.0)]
)
#: Menagerie ``home`` keyframe.
UR5E_HOME = (-1.5708, -1.5708, 1.5708, -1.5708, -1.5708, 0.0)
#: Position of ``attachment_site`` on ``wrist_3_link`` (along its y axis), metres.
UR5E_FLANGE_Y = 0.1

_ID = (1.0, 0.0, 0.0, 0.0)
_Y90 = quat_about("y", 90)
_TWO_PI, _PI = 6.28319, 3.1415
#: Control ranges of the Menagerie servos (slightly inside the joint ranges).
_CTRL_TWO_PI, _CTRL_PI = 6.2831, 3.1415
_ARMATURE = 0.1


def _joint(name: str, axis: tuple[float, float, float], limit: float = _TWO_PI) -> Joint:
    return Joint(name, -limit, limit, axis=axis, armature=_ARMATURE)


_Y, _Z = (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)
_BASE = (cylinder((0.0, 0.0, 0.0), (0.0, 0.0, 0.0991), 0.0755, DARK),)
_SHOULDER = (
    cylinder((0.0, 0.0, -0.064), (0.0, 0.0, 0.0725), 0.0605, BLUE),
    cylinder((0.0, 0.0, 0.0), (0.0, 0.0745, 0.0), 0.0605, BLUE),
)
_UPPER_ARM = (
    cylinder((0.0, -0.064, 0.0), (0.0, 0.0625, 0.0), 0.0605, BLUE),
    cylinder((0.0, -0.002, 0.0), (0.0, -0.002, 0.095), 0.0605, BLUE),
    cylinder((0.0, 0.0, 0.09), (0.0, 0.0, 0.33), 0.045, GREY),
    cylinder((0.0, -0.002, 0.325), (0.0, -0.002, 0.425), 0.0605, BLUE),
    cylinder((0.0, -0.078, 0.425), (0.0, 0.0625, 0.425), 0.0605, BLUE),
)
_FOREARM = (
    cylinder((0.0, -0.044, 0.0), (0.0, 0.0535, 0.0), 0.0595, BLUE),
    cylinder((0.0, 0.004, 0.0), (0.0, 0.004, 0.09), 0.0565, BLUE),
    cylinder((0.0, 0.0, 0.085), (0.0, 0.0, 0.335), 0.0385, GREY),
    cylinder((0.0, 0.0, 0.32), (0.0, 0.0, 0.392), 0.0395, BLUE),
    cylinder((0.0, -0.0565, 0.392), (0.0, 0.0535, 0.392), 0.0435, BLUE),
)
_WRIST_1 = (
    cylinder((0.0, 0.0534, 0.0), (0.0, 0.166, 0.0), 0.0455, BLUE),
    cylinder((0.0, 0.127, -0.057), (0.0, 0.127, 0.054), 0.0455, BLUE),
)
_WRIST_2 = (
    cylinder((0.0, 0.0, 0.0535), (0.0, 0.0, 0.139), 0.0455, BLUE),
    cylinder((0.0, -0.057, 0.1), (0.0, 0.054, 0.1), 0.0455, BLUE),
)
_WRIST_3 = (cylinder((0.0, 0.053, 0.0), (0.0, UR5E_FLANGE_Y - 0.001, 0.0), 0.0395, GREY),)


def _bands(shapes: tuple, width: float = 0.006) -> tuple:
    """Dark rings at the ends of the blue housings (visual only)."""
    rings = []
    for s in shapes:
        if s.colour != BLUE or s.b is None:
            continue
        a, b = s.a, s.b
        t = width / max(1e-9, sum((bi - ai) ** 2 for ai, bi in zip(a, b, strict=True)) ** 0.5)
        tip = tuple(bi + (ai - bi) * t for ai, bi in zip(a, b, strict=True))
        rings.append(cylinder(tip, b, s.radius + 0.0005, DARK))
    return tuple(rings)


LINKS = (
    Link("base", (0.0, 0.0, 0.0), quat_about("z", 90),
         Inertia(4.0, (0.0, 0.0, 0.0), (0.00443333156, 0.00443333156, 0.0072)),
         collision=_BASE, visual=_BASE),
    Link("shoulder_link", (0.0, 0.0, 0.163), _ID,
         Inertia(3.7, (0.0, 0.0, 0.0), (0.0102675, 0.0102675, 0.00666)),
         _joint("shoulder_pan_joint", _Z), _SHOULDER, _SHOULDER + _bands(_SHOULDER)),
    Link("upper_arm_link", (0.0, 0.138, 0.0), _Y90,
         Inertia(8.393, (0.0, 0.0, 0.2125), (0.133886, 0.133886, 0.0151074)),
         _joint("shoulder_lift_joint", _Y), _UPPER_ARM, _UPPER_ARM + _bands(_UPPER_ARM)),
    Link("forearm_link", (0.0, -0.131, 0.425), _ID,
         Inertia(2.275, (0.0, 0.0, 0.196), (0.0311796, 0.0311796, 0.004095)),
         _joint("elbow_joint", _Y, _PI), _FOREARM, _FOREARM + _bands(_FOREARM)),
    Link("wrist_1_link", (0.0, 0.0, 0.392), _Y90,
         Inertia(1.219, (0.0, 0.127, 0.0), (0.0025599, 0.0025599, 0.0021942)),
         _joint("wrist_1_joint", _Y), _WRIST_1, _WRIST_1 + _bands(_WRIST_1)),
    Link("wrist_2_link", (0.0, 0.127, 0.0), _ID,
         Inertia(1.219, (0.0, 0.0, 0.1), (0.0025599, 0.0025599, 0.0021942)),
         _joint("wrist_2_joint", _Z), _WRIST_2, _WRIST_2 + _bands(_WRIST_2)),
    Link("wrist_3_link", (0.0, 0.0, 0.1), _ID,
         Inertia(0.1889, (0.0, 0.0771683, 0.0), (0.000132134, 9.90863e-05, 9.90863e-05),
                 quat_about("z", 90)),
         _joint("wrist_3_joint", _Y), _WRIST_3, recolour(_WRIST_3, GREY),
         sites=(("attachment_site", (0.0, UR5E_FLANGE_Y, 0.0), quat_about("x", -90)),)),
)  # fmt: skip

_SIZE3 = (2000.0, 400.0, 150.0)
_SIZE1 = (500.0, 100.0, 28.0)
SERVOS = tuple(
    Servo(name, joint, kp, kd, -ctrl, ctrl, force)
    for name, joint, (kp, kd, force), ctrl in (
        ("shoulder_pan", "shoulder_pan_joint", _SIZE3, _CTRL_TWO_PI),
        ("shoulder_lift", "shoulder_lift_joint", _SIZE3, _CTRL_TWO_PI),
        ("elbow", "elbow_joint", _SIZE3, _CTRL_PI),
        ("wrist_1", "wrist_1_joint", _SIZE1, _CTRL_TWO_PI),
        ("wrist_2", "wrist_2_joint", _SIZE1, _CTRL_TWO_PI),
        ("wrist_3", "wrist_3_joint", _SIZE1, _CTRL_TWO_PI),
    )
)


def ur5e_spec() -> mujoco.MjSpec:
    """The UR5e on its base: bodies ``base``, ``shoulder_link`` .. ``wrist_3_link``."""
    spec = new_robot_spec(UR5E_MODEL_NAME)
    add_chain(spec, spec.worldbody, LINKS, UR5E_PALETTE)
    add_servos(spec, SERVOS)
    # the base is welded to the world, so MuJoCo's parent-child filter does not cover it
    add_excludes(spec, [("base", "shoulder_link")])
    add_key(spec, "home", UR5E_HOME, UR5E_HOME)
    return spec

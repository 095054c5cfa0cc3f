"""Franka Emika Panda with the Franka Hand, built from primitives (Menagerie names).

Kinematics, joint limits, armature, damping, the position servos (``actuator1`` ..
``actuator7``), the hand servo (``actuator8`` on tendon ``split``, 0 closed .. 255 open),
the finger coupling and the ``home`` keyframe are those of the Menagerie
``franka_emika_panda``; the link masses, centres of mass and inertia tensors are Franka's
published identification values that the Menagerie uses too.

Collision geometry: every link is a union of cylinders, capsules and spheres placed on the
tubes and joint housings that the Menagerie collision meshes are made of, so each mesh
vertex lies inside (or within a millimetre of) a primitive; the hand is one box whose front
face is the palm plane (z = 0.066 on ``hand``), the fingers are boxes plus the Menagerie
fingertip pad boxes. Visual geoms are the same primitives in white and dark grey.

The model has no grasp site, like the Menagerie one, so the setups that call
``add_franka_ee_site(spec)`` run unchanged on both.
"""

from __future__ import annotations

from dataclasses import replace

import mujoco

from mj_manipulator.world.models.actuation import (
    Servo,
    add_fixed_tendon,
    add_joint_coupling,
    add_servos,
)
from mj_manipulator.world.models.parts import (
    Inertia,
    Joint,
    Link,
    Palette,
    Shape,
    add_chain,
    add_excludes,
    add_key,
    box,
    capsule,
    cylinder,
    new_robot_spec,
    quat_about,
    sphere,
)

PANDA_MODEL_NAME = "panda"
WHITE, DARK = 0, 1
PANDA_PALETTE = Palette([(1.0, 1.0, 1.0, 1.0), (0.25, 0.25, 0.25, 1.0)])
#: Menagerie ``home`` keyframe: seven arm joints, then both fingers fully open.
PANDA_HOME = (0.0, 0.0, 0.0, -1.57079, 0.0, 1.57079, -0.7853, 0.04, 0.04)
#: Control of ``actuator8`` in the ``home`` keyframe (fully open).
PANDA_HOME_GRIPPER_CTRL = 255.0
#: Hand servo: the Menagerie maps ctrl 0..255 onto tendon lengths 0..0.04 m with kp 100.
PANDA_GRIPPER_KP = 100.0
PANDA_GRIPPER_KD = 10.0
PANDA_GRIPPER_FORCE = 100.0
PANDA_FINGER_TRAVEL = 0.04

_ID = (1.0, 0.0, 0.0, 0.0)
_PLUS_X, _MINUS_X = quat_about("x", 90), quat_about("x", -90)
_LIMIT = 2.8973
_ARMATURE, _DAMPING = 0.1, 1.0


def _joint(name: str, lower: float = -_LIMIT, upper: float = _LIMIT) -> Joint:
    return Joint(name, lower, upper, armature=_ARMATURE, damping=_DAMPING)


_LINK0 = (
    cylinder((-0.043, 0.0, 0.0), (-0.043, 0.0, 0.062), 0.1145),
    cylinder((-0.03, 0.0, 0.06), (-0.03, 0.0, 0.14), 0.0945),
)
_LINK1 = (
    cylinder((0.0, 0.0, -0.1925), (0.0, 0.0, 0.0), 0.0555),
    capsule((0.0, -0.074, 0.0), (0.0, 0.0, 0.0), 0.0575),
)
_LINK2 = (
    cylinder((0.0, -0.1945, 0.0), (0.0, 0.0, 0.0), 0.0555),
    capsule((0.0, 0.0, 0.0), (0.0, 0.0, 0.074), 0.0575),
)
_LINK3 = (
    cylinder((0.0, 0.0, -0.122), (0.0, 0.0, 0.0), 0.0555),
    sphere((0.0, 0.0, 0.0), 0.0555),
    cylinder((0.0825, -0.0555, 0.0), (0.0825, 0.066, 0.0), 0.0555),
    capsule((0.0825, 0.066, 0.0), (0.0825, 0.074, 0.0), 0.0525),
)
_LINK4 = (
    cylinder((-0.0825, 0.0, 0.0), (-0.0825, 0.1245, 0.0), 0.0555),
    sphere((0.0, 0.0, 0.0), 0.0555),
    cylinder((0.0, 0.0, -0.0555), (0.0, 0.0, 0.066), 0.0555),
    capsule((0.0, 0.0, 0.066), (0.0, 0.0, 0.074), 0.0525),
)
_LINK5 = (
    cylinder((0.0, 0.0, -0.2595), (0.0, 0.0, -0.2), 0.0555),
    capsule((0.009, 0.0645, -0.163), (-0.001, -0.002, -0.192), 0.0475),
    capsule((0.0, 0.098, -0.082), (0.0, 0.0575, -0.172), 0.04),
    capsule((0.0, 0.095, -0.03), (0.0, 0.095, -0.06), 0.035),
    cylinder((0.0, 0.0155, 0.0), (0.0, 0.1265, 0.0), 0.0525),
)
_LINK6 = (
    cylinder((0.0, 0.0, -0.0155), (0.0, 0.0, 0.0565), 0.05),
    cylinder((0.0867, -0.052, 0.0), (0.0867, 0.082, 0.0), 0.0455),
)
_LINK7 = (
    cylinder((-0.004, -0.003, 0.052), (-0.004, -0.003, 0.107), 0.049),
    capsule((0.0387, 0.077, 0.0865), (0.0775, 0.0391, 0.0865), 0.0105),
    capsule((0.02, 0.02, 0.0865), (0.055, 0.055, 0.0865), 0.0105),
)
#: The hand housing: its front face (z = 0.066) is the palm plane.
_HAND = (box((0.0, -0.0018, 0.02), (0.0316, 0.1022, 0.046)),)
_FINGER = (
    box((0.0, 0.0144, 0.0097), (0.0105, 0.0119, 0.0096), DARK),
    box((0.0, 0.0135, 0.028), (0.0095, 0.0095, 0.0092), DARK),
    box((0.0, 0.0118, 0.0447), (0.0091, 0.0038, 0.0091), DARK),
)
#: The Menagerie fingertip pads (one large box and four small ones per finger).
_PAD_BOXES = (
    box((0.0, 0.0055, 0.0445), (0.0085, 0.004, 0.0085), DARK),
    box((0.0055, 0.002, 0.05), (0.003, 0.002, 0.003), DARK),
    box((-0.0055, 0.002, 0.05), (0.003, 0.002, 0.003), DARK),
    box((0.0055, 0.002, 0.0395), (0.003, 0.002, 0.0035), DARK),
    box((-0.0055, 0.002, 0.0395), (0.003, 0.002, 0.0035), DARK),
)


def _pads(finger: str) -> tuple[Shape, ...]:
    """The pad boxes of one finger, named ``<finger>_pad1`` (the large one) .. ``_pad5``."""
    return tuple(replace(s, name=f"{finger}_pad{k}") for k, s in enumerate(_PAD_BOXES, start=1))


def _band(a: tuple[float, float, float], b: tuple[float, float, float], r: float) -> Shape:
    """A thin dark ring around a joint (visual only)."""
    return cylinder(a, b, r, DARK)


LINKS = (
    Link(
        "link0", (0.0, 0.0, 0.0), _ID,
        Inertia(0.629769, (-0.041018, -0.00014, 0.049974),
                (0.00315, 0.00388, 0.004285, 8.2904e-7, 0.00015, 8.2299e-6)),
        collision=_LINK0,
        visual=(*_LINK0, _band((0, 0, 0.13), (0, 0, 0.141), 0.0565)),
    ),
    Link(
        "link1", (0.0, 0.0, 0.333), _ID,
        Inertia(4.970684, (0.003875, 0.002081, -0.04762),
                (0.70337, 0.70661, 0.009117, -0.000139, 0.006772, 0.019169)),
        _joint("joint1"), _LINK1, _LINK1,
    ),
    Link(
        "link2", (0.0, 0.0, 0.0), _MINUS_X,
        Inertia(0.646926, (-0.003141, -0.02872, 0.003495),
                (0.007962, 0.02811, 0.025995, -0.003925, 0.010254, 0.000704)),
        _joint("joint2", -1.7628, 1.7628), _LINK2, _LINK2,
    ),
    Link(
        "link3", (0.0, -0.316, 0.0), _PLUS_X,
        Inertia(3.228604, (0.027518, 0.039252, -0.066502),
                (0.037242, 0.036155, 0.01083, -0.004761, -0.011396, -0.012805)),
        _joint("joint3"), _LINK3,
        (*_LINK3, _band((0.0825, 0.066, 0), (0.0825, 0.075, 0), 0.054)),
    ),
    Link(
        "link4", (0.0825, 0.0, 0.0), _PLUS_X,
        Inertia(3.587895, (-0.05317, 0.104419, 0.027454),
                (0.025853, 0.019552, 0.028323, 0.007796, -0.001332, 0.008641)),
        _joint("joint4", -3.0718, -0.0698), _LINK4,
        (*_LINK4, _band((0, 0, 0.066), (0, 0, 0.075), 0.054)),
    ),
    Link(
        "link5", (-0.0825, 0.384, 0.0), _MINUS_X,
        Inertia(1.225946, (-0.011953, 0.041065, -0.038437),
                (0.035549, 0.029474, 0.008627, -0.002117, -0.004037, 0.000229)),
        _joint("joint5"), _LINK5,
        (*_LINK5, _band((0, 0.1, 0), (0, 0.12, 0), 0.0535)),
    ),
    Link(
        "link6", (0.0, 0.0, 0.0), _PLUS_X,
        Inertia(1.666555, (0.060149, -0.014117, -0.010517),
                (0.001964, 0.004354, 0.005433, 0.000109, -0.001158, 0.000341)),
        _joint("joint6", -0.0175, 3.7525), _LINK6,
        (*_LINK6, _band((0.0867, -0.05, 0), (0.0867, -0.04, 0), 0.0465)),
    ),
    Link(
        "link7", (0.088, 0.0, 0.0), _PLUS_X,
        Inertia(0.735522, (0.010517, -0.004252, 0.061597),
                (0.012516, 0.010027, 0.004815, -0.000428, -0.001196, -0.000741)),
        _joint("joint7"), _LINK7,
        (*_LINK7, _band((-0.004, -0.003, 0.095), (-0.004, -0.003, 0.107), 0.05)),
    ),
    Link(
        "hand", (0.0, 0.0, 0.107), quat_about("z", -45),
        Inertia(0.73, (-0.01, 0.0, 0.03), (0.001, 0.0025, 0.0017)),
        collision=_HAND,
        visual=(*_HAND, box((0.0, 0.0, -0.02), (0.03, 0.045, 0.006), DARK)),
    ),
    Link(
        "left_finger", (0.0, 0.0, 0.0584), _ID,
        Inertia(0.015, (0.0, 0.0, 0.0), (2.375e-6, 2.375e-6, 7.5e-7)),
        Joint("finger_joint1", 0.0, PANDA_FINGER_TRAVEL, (0.0, 1.0, 0.0), _ARMATURE, _DAMPING,
              slide=True),
        _FINGER + _pads("left_finger"), _FINGER, parent="hand",
    ),
    Link(
        "right_finger", (0.0, 0.0, 0.0584), quat_about("z", 180),
        Inertia(0.015, (0.0, 0.0, 0.0), (2.375e-6, 2.375e-6, 7.5e-7)),
        Joint("finger_joint2", 0.0, PANDA_FINGER_TRAVEL, (0.0, 1.0, 0.0), _ARMATURE, _DAMPING,
              slide=True),
        _FINGER + _pads("right_finger"), _FINGER, parent="hand",
    ),
)  # fmt: skip

_KP = (4500.0, 4500.0, 3500.0, 3500.0, 2000.0, 2000.0, 2000.0)
_FORCE = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
#: ``actuator1`` .. ``actuator7`` (kd = kp / 10), then the hand servo ``actuator8``.
SERVOS = (
    *(
        Servo(f"actuator{i + 1}", j.name, _KP[i], _KP[i] / 10.0, j.lower, j.upper, _FORCE[i])
        for i, j in enumerate(link.joint for link in LINKS[1:8] if link.joint is not None)
    ),
    Servo("actuator8", "split", PANDA_GRIPPER_KP, PANDA_GRIPPER_KD, 0.0, 255.0,
          PANDA_GRIPPER_FORCE, tendon=True,
          gain=PANDA_FINGER_TRAVEL * PANDA_GRIPPER_KP / 255.0),
)  # fmt: skip


def panda_spec() -> mujoco.MjSpec:
    """The Panda with its hand: bodies ``link0`` .. ``link7``, ``hand``, the two fingers."""
    spec = new_robot_spec(PANDA_MODEL_NAME)
    add_chain(spec, spec.worldbody, LINKS, PANDA_PALETTE)
    # tendon ``split`` is the mean finger opening; the fingers move together
    add_fixed_tendon(spec, "split", [("finger_joint1", 0.5), ("finger_joint2", 0.5)])
    add_joint_coupling(spec, "finger_joint1", "finger_joint2", 1.0)
    add_servos(spec, SERVOS)
    add_key(spec, "home", PANDA_HOME, (*PANDA_HOME[:7], PANDA_HOME_GRIPPER_CTRL))
    return spec


def panda_hand_spec() -> mujoco.MjSpec:
    """The hand and fingers alone, like the Menagerie ``hand.xml``: root ``hand`` on the world."""
    spec = new_robot_spec("panda hand")
    hand, left, right = LINKS[-3:]
    # hand.xml turns the hand half a turn about z (the arm's flange does the same at 45°)
    add_chain(spec, spec.worldbody, [replace(hand, pos=(0.0, 0.0, 0.0), quat=(0.0, 0.0, 0.0, 1.0))],
              PANDA_PALETTE)  # fmt: skip
    add_chain(spec, spec.worldbody, [left, right], PANDA_PALETTE)
    add_fixed_tendon(spec, "split", [("finger_joint1", 0.5), ("finger_joint2", 0.5)])
    add_joint_coupling(spec, "finger_joint1", "finger_joint2", 1.0)
    add_servos(spec, SERVOS[-1:])
    # the hand is welded to the world, which disables the parent-child contact filter
    add_excludes(spec, [("hand", "left_finger"), ("hand", "right_finger")])
    return spec

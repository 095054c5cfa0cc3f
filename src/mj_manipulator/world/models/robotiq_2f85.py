"""A Robotiq 2F-85-class parallel gripper built from primitives (Menagerie names).

The Menagerie ``robotiq_2f85`` closes each finger through a four-bar linkage (driver,
coupler, spring link, follower) held together by connect constraints. In parallel mode
that linkage keeps the pad upright (it tilts by 1.4° over the stroke) and moves its
centre on a circle: fitted to the Menagerie's closing motion, the circle has radius
0.0594 m, its centre lies 0.0041 m inside and 0.0238 m above the spring-link pivot, and the
pad centre runs from 39.08° outwards (open, pads 0.0854 m apart) to -4.46° (closed, 1 mm
apart), advancing 13 mm along the approach axis.

This model builds that motion as an exact parallelogram: per side one proximal link
(``<side>_driver``, hinged at the spring-link pivot, 0.0594 m long) and a distal link
(``<side>_follower``) whose hinge is coupled to the driver's by an equality
``follower = -driver``, so the pad stays parallel and moves on the Menagerie pad circle (the
fit leaves 0.01 mm residuals). The outer driver and coupler of the real linkage have no
bodies of their own; two capsules on the proximal link cover them over the whole stroke.
The compliance of the real linkage is reduced to one passive joint per pad
(``<side>_pad_joint``: a spring-loaded pivot about the pad's centre line, ±0.1 rad), which
lets the pads settle flat on a slightly tilted object instead of levering it against its
support. A joint equality keeps the two sides symmetric, and ``fingers_actuator`` drives
tendon ``split`` (mean driver angle) with the Menagerie's position servo (kp 100, kd 10,
±5 N, ctrl 0 open .. 255 closed), so ``fix_robotiq_grip_force`` applies unchanged; the pads
get the friction ``load_robotiq_2f85_spec`` gives the Menagerie ones. The kinematic table
for ``RobotiqGripper(trajectory=..., trajectory_joints=...)`` is
:data:`BUILTIN_2F85_TRAJECTORY` over :data:`BUILTIN_2F85_TRAJECTORY_JOINTS`.

Kept from the 2F-85 (the ``robotiq_2f85`` TSR hand template relies on them): the root
body ``base_mount`` 7 mm above the attachment frame, the palm 0.0938 m above
``base_mount`` on the centreline, the opening along ``base_mount`` x, the two pad boxes
``<side>_pad1``/``<side>_pad2`` (22 mm wide, 37.5 mm long) at the Menagerie pad positions.
The spec carries a palm-frame ``grasp_site`` (z approach, y opening).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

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
    add_chain,
    add_excludes,
    box,
    capsule,
    cylinder,
    new_robot_spec,
    quat_about,
    recolour,
)

GRIPPER_MODEL_NAME = "robotiq_2f85"
#: Root body (same name and offset from the attachment frame as the Menagerie model).
GRIPPER_MOUNT_BODY = "base_mount"
GRIPPER_MOUNT_OFFSET = 0.007
#: Palm (forward-most housing point on the centreline) above ``base_mount``, metres.
GRIPPER_PALM_OFFSET = 0.0938
GRIPPER_GRASP_SITE = "grasp_site"
GRIPPER_ACTUATOR = "fingers_actuator"
#: Parallelogram geometry in the ``base`` frame (y = opening, z = approach), metres/radians.
DRIVER_PIVOT = (0.0, 0.0132, 0.0609)
DRIVER_LENGTH = 0.0594
DRIVER_OPEN_ANGLE = math.radians(39.08)
#: Pad-box centre relative to the follower hinge (constant in the ``base`` frame).
PAD_OFFSET = (0.0, -0.00404, 0.02378)
#: Driver travel from open (0) to closed, radians.
DRIVER_TRAVEL = 0.76
#: Mechanism joints in the order of :data:`BUILTIN_2F85_TRAJECTORY`'s columns.
BUILTIN_2F85_TRAJECTORY_JOINTS = (
    "right_driver_joint",
    "right_follower_joint",
    "left_driver_joint",
    "left_follower_joint",
)
#: Open -> close joint table recorded from this model's physics by
#: ``scripts/record_gripper_trajectory.py`` (quasi-static 3 s ramp of ``fingers_actuator``
#: from 0 to 255, gravity off); rows: closing fraction, then the joints above.
BUILTIN_2F85_TRAJECTORY = np.array(
    [
        [0.0, 0.000000, 0.000000, 0.000000, 0.000000],
        [0.1, 0.076000, -0.076000, 0.076000, -0.076000],
        [0.2, 0.152026, -0.152026, 0.152026, -0.152026],
        [0.3, 0.228001, -0.228001, 0.228001, -0.228001],
        [0.4, 0.304000, -0.304000, 0.304000, -0.304000],
        [0.5, 0.380000, -0.380000, 0.380000, -0.380000],
        [0.6, 0.456000, -0.456000, 0.456000, -0.456000],
        [0.7, 0.532000, -0.532000, 0.532000, -0.532000],
        [0.8, 0.608000, -0.608000, 0.608000, -0.608000],
        [0.9, 0.684000, -0.684000, 0.684000, -0.684000],
        [1.0, 0.759998, -0.759998, 0.759998, -0.759998],
    ]
)

BLACK, GREY, PAD = 0, 1, 2
GRIPPER_PALETTE = Palette(
    [(0.149, 0.149, 0.149, 1.0), (0.4627, 0.4627, 0.4627, 1.0), (0.1882, 0.1882, 0.1882, 1.0)]
)
_ID = (1.0, 0.0, 0.0, 0.0)
_X = (1.0, 0.0, 0.0)
_STIFF_LIMIT = ((0.005, 1.0), (0.95, 0.99, 0.001, 0.5, 2.0))
#: The Menagerie's hand servo on tendon ``split``: kp 100, kd 10, ±5 N, ctrl 0 .. 255.
GRIPPER_SERVO = Servo(
    GRIPPER_ACTUATOR, "split", 100.0, 10.0, 0.0, 255.0, 5.0, tendon=True,
    gain=DRIVER_TRAVEL * 100.0 / 255.0,
)  # fmt: skip

_MOUNT = (cylinder((0.0, 0.0, -0.007), (0.0, 0.0, 0.0069), 0.0375, BLACK),)
#: Housing in the ``base`` frame: round below, a slab between the linkages above; its top
#: face is the palm (z = 0.09 in ``base`` = 0.0938 above ``base_mount``).
_HOUSING = (
    cylinder((0.0, 0.0, -0.004), (0.0, 0.0, 0.038), 0.038, BLACK),
    box((0.0, 0.0, 0.054), (0.0132, 0.042, 0.018), BLACK),
    box((0.0, 0.0, 0.081), (0.012, 0.0355, 0.009), BLACK),
)
#: Proximal link (driver frame: z along the link): the inner (spring) link, and the outer
#: driver and coupler of the real linkage, fitted around them over the whole stroke.
_DRIVER = (
    box((0.0, 0.0006, 0.0267), (0.0195, 0.0066, 0.0327), GREY),
    capsule((0.0, 0.0222, -0.0009), (0.0, 0.0397, 0.0214), 0.0167, GREY),
    capsule((0.0, 0.044, 0.0144), (0.0, 0.0179, 0.0589), 0.0159, GREY),
)
_FOLLOWER = (box((0.0, 0.0085, 0.0108), (0.0075, 0.0149, 0.0253), BLACK),)
_PAD_HALF = (0.011, 0.004, 0.009375)
#: The pads pivot about their centre line (x) on a spring, up to ±PAD_TILT rad, so they
#: settle flat on a slightly misaligned object instead of levering it (the adaptive part).
PAD_TILT = 0.1
PAD_STIFFNESS = 1.0
#: Pad friction (sliding, torsional, rolling): the values ``load_robotiq_2f85_spec`` gives
#: the Menagerie pads.
PAD_FRICTION = (1.5, 0.05, 0.0001)
#: Pad contact time constant and damping ratio. The Menagerie's 4 ms (twice the 2 ms
#: timestep) makes these light pads on their sprung pivots chatter under a 140 N squeeze:
#: carrying a can at full speed on the iiwa 14 (``scripts/bench_execution.py --part carry``)
#: kept it in 10 of 20 seeds at 4 ms, 17/20 at 6 ms, 20/20 at 8 ms (6.6 mm worst shift) and
#: at 10 ms, and 20/20 at 4 ms with a 1 ms timestep.
PAD_SOLREF = (0.008, 1.0)


def _side(sign: int) -> tuple[Link, ...]:
    """Driver, follower and pad of the right (+1) or left (-1) finger."""
    side = "right" if sign > 0 else "left"
    open_tilt = quat_about("x", -math.degrees(DRIVER_OPEN_ANGLE))
    if sign < 0:  # the left finger is the right one turned half a turn about z
        q = np.zeros(4)
        mujoco.mju_mulQuat(q, np.array(quat_about("z", 180)), np.array(open_tilt))
        driver_quat = (float(q[0]), float(q[1]), float(q[2]), float(q[3]))
    else:
        driver_quat = open_tilt
    pivot = (0.0, sign * DRIVER_PIVOT[1], DRIVER_PIVOT[2])
    pads = tuple(
        box((0.0, 0.0, dz), _PAD_HALF, PAD, name=f"{side}_pad{k}")
        for k, dz in ((1, _PAD_HALF[2]), (2, -_PAD_HALF[2]))
    )
    return (
        Link(f"{side}_driver", pivot, driver_quat,
             Inertia(0.0452572, (0.0, 0.0162818, 0.0307233),
                     (2.629e-05, 1.679e-05, 1.612e-05, 0.0, 0.0, -1.406e-06)),
             Joint(f"{side}_driver_joint", 0.0, DRIVER_TRAVEL, _X, armature=0.005, damping=0.1),
             _DRIVER, _DRIVER, parent="base"),
        Link(f"{side}_follower", (0.0, 0.0, DRIVER_LENGTH),
             quat_about("x", math.degrees(DRIVER_OPEN_ANGLE)),
             Inertia(0.0125222, (0.0, 0.00638585, 0.00397036),
                     (2.674e-06, 2.262e-06, 7.962e-07, 0.0, 0.0, 5.677e-07)),
             Joint(f"{side}_follower_joint", -0.872664, 0.872664, _X, armature=0.001),
             _FOLLOWER, _FOLLOWER),
        Link(f"{side}_pad", PAD_OFFSET, _ID,
             Inertia(0.00480281, (0.0, -0.000819379, -0.000261264),
                     (5.245e-07, 6.748e-07, 1.861e-07, 0.0, 0.0, 0.0)),
             Joint(f"{side}_pad_joint", -PAD_TILT, PAD_TILT, _X, armature=0.0005, damping=0.01,
                   stiffness=PAD_STIFFNESS),
             collision=pads, visual=recolour(pads, PAD)),
    )  # fmt: skip


LINKS = (
    Link("base_mount", (0.0, 0.0, GRIPPER_MOUNT_OFFSET), _ID,
         Inertia(0.150003, (-0.000360584, 8.53627e-05, -5.91991e-05),
                 (1.02345e-04, 5.35997e-05, 5.21718e-05),
                 (-5.12917e-04, 0.706099762, 5.32990e-04, 0.708111981)),
         collision=_MOUNT, visual=_MOUNT,
         sites=((GRIPPER_GRASP_SITE, (0.0, 0.0, GRIPPER_PALM_OFFSET),
                 quat_about("z", -90)),)),
    Link("base", (0.0, 0.0, 0.0038), quat_about("z", -90),
         Inertia(0.777441, (0.0, -2.70394e-05, 0.0354675),
                 (0.00026029, 0.00022538, 0.00015271), (0.99999883, -0.00152849, 0.0, 0.0)),
         collision=_HOUSING, visual=_HOUSING),
    *_side(+1),
    *_side(-1),
)  # fmt: skip


def _tune(spec: mujoco.MjSpec) -> None:
    """Stiff joint limits and the pads' contact parameters."""
    solref, solimp = _STIFF_LIMIT
    for joint in spec.joints:
        joint.solref_limit = np.array(solref)
        joint.solimp_limit = np.array(solimp)
    for side in ("left", "right"):
        for k in (1, 2):
            geom = spec.geom(f"{side}_pad{k}")
            geom.friction = np.array(PAD_FRICTION)
            geom.solref = np.array(PAD_SOLREF)
            geom.solimp = np.array([0.95, 0.99, 0.001, 0.5, 2.0])
            geom.priority = 1


def robotiq_2f85_spec() -> mujoco.MjSpec:
    """The gripper alone, root ``base_mount``; attach it with ``spec.attach(..., site=...)``."""
    spec = new_robot_spec(GRIPPER_MODEL_NAME)
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    add_chain(spec, spec.worldbody, LINKS, GRIPPER_PALETTE)
    _tune(spec)
    for side in ("left", "right"):
        add_joint_coupling(spec, f"{side}_follower_joint", f"{side}_driver_joint", -1.0)
    add_joint_coupling(spec, "left_driver_joint", "right_driver_joint", 1.0)
    add_fixed_tendon(spec, "split", [("right_driver_joint", 0.5), ("left_driver_joint", 0.5)])
    add_servos(spec, [GRIPPER_SERVO])
    # base and the links weld to the world when the gripper stands alone, which disables
    # MuJoCo's parent-child filter; exclude them explicitly (the Menagerie does too)
    links = [f"{side}_{part}" for side in ("left", "right") for part in ("driver", "follower")]
    add_excludes(spec, [("base", link) for link in links])
    return spec


def attach_builtin_2f85(
    arm_spec: mujoco.MjSpec,
    flange_site: str,
    *,
    prefix: str = "gripper/",
) -> str:
    """Attach the built-in gripper at ``flange_site``; returns the grasp site's full name.

    Copies the gripper's contact options (elliptic cones, impratio 10), which
    ``spec.attach`` does not merge, and excludes contacts between the two fingers.
    """
    site = arm_spec.site(flange_site)
    if site is None:
        raise ValueError(f"flange_site: no site named {flange_site!r} in the arm spec")
    gripper = robotiq_2f85_spec()
    arm_spec.option.cone = gripper.option.cone
    arm_spec.option.impratio = max(arm_spec.option.impratio, gripper.option.impratio)
    arm_spec.attach(gripper, prefix=prefix, site=site)
    add_excludes(
        arm_spec,
        [(f"{prefix}left_pad", f"{prefix}right_pad"),
         (f"{prefix}left_follower", f"{prefix}right_follower"),
         (f"{prefix}left_driver", f"{prefix}right_driver")],
    )  # fmt: skip
    return f"{prefix}{GRIPPER_GRASP_SITE}"

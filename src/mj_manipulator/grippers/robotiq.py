"""Robotiq 2F-85 and 2F-140: geometry constants, the RobotiqGripper and its MjSpec helpers.

Frames. Numbers are in the frame of the gripper's XML root body (``base_mount`` in the
Menagerie ``robotiq_2f85/2f85.xml``), where z is the approach direction and the fingers open
along x. The library's palm frame (z approach, y opening, x = y × z) is therefore this frame
rotated by -90° about z, then moved ``PALM_OFFSET_FROM_MOUNT`` along z.

How the 2F-85 numbers were measured (MuJoCo 4.0, Menagerie ``robotiq_2f85``, fully open at
qpos = 0, ``mj_forward``; re-measured by ``tests/test_tsr_hands.py``):

* pad boxes ``*_pad1``/``*_pad2``: inner faces at x = ±0.0427 → gap 0.0854; they span
  z = 0.1157 … 0.1532 (centre 0.1345) and y = ±0.011 (width 0.022);
* housing (``base`` collision mesh, convex hull): forward-most z = 0.0938 on the centreline,
  confirmed by a 0.5 mm probe sphere colliding up to z = 0.0942. Near the fingers the spring
  links reach further forward (z ≈ 0.100 at |x| = 0.035, 0.106 at |x| = 0.040), so wide
  objects need extra palm clearance;
* closing moves the pads forward: at full close the pad centre is at z ≈ 0.148 (+0.013).

The built-in 2F-85-class gripper (:mod:`mj_manipulator.world.models.robotiq_2f85`) keeps
these numbers (same root body, palm, pads and opening axis), so the constants, the
``robotiq_2f85`` hand template, :func:`attach_robotiq_2f85` (``model=``), the grip-force fix and
:class:`RobotiqGripper` (which picks the matching linkage table) serve both models.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

import mujoco
import numpy as np

from mj_manipulator.core.mujoco_model import name_to_id, spec_body
from mj_manipulator.core.validation import positive
from mj_manipulator.grippers._robotiq_2f85_trajectory import (
    ROBOTIQ_2F85_TRAJECTORY,
    ROBOTIQ_2F85_TRAJECTORY_JOINTS,
)
from mj_manipulator.grippers.base import ParallelGripper
from mj_manipulator.world.models.robotiq_2f85 import (
    BUILTIN_2F85_TRAJECTORY,
    BUILTIN_2F85_TRAJECTORY_JOINTS,
)

#: Name of the root body of the Menagerie 2F-85 model.
ROBOTIQ_2F85_MOUNT_BODY = "base_mount"
#: Axis of the root-body frame along which the 2F-85 fingers open.
ROBOTIQ_2F85_OPENING_AXIS = "x"
#: Forward-most point of the 2F-85 housing on the centreline, from ``base_mount`` (m).
ROBOTIQ_2F85_PALM_OFFSET_FROM_MOUNT = 0.0938
#: Palm to the centre of the 2F-85 pads along the approach axis, fully open (m).
ROBOTIQ_2F85_FINGER_LENGTH = 0.1345 - ROBOTIQ_2F85_PALM_OFFSET_FROM_MOUNT
#: Palm to the tip of the 2F-85 pads, fully open (m).
ROBOTIQ_2F85_FINGERTIP_LENGTH = 0.1532 - ROBOTIQ_2F85_PALM_OFFSET_FROM_MOUNT
#: Half of the 2F-85 pad length along the approach axis (m).
ROBOTIQ_2F85_PAD_HALF_LENGTH = (0.1532 - 0.1157) / 2.0
#: Width of the 2F-85 pads across the opening direction (m).
ROBOTIQ_2F85_PAD_WIDTH = 0.022
#: Inner-face gap between the 2F-85 pads when fully open (m).
ROBOTIQ_2F85_MAX_APERTURE = 0.0854
#: How far the 2F-85 spring links reach ahead of the palm beside the pads (z ≈ 0.106 at
#: |x| = 0.040 in ``base_mount``) (m).
ROBOTIQ_2F85_LINKAGE_REACH = 0.106 - ROBOTIQ_2F85_PALM_OFFSET_FROM_MOUNT
#: Extra palm clearance for flat-face grasps so the spring links clear the face: the reach plus
#: 3 mm. Without it top grasps of a can put the links on its rim, and under acceleration they
#: slide over it and twist the can out of the pads (8/20 carries held; 20/20 with it).
ROBOTIQ_2F85_FACE_CLEARANCE = ROBOTIQ_2F85_LINKAGE_REACH + 0.003
#: Forward travel of the 2F-85 pad centre from fully open to fully closed (m).
ROBOTIQ_2F85_PAD_FORWARD_TRAVEL = 0.013

# 2F-140: no Menagerie model on this machine. The stroke (0.140 m) is the datasheet value;
# the housing is assumed to be the 2F-85's (both use the same base); the finger length is an
# ESTIMATE for the longer 2F-140 linkage and should be re-measured once a model is available.
#: Name of the root body of a 2F-140 model built like the Menagerie 2F-85.
ROBOTIQ_2F140_MOUNT_BODY = "base_mount"
#: Axis of the root-body frame along which the 2F-140 fingers open (assumed as for the 2F-85).
ROBOTIQ_2F140_OPENING_AXIS = "x"
#: Forward-most point of the 2F-140 housing (assumed equal to the 2F-85's) (m).
ROBOTIQ_2F140_PALM_OFFSET_FROM_MOUNT = ROBOTIQ_2F85_PALM_OFFSET_FROM_MOUNT
#: Palm to the pad centre of the 2F-140, fully open (m; estimate, not measured).
ROBOTIQ_2F140_FINGER_LENGTH = 0.060
#: Half of the 2F-140 pad length along the approach axis (m; assumed as for the 2F-85).
ROBOTIQ_2F140_PAD_HALF_LENGTH = ROBOTIQ_2F85_PAD_HALF_LENGTH
#: Width of the 2F-140 pads (m; assumed as for the 2F-85).
ROBOTIQ_2F140_PAD_WIDTH = ROBOTIQ_2F85_PAD_WIDTH
#: Inner-face gap between the 2F-140 pads when fully open (datasheet stroke) (m).
ROBOTIQ_2F140_MAX_APERTURE = 0.140


_logger = logging.getLogger(__name__)

#: Menagerie 2F-85 actuator control for fully open / fully closed.
ROBOTIQ_CTRL_OPEN = 0.0
ROBOTIQ_CTRL_CLOSED = 255.0
#: Name of the site the setup helpers add at the TSR palm of the 2F-85.
ROBOTIQ_GRASP_SITE = "grasp_site"


def robotiq_2f85_linkage(
    model: mujoco.MjModel, prefix: str = "gripper/"
) -> tuple[np.ndarray, tuple[str, ...]]:
    """(kinematic joint table, its joints) of the 2F-85 in ``model``: Menagerie or built-in.

    The Menagerie linkage has coupler and spring-link joints; the built-in 2F-85-class
    gripper (:mod:`mj_manipulator.world.models.robotiq_2f85`) only its drivers and followers,
    whose names the Menagerie shares, so the Menagerie table is tried first. A model with
    neither gets the Menagerie table (the gripper then names what is missing).
    """
    menagerie = (ROBOTIQ_2F85_TRAJECTORY, tuple(ROBOTIQ_2F85_TRAJECTORY_JOINTS))
    for table, joints in (menagerie, (BUILTIN_2F85_TRAJECTORY, BUILTIN_2F85_TRAJECTORY_JOINTS)):
        if all(
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, prefix + j) >= 0 for j in joints
        ):
            return table, tuple(joints)
    return menagerie


class RobotiqGripper(ParallelGripper):
    """Robotiq 2F-85 (or a 2F-family variant) attached with ``spec.attach(..., prefix=...)``.

    Physics mode drives ``fingers_actuator``; kinematic mode replays the linkage joint table
    recorded from physics by ``scripts/record_gripper_trajectory.py``. Without ``trajectory``
    the table matching the model is used (:func:`robotiq_2f85_linkage`: the Menagerie 2F-85's
    or the built-in one's).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        *,
        prefix: str = "gripper/",
        arm_name: str | None = None,
        trajectory: np.ndarray | None = None,
        trajectory_joints: Sequence[str] | None = None,
        hand_type_override: str | None = None,
    ) -> None:
        if trajectory is None:
            trajectory, detected = robotiq_2f85_linkage(model, prefix)
            trajectory_joints = detected if trajectory_joints is None else trajectory_joints
        elif trajectory_joints is None:
            trajectory_joints = ROBOTIQ_2F85_TRAJECTORY_JOINTS
        super().__init__(
            model,
            data,
            hand_type=hand_type_override or "robotiq_2f85",
            actuator=f"{prefix}fingers_actuator",
            ctrl_open=ROBOTIQ_CTRL_OPEN,
            ctrl_closed=ROBOTIQ_CTRL_CLOSED,
            mechanism_joints=[f"{prefix}{j}" for j in trajectory_joints],
            left_finger_bodies=[f"{prefix}left_follower"],
            right_finger_bodies=[f"{prefix}right_follower"],
            kinematic_table=trajectory,
            attach_body=f"{prefix}{ROBOTIQ_2F85_MOUNT_BODY}",
            arm_name=arm_name,
        )
        self.prefix = prefix


def fix_robotiq_grip_force(
    model: mujoco.MjModel,
    prefix: str = "gripper/",
    target_tendon_force: float = 15.0,
    damping: float | None = None,
) -> None:
    """Rewrite the compiled 2F-85 actuator so closing squeezes with a constant tendon force.

    Menagerie's actuator is a position servo (``force = 0.314 ctrl - 100 L - 10 dL``, clamped
    to ±5 N): its force falls to zero as the tendon length ``L`` reaches the closed stop, so a
    slipping object makes the gripper relax instead of re-closing. The replacement maps
    ctrl 0 → ``-target`` (open) and ctrl 255 → ``+target`` (close) independent of ``L``, keeping
    the velocity damping. Intermediate controls give intermediate forces, not positions.
    """
    target_tendon_force = positive(target_tendon_force, "target_tendon_force")
    aid = name_to_id(
        model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{prefix}fingers_actuator", "actuator",
        argument="prefix",
    )  # fmt: skip
    kv = -float(model.actuator_biasprm[aid, 2]) if damping is None else float(damping)
    span = ROBOTIQ_CTRL_CLOSED - ROBOTIQ_CTRL_OPEN
    model.actuator_gainprm[aid, :] = 0.0
    model.actuator_gainprm[aid, 0] = 2.0 * target_tendon_force / span
    model.actuator_biasprm[aid, :] = 0.0
    model.actuator_biasprm[aid, 0] = -target_tendon_force
    model.actuator_biasprm[aid, 2] = -kv
    model.actuator_forcelimited[aid] = 1
    model.actuator_forcerange[aid] = (-target_tendon_force, target_tendon_force)


def add_robotiq_pad_friction(
    spec: mujoco.MjSpec,
    prefix: str = "",
    sliding: float = 1.5,
    torsional: float = 0.05,
    rolling: float = 0.0001,
) -> int:
    """Raise the friction of the 2F-85 pad boxes (``*_pad1``, ``*_pad2``); returns the count."""
    count = 0
    for side in ("left", "right"):
        for k in (1, 2):
            geom = spec.geom(f"{prefix}{side}_pad{k}")
            if geom is None:
                raise ValueError(f"prefix: no geom named {prefix}{side}_pad{k!s} in the spec")
            geom.friction = np.array([sliding, torsional, rolling], dtype=float)
            count += 1
    return count


#: Bodies of the two fingers that must not collide with each other, (left, right) pairs.
ROBOTIQ_2F85_FINGER_PAIRS = (
    ("left_pad", "right_pad"),
    ("left_follower", "right_follower"),
    ("left_driver", "right_driver"),
)


def add_robotiq_finger_exclude(spec: mujoco.MjSpec, prefix: str = "") -> None:
    """Exclude contacts between the two finger linkages (they touch on an empty close)."""
    for a, b in ROBOTIQ_2F85_FINGER_PAIRS:
        exclude = spec.add_exclude()
        exclude.bodyname1 = f"{prefix}{a}"
        exclude.bodyname2 = f"{prefix}{b}"


def load_robotiq_2f85_spec(
    *, site_name: str = ROBOTIQ_GRASP_SITE, model: str = "auto"
) -> mujoco.MjSpec:
    """The 2F-85 spec with a TSR-convention grasp site at the palm and frictional pads.

    ``model`` picks the Menagerie 2F-85 or the built-in 2F-85-class gripper (see
    :mod:`mj_manipulator.world.model_source`); both get the same site and pad friction.
    """
    from mj_manipulator.world.model_source import model_spec

    spec = model_spec("robotiq_2f85", model, entry="2f85")
    # base_mount opens the fingers along x; the palm frame wants y: rotate -90 deg about z.
    pos = [0.0, 0.0, ROBOTIQ_2F85_PALM_OFFSET_FROM_MOUNT]
    quat = [np.sqrt(0.5), 0.0, 0.0, -np.sqrt(0.5)]
    site = spec.site(ROBOTIQ_GRASP_SITE)  # the built-in gripper brings its own
    if site is None:
        spec_body(spec, ROBOTIQ_2F85_MOUNT_BODY).add_site(name=site_name, pos=pos, quat=quat)
    else:
        site.name = site_name
        site.pos, site.quat = np.array(pos), np.array(quat)
    add_robotiq_pad_friction(spec)
    return spec


def attach_robotiq_2f85(
    arm_spec: mujoco.MjSpec,
    flange_site: str,
    *,
    prefix: str = "gripper/",
    site_name: str = ROBOTIQ_GRASP_SITE,
    model: str = "auto",
) -> str:
    """Attach a 2F-85 to ``flange_site`` of ``arm_spec``; returns the grasp site name.

    ``model`` picks the Menagerie 2F-85 or the built-in one (use the arm's source). Copies
    the gripper's contact options (elliptic cone, impratio) into the arm spec, since
    ``spec.attach`` does not merge ``<option>``, and excludes finger self-contact.
    """
    site = arm_spec.site(flange_site)
    if site is None:
        raise ValueError(f"flange_site: no site named {flange_site!r} in the arm spec")
    gripper = load_robotiq_2f85_spec(site_name=site_name, model=model)
    arm_spec.option.cone = gripper.option.cone
    arm_spec.option.impratio = max(arm_spec.option.impratio, gripper.option.impratio)
    arm_spec.attach(gripper, prefix=prefix, site=site)
    add_robotiq_finger_exclude(arm_spec, prefix)
    _logger.debug("attached a 2F-85 at %s with prefix %r", flange_site, prefix)
    return f"{prefix}{site_name}"

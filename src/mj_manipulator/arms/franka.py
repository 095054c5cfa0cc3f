"""Franka Emika Panda (Menagerie ``franka_emika_panda``): 7-DOF arm with the Franka Hand.

Helpers fix what the Menagerie model lacks for manipulation: a grasp site at the palm,
gravity compensation, a constant-force grip, a finger-pair contact exclude and grippier
pads. EAIK locks joint 7 (index 6): with 16 lock values it solved 99.3 % of random
in-limit poses in our measurement (joint 6: 98.9 %, joint 4: 89 %, the others do not
decompose), and an end joint needs only one EAIK robot.
"""

from __future__ import annotations

import logging

import mujoco
import numpy as np

from mj_manipulator.arms.factory import ArmDescription, arm_factory
from mj_manipulator.core.mujoco_model import add_subtree_gravcomp, name_to_id, spec_body
from mj_manipulator.core.validation import non_negative, positive
from mj_manipulator.grippers.franka import FRANKA_HAND_BODY, FRANKA_PALM_OFFSET_FROM_HAND

logger = logging.getLogger(__name__)

FRANKA_JOINT_NAMES = tuple(f"joint{i}" for i in range(1, 8))
FRANKA_ACTUATOR_NAMES = tuple(f"actuator{i}" for i in range(1, 8))
#: Menagerie ``home`` keyframe (arm joints).
FRANKA_HOME = np.array([0.0, 0.0, 0.0, -1.57079, 0.0, 1.57079, -0.7853])
#: Franka FCI documentation, joint velocity limits (rad/s); halved.
FRANKA_VELOCITY_LIMITS = np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]) * 0.5
#: Franka FCI documentation, joint acceleration limits (rad/s²); halved.
FRANKA_ACCELERATION_LIMITS = np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]) * 0.5
FRANKA_EE_SITE = "grasp_site"
FRANKA_BASE_BODY = "link0"
FRANKA_GRIPPER_ACTUATOR = "actuator8"
#: The wrist actuators (12 N m force limit) and the servo damping the bundled setup gives
#: them (N m s/rad). The Menagerie's 200 makes ``kd * timestep / M`` 3.75 on joint 7
#: (0.107 kg m² with armature) at a 2 ms step: when a fast start saturates the actuator, the
#: damping turns explicit, and explicit damping is unstable above 2 (a ±12 N m limit cycle).
#: 100 gives 1.87, a damping ratio of about 3.4 against kp = 2000.
FRANKA_WRIST_ACTUATORS = ("actuator5", "actuator6", "actuator7")
FRANKA_WRIST_SERVO_KD = 100.0
FRANKA_GRIPPER_TENDON = "split"
FRANKA_FINGER_BODIES = ("left_finger", "right_finger")
#: Control value of the Menagerie gripper actuator when fully open / fully closed.
FRANKA_CTRL_OPEN = 255.0
FRANKA_CTRL_CLOSED = 0.0
#: Length of tendon ``split`` (mean finger travel) with the hand fully open, metres.
FRANKA_TENDON_OPEN = 0.04
#: Locked joint index for EAIK (see module docstring).
FRANKA_LOCKED_JOINT = 6

FRANKA = ArmDescription(
    name="franka",
    joint_names=FRANKA_JOINT_NAMES,
    actuator_names=FRANKA_ACTUATOR_NAMES,
    velocity_limits=FRANKA_VELOCITY_LIMITS,
    acceleration_limits=FRANKA_ACCELERATION_LIMITS,
    home=FRANKA_HOME,
    default_ee_site=FRANKA_EE_SITE,
    locked_joint_index=FRANKA_LOCKED_JOINT,
    missing_site_hint="call add_franka_ee_site(spec) before compiling the model",
)


def add_franka_ee_site(
    spec: mujoco.MjSpec, site_name: str = FRANKA_EE_SITE, prefix: str = ""
) -> mujoco.MjsSite:
    """Add the grasp site on ``hand`` at the palm (z = approach, y = finger opening)."""
    if spec.site(prefix + site_name) is not None:
        raise ValueError(f"the spec already has a site named {prefix + site_name!r}")
    return spec_body(spec, prefix + FRANKA_HAND_BODY).add_site(
        name=prefix + site_name, pos=[0.0, 0.0, FRANKA_PALM_OFFSET_FROM_HAND], quat=[1, 0, 0, 0]
    )


def add_franka_gravcomp(spec: mujoco.MjSpec, prefix: str = "") -> int:
    """Enable gravity compensation on the whole Panda subtree; returns the number of bodies."""
    return add_subtree_gravcomp(spec, prefix + FRANKA_BASE_BODY)


def set_franka_wrist_damping(
    spec: mujoco.MjSpec, kd: float = FRANKA_WRIST_SERVO_KD, prefix: str = ""
) -> None:
    """Set the servo damping of the wrist actuators (see ``FRANKA_WRIST_SERVO_KD``)."""
    kd = positive(kd, "kd")
    for name in FRANKA_WRIST_ACTUATORS:
        actuator = spec.actuator(prefix + name)
        if actuator is None:
            raise ValueError(f"the spec has no actuator named {prefix + name!r}")
        bias = np.array(actuator.biasprm, dtype=float)
        bias[2] = -kd  # position servo: force = kp * ctrl - kp * q - kd * qdot
        actuator.biasprm = bias


def add_franka_finger_exclude(spec: mujoco.MjSpec, prefix: str = "") -> None:
    """Exclude left_finger/right_finger contacts (they interpenetrate on an empty close)."""
    left, right = (spec_body(spec, prefix + n).name for n in FRANKA_FINGER_BODIES)
    exclude = spec.add_exclude()
    exclude.bodyname1 = left
    exclude.bodyname2 = right


def add_franka_pad_friction(
    spec: mujoco.MjSpec, sliding: float = 1.5, torsional: float = 0.05, prefix: str = ""
) -> int:
    """Set sliding/torsional friction on every colliding finger geom; returns how many."""
    sliding = positive(sliding, "sliding")
    torsional = non_negative(torsional, "torsional")
    count = 0
    for name in FRANKA_FINGER_BODIES:
        for geom in spec_body(spec, prefix + name).geoms:
            if geom.contype or geom.conaffinity:
                friction = np.array(geom.friction, dtype=float)
                friction[0], friction[1] = sliding, torsional
                geom.friction = friction
                count += 1
    return count


def fix_franka_grip_force(
    model: mujoco.MjModel,
    target_force: float = 70.0,
    *,
    overshoot: float = 0.01,
    closing_speed: float = 0.1,
    prefix: str = "",
) -> int:
    """Make the hand squeeze with a constant ``target_force`` (N per pad) at any gap.

    The Menagerie ``actuator8`` is a soft position servo on tendon ``split`` (the mean
    finger opening, 0..0.04 m) whose force falls to zero as the fingers close. It is
    rewritten in the compiled model as a stiff, force-limited servo whose target at
    ctrl 0 lies ``overshoot`` metres beyond fully closed: blocked by an object of any
    width, it saturates at the force limit, i.e. a constant squeeze of ``target_force``
    on each pad (the tendon force is twice the pad force, each finger taking half).
    The 0..255 control range is kept: 255 targets the open limit exactly (no force
    pressing the fingers into it), values in between are position targets. A damping
    term limits free closing to roughly ``closing_speed`` (m/s); it is stable with the
    implicit / implicitfast integrators (the Menagerie default). Returns the actuator id.
    """
    target_force = positive(target_force, "target_force")
    overshoot = positive(overshoot, "overshoot")
    closing_speed = positive(closing_speed, "closing_speed")
    name = prefix + FRANKA_GRIPPER_ACTUATOR
    aid = name_to_id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name, "actuator")
    if model.actuator_trntype[aid] != mujoco.mjtTrn.mjTRN_TENDON:
        raise ValueError(f"actuator {name!r} must drive a tendon")
    lo, hi = (float(v) for v in model.actuator_ctrlrange[aid])
    if (lo, hi) != (FRANKA_CTRL_CLOSED, FRANKA_CTRL_OPEN):
        raise ValueError(f"actuator {name!r} ctrlrange must be [0, 255], got [{lo}, {hi}]")
    implicit = (mujoco.mjtIntegrator.mjINT_IMPLICIT, mujoco.mjtIntegrator.mjINT_IMPLICITFAST)
    if model.opt.integrator not in implicit:
        logger.warning(
            "fix_franka_grip_force: integrator %s treats the gripper damping explicitly; "
            "use implicitfast (Menagerie default) or expect the fingers to chatter",
            mujoco.mjtIntegrator(model.opt.integrator).name,
        )
    tendon_force = 2.0 * float(target_force)
    kp = tendon_force / float(overshoot)
    model.actuator_gaintype[aid] = mujoco.mjtGain.mjGAIN_FIXED
    model.actuator_biastype[aid] = mujoco.mjtBias.mjBIAS_AFFINE
    model.actuator_gainprm[aid, :] = 0.0
    model.actuator_gainprm[aid, 0] = kp * (FRANKA_TENDON_OPEN + overshoot) / (hi - lo)
    model.actuator_biasprm[aid, :] = 0.0
    model.actuator_biasprm[aid, 0] = -kp * overshoot
    model.actuator_biasprm[aid, 1] = -kp
    model.actuator_biasprm[aid, 2] = -tendon_force / float(closing_speed)
    model.actuator_forcelimited[aid] = 1
    model.actuator_forcerange[aid] = (-tendon_force, tendon_force)
    return int(aid)


create_franka_arm = arm_factory(
    FRANKA,
    "create_franka_arm",
    "Panda Arm (needs the grasp site: call :func:`add_franka_ee_site` on the spec first).",
)

"""Actuation of the built-in models: position servos, fixed tendons and joint couplings."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import mujoco
import numpy as np

from mj_manipulator.world.models.parts import f64


@dataclass(frozen=True)
class Servo:
    """A position servo ``force = gain ctrl - kp q - kd qdot`` on a joint or a tendon.

    ``gain`` defaults to ``kp`` (ctrl is the target position); the hand servos use
    ``gain = kp * travel / 255`` so that ctrl 0..255 spans the travel, as the Menagerie does.
    """

    name: str
    target: str
    kp: float
    kd: float
    ctrl_lower: float
    ctrl_upper: float
    force_limit: float | None = None
    tendon: bool = False
    gain: float | None = None


def add_servos(spec: mujoco.MjSpec, servos: Iterable[Servo]) -> None:
    """Add position servos (general actuators with affine bias) in order."""
    for servo in servos:
        act = spec.add_actuator()
        act.name = servo.name
        act.trntype = mujoco.mjtTrn.mjTRN_TENDON if servo.tendon else mujoco.mjtTrn.mjTRN_JOINT
        act.target = servo.target
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        gain = servo.kp if servo.gain is None else servo.gain
        act.gainprm = f64(gain, *[0.0] * 9)
        act.biasprm = f64(0.0, -servo.kp, -servo.kd, *[0.0] * 7)
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.ctrlrange = f64(servo.ctrl_lower, servo.ctrl_upper)
        if servo.force_limit is not None:
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.forcerange = f64(-servo.force_limit, servo.force_limit)


def add_fixed_tendon(spec: mujoco.MjSpec, name: str, joints: Iterable[tuple[str, float]]) -> None:
    """A fixed tendon: the weighted sum of joint positions (``(joint, coefficient)`` pairs)."""
    tendon = spec.add_tendon()
    tendon.name = name
    for joint, coef in joints:
        tendon.wrap_joint(joint, coef)


def add_joint_coupling(
    spec: mujoco.MjSpec,
    follower: str,
    leader: str,
    ratio: float,
    *,
    solref: tuple[float, float] = (0.005, 1.0),
    solimp: tuple[float, float, float] = (0.95, 0.99, 0.001),
) -> None:
    """Joint equality ``q_follower = ratio * q_leader`` (stiff, as the Menagerie hands use)."""
    eq = spec.add_equality()
    eq.type = mujoco.mjtEq.mjEQ_JOINT
    eq.name1, eq.name2 = follower, leader
    data = np.array(eq.data, dtype=float)
    data[:5] = (0.0, ratio, 0.0, 0.0, 0.0)
    eq.data = data
    eq.solref = f64(*solref)
    eq.solimp = f64(*solimp, 0.5, 2.0)

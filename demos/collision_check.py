"""Grasp-aware collision checking on the Menagerie Panda: live and snapshot modes, clearance,
and the python-fcl path certificate. Headless; prints what it finds.

    MENAGERIE_ROOT=/path/to/menagerie uv run python demos/collision_check.py
"""

from __future__ import annotations

import mujoco
import numpy as np

from mj_manipulator import CollisionChecker, GraspManager
from mj_manipulator.collision.continuous import ContinuousCollisionChecker
from mj_manipulator.core.config import ArmConfig, KinematicLimits
from mj_manipulator.model.arm import Arm
from mj_manipulator.world.environment import Environment
from mj_manipulator.world.menagerie import menagerie_scene

JOINTS = [f"joint{i}" for i in range(1, 8)]
TABLE_TOP = 0.4


def build_env() -> Environment:
    """Panda + table + two cans, a grasp site on the hand, finger pair excluded."""
    spec = mujoco.MjSpec.from_file(str(menagerie_scene("franka_emika_panda")))
    table = spec.worldbody.add_body(name="table", pos=[0.55, 0.0, TABLE_TOP / 2])
    table.add_geom(name="table_top", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.25, 0.4, 0.2])
    for i, (x, y) in enumerate(((0.5, -0.2), (0.6, 0.2))):
        can = spec.worldbody.add_body(name=f"can_{i}", pos=[x, y, TABLE_TOP + 0.06])
        can.add_freejoint()
        can.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.03, 0.06], mass=0.3)
    spec.body("hand").add_site(name="grasp_site", pos=[0.0, 0.0, 0.1034])
    spec.add_exclude(bodyname1="left_finger", bodyname2="right_finger")
    env = Environment(spec)
    mujoco.mj_resetDataKeyframe(env.model, env.data, 0)
    mujoco.mj_forward(env.model, env.data)
    return env


def reach_down(arm: Arm, position, q_start) -> np.ndarray:
    """Damped least squares on the Arm's Jacobian: grasp site at ``position``, hand down."""
    R_goal = np.diag([1.0, -1.0, -1.0])
    q = np.array(q_start, dtype=float)
    for _ in range(200):
        T = arm.forward_kinematics(q)
        R_err = R_goal @ T[:3, :3].T
        rot = 0.5 * np.array(
            [R_err[2, 1] - R_err[1, 2], R_err[0, 2] - R_err[2, 0], R_err[1, 0] - R_err[0, 1]]
        )
        err = np.concatenate([np.asarray(position) - T[:3, 3], rot])
        if np.linalg.norm(err) < 1e-9:
            break
        J = arm.get_jacobian(q)
        q = arm.clip_to_limits(q + J.T @ np.linalg.solve(J @ J.T + 1e-8 * np.eye(6), err))
    return q


def describe(checker: CollisionChecker, q, label: str) -> None:
    bad = checker.get_contacts(q, include_allowed=False)
    pairs = sorted(
        {f"{c.body1}-{c.body2} ({c.kind.value}, {1e3 * c.penetration:.1f} mm)" for c in bad}
    )
    verdict = "valid" if checker.is_valid(q) else "INVALID"
    print(
        f"{label:<42} {verdict:<8} clearance {1e3 * checker.clearance(q, 0.1):7.1f} mm  {pairs[:2]}"
    )


def main() -> None:
    env = build_env()
    model, data = env.model, env.data
    limits = KinematicLimits(velocity=np.ones(7), acceleration=np.ones(7))
    grasp_manager = GraspManager(model, data)
    arm = Arm(env, ArmConfig("panda", JOINTS, limits, "grasp_site"), grasp_manager=grasp_manager)
    checker = CollisionChecker.for_arm(arm)
    q_home = arm.get_joint_positions()

    print("== empty hand")
    describe(checker, q_home, "home")
    q_low = reach_down(arm, [0.45, 0.0, TABLE_TOP - 0.02], q_home)
    describe(checker, q_low, "hand 2 cm into the table")

    # Put the fingers around can_0 (teleport the arm, close the fingers to touch it).
    q_grasp = reach_down(arm, [0.5, -0.2, TABLE_TOP + 0.06 + 0.03], q_home)
    arm.set_joint_positions(q_grasp)
    data.qpos[7:9] = 0.029
    mujoco.mj_forward(model, data)
    describe(checker, q_grasp, "fingers on can_0, not marked grasped")

    print("== holding can_0 (mark_grasped + attach_object)")
    grasp_manager.mark_grasped("can_0", arm.name)
    grasp_manager.attach_object("can_0", "hand")
    describe(checker, q_grasp, "grasp pose (can resting on the table)")
    q_lift = reach_down(arm, [0.45, -0.1, 0.65], q_grasp)
    describe(checker, q_lift, "lifted")
    q_press = reach_down(arm, [0.5, -0.2, TABLE_TOP + 0.06 + 0.03 - 0.01], q_grasp)
    describe(checker, q_press, "can pressed 1 cm into the table")

    print("== snapshot for a planner thread, then the live state changes")
    snapshot = checker.snapshot()
    grasp_manager.mark_released("can_0")
    grasp_manager.detach_object("can_0")
    print(
        f"live checker at the grasp pose: valid={checker.is_valid(q_grasp)} (can is no longer held)"
    )
    print(
        f"snapshot at the grasp pose:     valid={snapshot.is_valid(q_grasp)} (frozen grasp state)"
    )

    print("== python-fcl certificate of two segments (snapshot state, can held)")
    certificate = ContinuousCollisionChecker(snapshot)
    for label, q_to in (("lift", q_lift), ("press", q_press)):
        report = certificate.check_segment(q_grasp, q_to)
        c = report.contact
        outcome = (
            "certified free"
            if c is None
            else (f"{c.status.value}: {c.body1}-{c.body2} at {c.fraction:.2f} of the segment")
        )
        print(f"{label:<6} {outcome}  ({report.samples} poses, {report.fcl_tests} fcl tests)")


if __name__ == "__main__":
    main()

"""Inverse kinematics on three Menagerie arms: analytic (EAIK) and the numerical fallback.

    export MENAGERIE_ROOT=/path/to/mujoco_menagerie   # or let mujoco-menagerie download
    uv run python demos/ik_solver.py

For each arm: pick a target pose (the FK of a known configuration), ask for every
valid IK solution, check the nearest one with MuJoCo's own forward kinematics, and time
the call. Everything runs headless.
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

from mj_manipulator.arms import (
    add_franka_ee_site,
    create_franka_arm,
    create_gen3_arm,
    create_iiwa14_arm,
    create_ur5e_arm,
)
from mj_manipulator.core.transforms import make_pose
from mj_manipulator.world.environment import Environment
from mj_manipulator.world.menagerie import menagerie_file

np.set_printoptions(precision=3, suppress=True)


def build_arms():
    """The demo arms: UR5e, Franka (needs a grasp site), iiwa 14 and Kinova Gen3."""
    ur5e = create_ur5e_arm(Environment(menagerie_file("universal_robots_ur5e", "scene.xml")))

    spec = mujoco.MjSpec.from_file(str(menagerie_file("franka_emika_panda", "scene.xml")))
    add_franka_ee_site(spec)  # the Menagerie Panda has no sites
    franka = create_franka_arm(Environment(spec))

    iiwa = create_iiwa14_arm(Environment(menagerie_file("kuka_iiwa_14", "scene.xml")))
    gen3 = create_gen3_arm(Environment(menagerie_file("kinova_gen3", "scene.xml")))
    return [ur5e, franka, iiwa, gen3]


def show(arm, q_goal: np.ndarray) -> None:
    """Solve IK for the pose at ``q_goal`` starting from home and print what came back."""
    arm.set_joint_positions(arm.config.home)  # IK orders solutions by distance to this
    target = arm.forward_kinematics(q_goal)

    solutions = arm.inverse_kinematics(target)  # valid (in-limit) solutions, nearest first

    times = []
    for _ in range(20):  # steady-state cost of the solver call itself
        t0 = time.perf_counter()
        arm.ik_solver.solve_valid(target)
        times.append(time.perf_counter() - t0)
    median_us = 1e6 * float(np.median(times))

    kind = type(arm.ik_solver).__name__
    print(f"\n{arm.name} ({arm.dof}-DOF, {kind}): {len(solutions)} solutions")
    print(f"  solve_valid          {median_us:.0f} µs per call (median of 20)")
    if not solutions:
        print("  no solution")
        return
    best = solutions[0]
    reached = arm.forward_kinematics(best)
    pos_err = np.linalg.norm(reached[:3, 3] - target[:3, 3])
    rot_err = np.abs(reached[:3, :3] - target[:3, :3]).max()
    print(f"  target position      {target[:3, 3]}")
    print(f"  nearest to home      {best}")
    print(f"  FK error             {pos_err:.1e} m, {rot_err:.1e} (rotation entries)")
    print(f"  distance from home   {np.linalg.norm(best - arm.config.home):.3f} rad")
    if len(solutions) > 1:
        print(f"  next nearest         {solutions[1]}")


def main() -> None:
    """Run the demo on every arm."""
    rng = np.random.default_rng(0)
    arms = build_arms()
    for arm in arms:
        lo, hi = arm.get_joint_limits()
        q_goal = np.clip(arm.config.home + rng.uniform(-0.5, 0.5, arm.dof), lo, hi)
        show(arm, q_goal)
    far_away = make_pose(translation=[3.0, 0.0, 0.5])
    print(f"\nunreachable pose 3 m away: {arms[0].inverse_kinematics(far_away)}")


if __name__ == "__main__":
    main()

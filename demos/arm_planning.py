"""CBiRRT motion planning on the Franka: configurations, poses, TSRs, constraints, retiming.

Run headless (needs the Menagerie Panda: export MENAGERIE_ROOT=/path/to/mujoco_menagerie):

    uv run python demos/arm_planning.py
"""

from __future__ import annotations

import mujoco
import numpy as np

from mj_manipulator.arms.franka import (
    add_franka_ee_site,
    add_franka_finger_exclude,
    create_franka_arm,
)
from mj_manipulator.tsr import TSR
from mj_manipulator.world.environment import Environment
from mj_manipulator.world.menagerie import menagerie_scene
from mj_manipulator.world.objects import add_object_to_spec

READY = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785])


def build_scene() -> Environment:
    """Panda scene with a worktop, two cans and a box."""
    spec = mujoco.MjSpec.from_file(str(menagerie_scene("franka_emika_panda")))
    add_franka_ee_site(spec)
    add_franka_finger_exclude(spec)
    pose = np.eye(4)
    pose[:3, 3] = [0.55, 0.0, 0.16]
    add_object_to_spec(spec, "worktop", "worktop_0", pose)
    for k, (kind, xy) in enumerate(
        [("can", (0.45, 0.2)), ("can", (0.6, -0.2)), ("cracker_box", (0.65, 0.05))]
    ):
        pose = np.eye(4)
        pose[:3, 3] = [xy[0], xy[1], 0.2]
        add_object_to_spec(spec, kind, f"{kind}_{k}", pose)
    env = Environment(spec)
    env.data.qpos[:7] = READY
    env.data.qpos[7:9] = 0.04
    mujoco.mj_forward(env.model, env.data)
    return env


def show(label: str, result) -> None:
    """One line per planning result."""
    if result.success:
        print(
            f"{label:<28} {result.status.name:<8} {len(result.path):3d} waypoints, "
            f"{result.path_length:5.2f} rad, {result.planning_time * 1e3:6.1f} ms, "
            f"goal_index={result.goal_index}"
        )
    else:
        print(f"{label:<28} {result.status.name:<8} ({result.message})")


def main() -> None:
    """Plan a few motions and print what came back."""
    env = build_scene()
    arm = create_franka_arm(env)
    T_ready = arm.get_ee_pose()

    # 1. a joint configuration (seeded: the same seed gives the same path)
    q_goal = READY + np.array([0.9, 0.3, 0.0, 0.4, 0.0, -0.3, 0.5])
    r = arm.plan_to_configuration(q_goal, seed=0)
    show("plan_to_configuration", r)

    # 2. an end-effector pose: a point TSR, IK inside the planner
    above_can = np.eye(4)
    above_can[:3, :3] = np.diag([1.0, -1.0, -1.0])  # palm facing down
    above_can[:3, 3] = [0.45, 0.2, 0.45]
    show("plan_to_pose", arm.plan_to_pose(above_can, seed=0))

    # 3. several poses: the result says which one was reached
    unreachable = above_can.copy()
    unreachable[:3, 3] = [3.0, 0.0, 0.5]
    show("plan_to_poses", arm.plan_to_poses([unreachable, above_can], seed=0))

    # 4. a goal region: anywhere in a 10 cm square at this height, any yaw about the approach
    Bw = np.zeros((6, 2))
    Bw[0] = Bw[1] = [-0.05, 0.05]
    Bw[5] = [-np.pi, np.pi]
    region = TSR(T0_w=above_can, Bw=Bw)
    show("plan_to_tsrs", arm.plan_to_tsrs([region], seed=0))

    # 5. a path constraint: keep the palm facing down (±0.1 rad tilt) the whole way
    level = np.zeros((6, 2))
    level[:3] = [-2.0, 2.0]
    level[3] = level[4] = [-0.1, 0.1]
    level[5] = [-np.pi, np.pi]
    T0 = np.eye(4)
    T0[:3, :3] = above_can[:3, :3]
    upright = TSR(T0_w=T0, Tw_e=np.eye(4), Bw=level)
    arm.set_joint_positions(arm.plan_to_pose(above_can, seed=0).path[-1])
    target = above_can.copy()
    target[:3, 3] = [0.6, -0.2, 0.45]
    r = arm.plan_to_pose(target, constraint_tsrs=[upright], seed=0)
    show("plan_to_pose + constraint", r)
    if r.success:
        worst = max(upright.distance(arm.forward_kinematics(q))[0] for q in r.path)
        print(f"{'':<28} worst constraint distance over the waypoints: {worst:.1e}")

    # 6. failures are results, not exceptions
    into_worktop = READY + np.array([0.0, 1.4, 0.0, 1.5, 0.0, 0.0, 0.0])
    show("goal in collision", arm.plan_to_configuration(into_worktop))
    show("tiny timeout", arm.plan_to_configuration(q_goal, timeout=1e-4))

    # 7. time-parameterize with TOPP-RA under the arm's limits
    arm.set_joint_positions(READY)
    r = arm.plan_to_pose(above_can, seed=0)
    traj = arm.retime(r)
    print(f"retime: duration {traj.duration:.2f} s, {len(traj.positions)} samples at 125 Hz")
    print(f"EE pose before planning == after: {np.allclose(T_ready, arm.get_ee_pose())}")


if __name__ == "__main__":
    main()

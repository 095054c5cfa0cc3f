"""Constrained-planning benchmark: carry a can upright across the bundled Franka worktop.

Each problem is drawn from a seed on the bundled Franka recycling scene (five cans and the
tote scattered by the scenario): one can is held in a top grasp where it stands (the pick
pose: arm teleported, the can attached to the hand), and the place pose puts it down
upright on a free spot of the worktop at least 25 cm away, with a random yaw, or above
the tote (half of the problems). The plan must keep the can upright: a
path TSR on the hand in a world-aligned frame, roll and pitch within ±``--tilt`` rad,
yaw and position free. ``Arm.plan_to_configuration(goal, constraint_tsrs=[tsr])`` plans
it (certified, with the held can); every returned waypoint is then checked independently
of the planner's projection: the hand's rotation relative to its start, read as fixed-axis
roll/pitch/yaw (``matrix_to_rpy``), must have |roll|, |pitch| <= tilt + 1e-3. TSR
projection cost is timed on the hand poses the planner visited.

    uv run python scripts/bench_constrained.py                 # 24 problems
    uv run python scripts/bench_constrained.py --problems 40 --tilt 0.05
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import mujoco
import numpy as np

from mj_manipulator.apps.robots import build_robot
from mj_manipulator.core.transforms import make_pose
from mj_manipulator.planning.arm_planner import planning_context
from mj_manipulator.planning.constraints import tsr_distance_and_closest
from mj_manipulator.tsr import TSR
from mj_manipulator.tsr.rpy import matrix_to_rpy

CAN_HEIGHT = 0.123
#: Palm (grasp site) below the can's top in the top grasp (negative: above; the fingertips
#: reach 4.6 cm below the palm).
PALM_BELOW_TOP = -0.005
CHECK_TOL = 1e-3


def _hand_down(yaw: float) -> np.ndarray:
    """Rotation of a grasp site pointing down (z = -world z), fingers along ``yaw``."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[-s, c, 0.0], [c, s, 0.0], [0.0, 0.0, -1.0]])


def upright_tsr(hand_pose: np.ndarray, tilt: float) -> TSR:
    """Path TSR: the hand's rotation may yaw freely about world z and tilt by ±tilt."""
    bounds = np.array([[-5.0, 5.0]] * 3 + [[-tilt, tilt], [-tilt, tilt], [-math.pi, math.pi]])
    return TSR(T0_w=make_pose(np.eye(3), hand_pose[:3, 3]), Tw_e=make_pose(hand_pose[:3, :3]),
               Bw=bounds)  # fmt: skip


def make_problem(seed: int, tilt: float):
    """(robot, arm, goal configuration, tsr, start pose) for one seed, or None."""
    rng = np.random.default_rng(seed)
    robot = build_robot("franka", "recycling", seed=seed)
    arm = robot.arms["franka"]
    env, gm = robot.env, robot.grasp_manager
    ctx = planning_context(arm)
    cans = [n for n in env.active_objects("can")]
    for name in rng.permutation(cans):
        base = env.get_object_pose(name)
        top = base[:3, 3] + [0.0, 0.0, CAN_HEIGHT]
        yaw = rng.uniform(-math.pi, math.pi)
        grasp = make_pose(_hand_down(yaw), top - [0.0, 0.0, PALM_BELOW_TOP])
        start_pose = grasp
        arm.set_joint_positions(arm.config.home)
        ctx.sync()
        starts = [q for q in arm.inverse_kinematics(start_pose, arm.config.home)
                  if ctx.checker.is_valid(q)]  # fmt: skip
        if not starts:
            continue
        q_start = starts[0]
        # the hand closes on the can where it stands: attach the can to the hand
        arm.set_joint_positions(q_start)
        mujoco.mj_forward(env.model, env.data)
        gm.mark_grasped(name, arm.name)
        gm.attach_object(name, arm.gripper.attach_body)
        ctx.sync()
        if not ctx.checker.is_valid(q_start):
            gm.detach_object(name)
            gm.mark_released(name)
            continue
        tsr = upright_tsr(start_pose, tilt)
        worktop = robot.get_worktop_pose()
        half = np.array(worktop.size) / 2 - 0.06
        into_tote = seed % 2 == 1
        tote = [n for n in env.active_objects("yellow_tote")]
        for _ in range(60):
            if into_tote and tote:
                centre = env.get_object_pose(tote[0])[:3, 3] + [*rng.uniform(-0.04, 0.04, 2), 0.0]
                height = centre[2] + 0.2 + CAN_HEIGHT - PALM_BELOW_TOP  # 20 cm above its floor
            else:
                x, y = rng.uniform(-half[0], half[0]), rng.uniform(-half[1], half[1])
                centre = (worktop.pose @ make_pose(None, [x, y, 0.0]))[:3, 3]
                height = start_pose[2, 3] + centre[2] - base[2, 3]
                others = [env.get_object_pose(n)[:3, 3] for n in env.active_objects()
                          if n != name]  # fmt: skip
                if any(np.hypot(*(centre[:2] - o[:2])) < 0.12 for o in others):
                    continue
            if np.hypot(*(centre[:2] - base[:2, 3])) < 0.25:
                continue
            goal_pose = make_pose(
                _hand_down(yaw + rng.uniform(-math.pi, math.pi)), [centre[0], centre[1], height]
            )
            goals = [q for q in arm.inverse_kinematics(goal_pose, q_start)
                     if ctx.checker.is_valid(q)]  # fmt: skip
            if goals:
                return robot, arm, goals[0], tsr, start_pose, name
        gm.detach_object(name)
        gm.mark_released(name)
    return None


def inside(tsr: TSR, start_pose: np.ndarray, T: np.ndarray, tilt: float) -> bool:
    """The independent check: roll and pitch of T's rotation relative to the start's."""
    R = T[:3, :3] @ start_pose[:3, :3].T  # world-frame rotation from the start hand
    roll, pitch, _ = matrix_to_rpy(R)
    return abs(roll) <= tilt + CHECK_TOL and abs(pitch) <= tilt + CHECK_TOL


def main(argv: list[str] | None = None) -> int:
    """Draw the problems, plan them, check them; print medians."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problems", type=int, default=24)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--tilt", type=float, default=0.1, help="roll/pitch bound (rad)")
    parser.add_argument("--timeout", type=float, default=5.0)
    args = parser.parse_args(argv)
    times, solved, waypoints, bad_points, proj = [], 0, 0, 0, []
    seed, done = args.first_seed, 0
    while done < args.problems:
        problem = make_problem(seed, args.tilt)
        seed += 1
        if problem is None:
            continue
        _robot, arm, goal, tsr, start_pose, can = problem
        done += 1
        r = arm.plan_to_configuration(goal, constraint_tsrs=[tsr], timeout=args.timeout, seed=0)
        times.append(r.planning_time)
        solved += r.success
        if r.success:
            for q in r.path:
                T = arm.forward_kinematics(q)
                waypoints += 1
                bad_points += not inside(tsr, start_pose, T, args.tilt)
                t0 = time.perf_counter()
                tsr_distance_and_closest(tsr, T @ make_pose(_tilt_rotation(q)))
                proj.append(time.perf_counter() - t0)
        print(
            f"seed {seed - 1}: {can} {r.status.name} {1e3 * r.planning_time:.0f} ms, "
            f"{len(r.path) if r.success else 0} waypoints, projections "
            f"{int(r.stats.get('projections', 0))}",
            flush=True,
        )
    t = np.array(times) * 1e3
    print(
        f"{done} carry problems (tilt ±{args.tilt:g} rad): solved {solved}/{done}, planning time "
        f"median {np.median(t):.0f} ms / p90 {np.percentile(t, 90):.0f} ms / max {t.max():.0f} ms"
        f" (target median 200 ms: ratio {np.median(t) / 200:.2f}); waypoints outside the "
        f"constraint {bad_points}/{waypoints}; TSR projection median "
        f"{1e6 * np.median(proj):.1f} us per call (target 100 us)"
    )
    return 0


def _tilt_rotation(q: np.ndarray) -> np.ndarray:
    """A small, configuration-dependent tilt, so projections start outside the set."""
    a = 0.2 * math.sin(float(q[0]) * 7.0)
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


if __name__ == "__main__":
    sys.exit(main())

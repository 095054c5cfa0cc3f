"""Benchmark teleoperation and the servo primitives on the bundled Franka.

    MENAGERIE_ROOT=/path/to/menagerie uv run python scripts/bench_teleop.py [--quick]

Prints, per mode (kinematic / physics):

* teleop speed caps: peak per-period EE speed over the cap for twist and pose input
  (the cap is "held within 5 %" when the ratio is <= 1.05);
* convergence of ``CartesianController.move_to`` and ``servo_to_pose`` on random reachable
  targets (measured error after a short settle, against 5 mm / 0.05 rad);
* physics tracking: measured EE displacement over the commanded one for Cartesian moves;
* wall-clock cost of one teleop step (medians).

Nothing is asserted here; the tests assert behaviour.
"""

from __future__ import annotations

import argparse
import itertools
import logging
import os
import sys
import time

import numpy as np
from tqdm import tqdm

from mj_manipulator.control.cartesian import CartesianController
from mj_manipulator.control.servo import SpeedProfile, safe_retract, servo_to_pose
from mj_manipulator.control.teleop import TeleopConfig, TeleopController
from mj_manipulator.core.transforms import make_pose, pose_error, rotation_about, rotation_log

#: Progress bars go to stderr and switch themselves off when it is not a terminal.
PROGRESS = {"file": sys.stderr, "disable": None, "leave": False}

SCENE = {"objects": {"can": 1}}


def _speeds(poses: list[np.ndarray], dt: float) -> tuple[np.ndarray, np.ndarray]:
    P = np.asarray(poses)
    v = np.linalg.norm(np.diff(P[:, :3, 3], axis=0), axis=1) / dt
    w = np.array(
        [
            np.linalg.norm(rotation_log(b[:3, :3] @ a[:3, :3].T)) / dt
            for a, b in itertools.pairwise(P)
        ]
    )
    return v, w


def _random_target(arm, rng) -> np.ndarray:
    """A pose within ±8 cm and ±0.4 rad (about a random axis) of the current EE pose."""
    T = arm.get_ee_pose()
    axis = rng.normal(size=3)
    R = rotation_about(axis, rng.uniform(-0.4, 0.4)) @ T[:3, :3]
    return make_pose(R, T[:3, 3] + rng.uniform(-0.08, 0.08, 3))


def bench_caps(robot, physics: bool) -> None:
    """Peak speed over cap for a twist sequence and for a pose target."""
    arm = robot.arms["franka"]
    cfg = TeleopConfig()
    sequence = (
        [[0.3, 0.1, 0.0, 0, 0, 0]] * 90
        + [[0, 0, 0, 0, 0, 3.0]] * 90
        + [[0, -0.3, 0, 0, 0, 0]] * 60
        + [[0.2, 0.0, 0.1, 0, 0, 2.0]] * 90
        + [[0, 0, 0, 0, 0, 0]] * 40
    )
    robot.reset(SCENE, seed=0)
    with robot.session(physics=physics) as ctx:
        teleop = TeleopController(arm, ctx, config=cfg)
        teleop.activate()
        poses = [arm.get_ee_pose()]
        costs = []
        for twist in sequence:
            teleop.set_target_twist(twist)
            t0 = time.perf_counter()
            teleop.step()
            costs.append(time.perf_counter() - t0)
            poses.append(arm.get_ee_pose())
        v, w = _speeds(poses, ctx.control_dt)
        print(
            f"  twist input : peak v/cap {v.max() / cfg.linear_speed:.4f}  "
            f"peak w/cap {w.max() / cfg.angular_speed:.4f}  "
            f"step {np.median(costs) * 1e6:.0f} us (median, incl. the sim tick)"
        )
        T = arm.get_ee_pose()
        target = make_pose(rotation_about([0, 0, 1], 1.2) @ T[:3, :3], T[:3, 3] + [-0.1, 0.1, 0.05])
        teleop.set_target_pose(target)
        poses, costs = [arm.get_ee_pose()], []
        for _ in range(500):
            t0 = time.perf_counter()
            teleop.step()
            costs.append(time.perf_counter() - t0)
            poses.append(arm.get_ee_pose())
        v, w = _speeds(poses, ctx.control_dt)
        dp, dr = pose_error(arm.get_ee_pose(), target)
        print(
            f"  pose input  : peak v/cap {v.max() / cfg.linear_speed:.4f}  "
            f"peak w/cap {w.max() / cfg.angular_speed:.4f}  final error {dp * 1e3:.3f} mm "
            f"{dr:.4f} rad  step {np.median(costs) * 1e6:.0f} us"
        )


def bench_convergence(robot, physics: bool, n: int, seed: int) -> None:
    """move_to and servo_to_pose on the same random targets."""
    arm = robot.arms["franka"]
    rng = np.random.default_rng(seed)
    rows = {"move_to": [], "servo_to_pose": []}
    mode = "physics" if physics else "kinematic"
    for _ in tqdm(range(n), desc=f"convergence ({mode})", unit="target", **PROGRESS):
        robot.reset(SCENE, seed=0)
        target = _random_target(arm, rng)
        for name in rows:
            robot.reset(SCENE, seed=0)
            with robot.session(physics=physics) as ctx:
                if name == "move_to":
                    controller = CartesianController.from_arm(arm)
                    ok = controller.move_to(
                        target,
                        ctx.control_dt,
                        speed=0.05,
                        angular_speed=0.5,
                        executor=lambda q, qd, c=ctx: c.step_cartesian("franka", q, qd),
                    ).success
                else:
                    ok = servo_to_pose(arm, ctx, target).success
                ctx.advance(0.3)
                dp, dr = pose_error(arm.get_ee_pose(), target)
            rows[name].append((ok, dp, dr))
    for name, data in rows.items():
        ok = sum(r[0] for r in data)
        dps = np.array([r[1] for r in data])
        drs = np.array([r[2] for r in data])
        within = int(np.sum((dps <= 0.005) & (drs <= 0.05)))
        print(
            f"  {name:14s}: success {ok}/{n}, within 5 mm & 0.05 rad {within}/{n}, "
            f"error median {np.median(dps) * 1e3:.2f} mm / {np.median(drs):.4f} rad, "
            f"max {dps.max() * 1e3:.2f} mm / {drs.max():.4f} rad"
        )


def bench_tracking(robot) -> None:
    """Physics: measured over commanded displacement for three Cartesian motions."""
    arm = robot.arms["franka"]
    results = []
    robot.reset(SCENE, seed=0)
    with robot.session(physics=True) as ctx:
        start = arm.get_ee_pose()[:3, 3]
        controller = CartesianController.from_arm(arm)
        controller.move(
            np.array([0, 0, -0.05, 0, 0, 0]),
            ctx.control_dt,
            max_distance=0.08,
            executor=lambda q, qd: ctx.step_cartesian("franka", q, qd),
        )
        ctx.advance(0.2)
        results.append(("CartesianController.move 8 cm", start, arm.get_ee_pose()[:3, 3], 0.08))
        start = arm.get_ee_pose()[:3, 3]
        out = safe_retract(arm, ctx, [0, 0.05, 0, 0, 0, 0], 0.1, speed=SpeedProfile(0.05))
        results.append(("safe_retract 10 cm", start, arm.get_ee_pose()[:3, 3], 0.1))
        assert out.steps > 0
        teleop = TeleopController(arm, ctx)
        teleop.activate()
        start = arm.get_ee_pose()[:3, 3]
        c0 = arm.forward_kinematics(teleop.q_command)[:3, 3]
        for _ in range(125):
            teleop.set_target_twist([0.05, 0, 0.03, 0, 0, 0])
            teleop.step()
        teleop.clear_target()
        for _ in range(25):
            teleop.step()
        commanded = float(np.linalg.norm(arm.forward_kinematics(teleop.q_command)[:3, 3] - c0))
        results.append(("teleop twist 1 s", start, arm.get_ee_pose()[:3, 3], commanded))
    for name, a, b, wanted in results:
        got = float(np.linalg.norm(b - a))
        print(f"  {name:30s}: {got * 1e3:6.2f} of {wanted * 1e3:6.2f} mm ({got / wanted:.1%})")


def main() -> None:
    """Run the benchmark and print its numbers."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer random targets")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    os.environ.setdefault("MUJOCO_GL", "egl")
    from mj_manipulator.demos.franka_setup import build_franka_robot

    robot = build_franka_robot(SCENE, seed=0)
    n = 4 if args.quick else 12
    print(f"load: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    for physics in (False, True):
        print(f"{'physics' if physics else 'kinematic'} mode")
        bench_caps(robot, physics)
        bench_convergence(robot, physics, n, args.seed)
    print("physics tracking (measured / commanded displacement)")
    bench_tracking(robot)


if __name__ == "__main__":
    main()

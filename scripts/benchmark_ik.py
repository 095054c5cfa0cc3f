"""Benchmark the IK solvers: time per solve_valid, success rate, FK error, ratio to target.

Poses are the forward kinematics of random in-limit configurations (seeded), so every
pose is reachable. The reference configuration is the arm's live (home) state.

    uv run python scripts/benchmark_ik.py                  # all arms
    uv run python scripts/benchmark_ik.py --arms ur5e franka --poses 2000 --repeat 3
    uv run python scripts/benchmark_ik.py --model builtin  # the built-in UR5e, Panda, iiwa 14

``--model`` picks the UR5e, Panda and iiwa 14 models (``auto``: the Menagerie when available,
else built-in); the Gen3 and xArm 7 exist only in the Menagerie and are left out under
``--model builtin``.

With ``--repeat R`` the timing pass is run R times and the lowest median is reported
(other processes on a shared machine only ever make calls slower).
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import dataclass

import numpy as np

from mj_manipulator.arms import (
    add_franka_ee_site,
    create_franka_arm,
    create_gen3_arm,
    create_iiwa14_arm,
    create_ur5e_arm,
    create_xarm7_arm,
)
from mj_manipulator.core.transforms import rotation_log
from mj_manipulator.world.environment import Environment
from mj_manipulator.world.menagerie import menagerie_file
from mj_manipulator.world.model_source import model_spec


@dataclass
class Case:
    """One benchmark line: how to build the arm and what it must reach."""

    label: str
    build: object  # model choice -> Arm
    target_us: float
    target_success: float
    pos_tol: float
    rot_tol: float
    poses: int


def _panda(model: str):
    spec = model_spec("franka_emika_panda", model)
    add_franka_ee_site(spec)
    return create_franka_arm(Environment(spec))


#: Arms that also have a built-in model (the others are Menagerie only).
BUILTIN_ARMS = ("ur5e", "franka", "iiwa14")


CASES = {
    "ur5e": Case(
        "UR5e EAIK",
        lambda model: create_ur5e_arm(Environment(model_spec("universal_robots_ur5e", model))),
        20.0, 1.0, 1e-9, 1e-9, 1000,
    ),
    "franka": Case("Franka EAIK", _panda, 200.0, 0.995, 1e-9, 1e-9, 1000),
    "iiwa14": Case(
        "iiwa14 EAIK",
        lambda model: create_iiwa14_arm(Environment(model_spec("kuka_iiwa_14", model))),
        200.0, 0.995, 1e-9, 1e-9, 1000,
    ),
    "xarm7-eaik": Case(
        "xArm7 EAIK",
        lambda _: create_xarm7_arm(Environment(menagerie_file("ufactory_xarm7", "scene.xml"))),
        200.0, 0.995, 1e-9, 1e-9, 1000,
    ),
    "gen3": Case(
        "Gen3 numerical",
        lambda _: create_gen3_arm(Environment(menagerie_file("kinova_gen3", "scene.xml"))),
        float("nan"), 0.99, 1e-5, 1e-4, 200,
    ),
    "xarm7": Case(
        "xArm7 numerical",
        lambda _: create_xarm7_arm(
            Environment(menagerie_file("ufactory_xarm7", "scene.xml")), with_ik="numerical"
        ),
        float("nan"), 0.99, 1e-5, 1e-4, 200,
    ),
}  # fmt: skip


#: Targets for solve_valid / one raw 6-DOF EAIK call (measured interleaved).
RAW_RATIO_TARGET = {"ur5e": 3.0, "franka": 15.0, "iiwa14": 15.0}


def _errors(arm, q, target):
    T = arm.forward_kinematics(q)
    dp = float(np.linalg.norm(T[:3, 3] - target[:3, 3]))
    dr = float(np.linalg.norm(rotation_log(T[:3, :3].T @ target[:3, :3])))
    return dp, dr


def _raw_eaik_call(solver, poses):
    """(robot, inputs): one raw 6-DOF EAIK ``calculate_IK`` call per pose, as the solver makes it.

    6-DOF arms: the world-frame robot on the pose itself. 7-DOF arms: the sub-robot of the
    locked-joint sweep on the target of the first lock value (end joint locked), or the
    first locked robot on the base-frame pose (middle joint locked).
    """
    if not hasattr(solver, "_sweep"):
        return None, None
    sweep = solver._sweep
    bases = [solver.frame.site_in_base(T).copy() for T in poses]
    if solver.dof == 6:
        solver.solve_valid(poses[0])  # builds the world-frame robot
        robot = solver._world[1]
        if robot is not None:
            return robot, [np.array(T) for T in poses]
        return sweep.robot, bases
    if hasattr(sweep, "robot"):  # end joint locked: one robot, targets moved per lock value
        lock_map = sweep._level(0)[1][0]
        last = sweep.k == sweep.dof - 1
        return sweep.robot, [T @ lock_map if last else lock_map @ T for T in bases]
    return sweep._level(0)[0], bases


def _time_interleaved(solver, poses, robot, inputs) -> tuple[np.ndarray, np.ndarray]:
    """Per pose: µs of solve_valid and of one raw EAIK call, back to back, order alternating."""
    ours, raw = np.empty(len(poses)), np.empty(len(poses))
    clock = time.perf_counter
    for i, (T, x) in enumerate(zip(poses, inputs, strict=True)):
        if i % 2 == 0:
            t0 = clock()
            solver.solve_valid(T)
            t1 = clock()
            robot.calculate_IK(x)
            t2 = clock()
            ours[i], raw[i] = t1 - t0, t2 - t1
        else:
            t0 = clock()
            robot.calculate_IK(x)
            t1 = clock()
            solver.solve_valid(T)
            t2 = clock()
            raw[i], ours[i] = t1 - t0, t2 - t1
    return ours * 1e6, raw * 1e6


def _time_calls(solver, poses, **kwargs) -> np.ndarray:
    out = np.empty(len(poses))
    clock = time.perf_counter
    for i, T in enumerate(poses):
        t0 = clock()
        solver.solve_valid(T, **kwargs)
        out[i] = clock() - t0
    return out * 1e6


def run_case(
    key: str, n_poses: int | None, seed: int, repeat: int, check: int, model: str = "auto"
) -> None:
    """Benchmark one arm (its model from the source ``model`` selects) and print its line."""
    case = CASES[key]
    t0 = time.perf_counter()
    arm = case.build(model)
    build_s = time.perf_counter() - t0
    arm.set_joint_positions(arm.config.home)
    n = n_poses or case.poses
    lo, hi = arm.get_joint_limits()
    configs = np.random.default_rng(seed).uniform(lo, hi, size=(n, arm.dof))
    poses = [arm.forward_kinematics(q) for q in configs]
    solver = arm.ik_solver
    solver.solve_valid(poses[0])  # warm-up (lazy refinement levels are built on demand)

    solved, max_dp, max_dr, counts = 0, 0.0, 0.0, []
    for T in poses:
        sols = solver.solve_valid(T)
        good = False
        for s in sols[:check]:
            dp, dr = _errors(arm, s, T)
            max_dp, max_dr = max(max_dp, dp), max(max_dr, dr)
            good |= dp <= case.pos_tol and dr <= case.rot_tol and arm.within_limits(s)
        solved += good
        counts.append(len(sols))
    share = solved / n

    runs = [_time_calls(solver, poses) for _ in range(repeat)]
    times = min(runs, key=np.median)
    nearest = min(
        (_time_calls(solver, poses, max_solutions=1) for _ in range(repeat)), key=np.median
    )
    med, p95 = float(np.median(times)), float(np.percentile(times, 95))
    raw, ratio_raw = "", float("nan")
    robot, inputs = _raw_eaik_call(solver, poses)
    if robot is not None:  # EAIK: ratio to one raw 6-DOF call, measured in the same loop
        pairs = [_time_interleaved(solver, poses, robot, inputs) for _ in range(repeat)]
        ours, single = min(pairs, key=lambda p: float(np.median(p[0])))
        ratio_raw = float(np.median(ours)) / float(np.median(single))
        raw = (
            f"\n    interleaved: solve_valid {float(np.median(ours)):6.1f} us, one raw 6-DOF "
            f"calculate_IK {float(np.median(single)):5.2f} us, ratio {ratio_raw:5.2f} "
            f"(per-pose median {float(np.median(ours / single)):5.2f}; target "
            f"{RAW_RATIO_TARGET.get(key, float('nan')):g})"
        )
    ratio = med / case.target_us if np.isfinite(case.target_us) else float("nan")
    unit = 1.0 if med < 5000 else 1000.0
    suffix = "us" if unit == 1.0 else "ms"
    verdict = []
    if np.isfinite(case.target_us):
        verdict.append("time OK" if med <= case.target_us else "time MISS")
    if key in RAW_RATIO_TARGET and np.isfinite(ratio_raw):
        ok = ratio_raw <= RAW_RATIO_TARGET[key]
        verdict.append("raw ratio OK" if ok else "raw ratio MISS")
    verdict.append("solved OK" if share >= case.target_success else "solved MISS")
    print(
        f"{case.label:17s} {med / unit:9.1f} {p95 / unit:9.1f} {suffix}  "
        f"nearest-only {float(np.median(nearest)) / unit:8.1f} {suffix}  "
        f"solved {100 * share:6.2f} %  max err {max_dp:.1e} m {max_dr:.1e} rad  "
        f"sols/pose {int(np.median(counts)):4d}  target {case.target_us:5.0f} us "
        f"ratio {ratio:5.2f}  build {build_s:.2f} s{raw}  [{', '.join(verdict)}]"
    )


def _reference_matmul_us(n: int = 2000) -> float:
    """Median time of one 4x4 numpy matmul: how fast this process runs right now.

    On the 2-core VM the same process runs at one of two speeds (a 4x4 matmul takes
    about 1.0 or 1.8 µs, steady within a process), which moves every number here by
    the same factor; quote the calibration with the medians.
    """
    T = np.eye(4)
    out = np.empty(n)
    clock = time.perf_counter
    for i in range(n):
        t0 = clock()
        T @ T
        out[i] = clock() - t0
    return 1e6 * float(np.median(out))


def main() -> None:
    """Parse arguments and run the selected cases."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arms", nargs="+", choices=list(CASES), default=None)
    parser.add_argument("--model", choices=["auto", "menagerie", "builtin"], default="auto")
    parser.add_argument("--poses", type=int, default=None, help="poses per arm")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeat", type=int, default=1, help="timing passes (best median)")
    parser.add_argument("--check", type=int, default=16, help="solutions FK-checked per pose")
    args = parser.parse_args()
    arms = args.arms or (list(BUILTIN_ARMS) if args.model == "builtin" else list(CASES))
    if args.model == "builtin" and set(arms) - set(BUILTIN_ARMS):
        parser.error(f"--model builtin: only {', '.join(BUILTIN_ARMS)} have built-in models")
    print(f"models: {args.model}")
    print(
        f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs; "
        f"calibration: 4x4 matmul {_reference_matmul_us():.2f} us"
    )
    if not os.environ.get("MENAGERIE_ROOT") and args.model != "builtin":
        print("note: MENAGERIE_ROOT is not set; models come from the mujoco-menagerie cache")
    print(
        "solve_valid per pose: median / p95; 'nearest-only' = solve_valid(max_solutions=1); "
        "errors are MuJoCo FK of the returned solutions vs the target"
    )
    for key in arms:
        run_case(key, args.poses, args.seed, args.repeat, args.check, args.model)
    print(f"calibration at the end: 4x4 matmul {_reference_matmul_us():.2f} us")


if __name__ == "__main__":
    main()

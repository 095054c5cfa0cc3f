"""Benchmark the Cartesian twist controller: speed per solver, exact limits, singularities,
move_to success.

    MENAGERIE_ROOT=/path/to/menagerie uv run python scripts/bench_cartesian.py [--quick]

Prints medians (µs) and rates; nothing here is asserted (tests assert correctness).
"""

from __future__ import annotations

import argparse
import itertools
import logging
import os
import time

import mujoco
import numpy as np

from mj_manipulator.control.cartesian import CartesianController, CartesianControllerConfig
from mj_manipulator.control.cartesian_qp import OsqpSettings, make_box_qp_solver
from mj_manipulator.core.config import ArmConfig, KinematicLimits
from mj_manipulator.core.transforms import pose_error
from mj_manipulator.model.arm import Arm
from mj_manipulator.world.environment import Environment
from mj_manipulator.world.menagerie import menagerie_model_dir

EARLIER_STEP_US = 128.0  # step time of the earlier system, for the ratio
WEIGHTS = np.array([1.0, 1.0, 1.0, 0.1, 0.1, 0.1])
DT = 0.008


# ----------------------------------------------------------------------------- arms
def panda_arm() -> Arm:
    """Menagerie Panda with a grasp site 10.34 cm below the hand flange, at home."""
    spec = mujoco.MjSpec.from_file(str(menagerie_model_dir("franka_emika_panda") / "scene.xml"))
    spec.body("hand").add_site(name="grasp_site", pos=[0.0, 0.0, 0.1034])
    arm = Arm(
        Environment(spec),
        ArmConfig(
            name="panda",
            joint_names=[f"joint{i}" for i in range(1, 8)],
            kinematic_limits=KinematicLimits(
                np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]),
                np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]),
            ),
            ee_site="grasp_site",
        ),
    )
    arm.set_joint_positions([0.0, 0.0, 0.0, -1.57079, 0.0, 1.57079, -0.7853])
    return arm


def iiwa14_arm() -> Arm:
    """Menagerie iiwa 14 at its home keyframe, EE at attachment_site."""
    env = Environment(menagerie_model_dir("kuka_iiwa_14") / "scene.xml")
    arm = Arm(
        env,
        ArmConfig(
            name="iiwa14",
            joint_names=[f"joint{i}" for i in range(1, 8)],
            kinematic_limits=KinematicLimits(
                np.array([1.48, 1.48, 1.75, 1.31, 2.27, 2.36, 2.36]), np.full(7, 5.0)
            ),
            ee_site="attachment_site",
        ),
    )
    arm.set_joint_positions([0.0, 0.785398, 0.0, -1.5708, 0.0, 0.0, 0.0])
    return arm


def ur5e_arm() -> Arm:
    """Menagerie UR5e at its home keyframe, EE at attachment_site."""
    env = Environment(menagerie_model_dir("universal_robots_ur5e") / "scene.xml")
    joints = ["shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3"]
    arm = Arm(
        env,
        ArmConfig(
            name="ur5e",
            joint_names=[f"{j}_joint" for j in joints],
            kinematic_limits=KinematicLimits(np.full(6, np.pi), np.full(6, 8.0)),
            ee_site="attachment_site",
        ),
    )
    arm.set_joint_positions([-1.5708, -1.5708, 1.5708, -1.5708, -1.5708, 0.0])
    return arm


# ----------------------------------------------------------------------------- helpers
def median_us(fn, reps: int, rounds: int = 5) -> float:
    """Median wall time of ``fn()`` in µs; the best of ``rounds`` medians (other jobs on a
    shared machine only ever add time)."""
    best = np.inf
    times = np.empty(max(1, reps // rounds))
    for _ in range(rounds):
        for i in range(times.size):
            t0 = time.perf_counter_ns()
            fn()
            times[i] = time.perf_counter_ns() - t0
        best = min(best, float(np.median(times)))
    return best / 1e3


def brute_force_box_qp(H, g, lower, upper):
    """Exact box-QP minimiser by enumerating the active sets."""
    n = len(g)
    best, best_x = np.inf, None
    for pattern in itertools.product((0, 1, 2), repeat=n):
        p = np.array(pattern)
        x = np.where(p == 1, lower, np.where(p == 2, upper, 0.0))
        free, fixed = np.flatnonzero(p == 0), np.flatnonzero(p != 0)
        if free.size:
            rhs = -(g[free] + H[np.ix_(free, fixed)] @ x[fixed])
            x[free] = np.linalg.solve(H[np.ix_(free, free)], rhs)
        if np.all(x >= lower - 1e-12) and np.all(x <= upper + 1e-12):
            value = 0.5 * x @ H @ x + g @ x
            if value < best:
                best, best_x = value, x
    return best_x


class _HoldCounter(logging.Handler):
    """Counts the controller's 'holding joints' debug messages (ulp fallback)."""

    def __init__(self) -> None:
        super().__init__(logging.DEBUG)
        self.count = 0

    def emit(self, record: logging.LogRecord) -> None:
        if "holding joints" in record.getMessage():
            self.count += 1


def random_states(arm: Arm, rng, count: int) -> np.ndarray:
    """States over the range, exactly at limits, and within 1e-12..1e-2 rad of them."""
    lower, upper = arm.get_joint_limits()
    q = rng.uniform(lower, upper, size=(count, arm.dof))
    kind = rng.integers(0, 3, size=count)
    for i in np.flatnonzero(kind > 0):
        pick = rng.random(arm.dof) < 0.5
        top = rng.random(arm.dof) < 0.5
        gap = 0.0 if kind[i] == 1 else 10.0 ** rng.uniform(-12, -2, arm.dof)
        q[i, pick] = np.where(top, upper - gap, lower + gap)[pick]
    return q


# ----------------------------------------------------------------------------- sections
def bench_step_speed(arms, reps: int) -> None:
    print("\n== step() median time, µs (8 ms period; earlier system: 128 µs) ==")
    print("free / saturated: the same step repeated (warm start hits); QP warm / cold: the")
    print("solver alone on the saturated problem, from the previous solution / from zero.")
    print(
        f"{'arm':8s} {'solver':6s} {'free':>8s} {'saturated':>10s} {'QP warm':>8s} "
        f"{'QP cold':>8s} {'128/free':>8s}"
    )
    for arm in arms:
        q0 = arm.get_joint_positions()
        free = np.array([0.02, -0.01, 0.03, 0.05, 0.0, -0.1])
        saturated = np.array([1.5, 0.4, -0.8, 0.0, 2.0, 0.0])
        for solver in ("boxqp", "osqp", "pgd"):
            ctrl = CartesianController(arm, CartesianControllerConfig(solver=solver))
            n = reps if solver != "pgd" else max(200, reps // 10)
            t_free = median_us(lambda c=ctrl, v=free, q=q0: c.step(v, DT, q=q), n)
            t_sat = median_us(lambda c=ctrl, v=saturated, q=q0: c.step(v, DT, q=q), n)
            ctrl._update_kinematics(q0)
            J = ctrl._J * WEIGHTS[:, None]
            H = J.T @ J + 1e-4 * np.eye(arm.dof)
            g = -(J.T @ (saturated * WEIGHTS))
            lo, hi = ctrl.velocity_bounds(DT, q=q0)
            t_qp = median_us(lambda c=ctrl, a=(H, g, lo, hi): c._solver.solve(*a), n)

            def cold(c=ctrl, a=(H, g, lo, hi)):
                c._solver.reset()
                c._solver.solve(*a)

            t_reset = median_us(ctrl._solver.reset, n)
            t_cold = median_us(cold, n) - t_reset
            ratio = EARLIER_STEP_US / t_free
            print(
                f"{arm.name:8s} {solver:6s} {t_free:8.1f} {t_sat:10.1f} {t_qp:8.1f} "
                f"{t_cold:8.1f} {ratio:7.1f}x"
            )
        polished = CartesianController(
            arm, CartesianControllerConfig(solver="osqp", osqp=OsqpSettings(polishing=True))
        )
        t_pol = median_us(lambda c=polished, v=saturated, q=q0: c.step(v, DT, q=q), reps)
        print(f"{arm.name:8s} osqp+polish (quiet stdout) saturated: {t_pol:.1f}")


def bench_solver_accuracy(arm: Arm, problems: int) -> None:
    print(f"\n== QP accuracy on {problems} saturated {arm.name} steps (vs brute-force optimum) ==")
    rng = np.random.default_rng(1)
    ctrl = CartesianController(arm)
    solvers = {name: make_box_qp_solver(name, arm.dof) for name in ("boxqp", "osqp", "pgd")}
    errors = {name: [] for name in solvers}
    for q in random_states(arm, rng, problems):
        ctrl._update_kinematics(q)
        J = ctrl._J * WEIGHTS[:, None]
        H = J.T @ J + 1e-4 * np.eye(arm.dof)
        g = -(J.T @ (rng.normal(size=6) * WEIGHTS * 2.0))
        lo, hi = ctrl.velocity_bounds(DT, q=q)
        exact = brute_force_box_qp(H, g, lo, hi)
        for name, solver in solvers.items():
            x, _ = solver.solve(H, g, lo, hi)
            errors[name].append(np.abs(np.clip(x, lo, hi) - exact).max())
    for name, err in errors.items():
        print(f"{name:6s} max |qd - qd*| median {np.median(err):.1e}  worst {np.max(err):.1e}")


def bench_limits(arms, count: int) -> None:
    print(f"\n== {count} random steps per arm: limit violations (must be 0) ==")
    counter = _HoldCounter()
    logging.getLogger("mj_manipulator.control.cartesian").addHandler(counter)
    logging.getLogger("mj_manipulator.control.cartesian").setLevel(logging.DEBUG)
    for arm in arms:
        for solver in ("boxqp", "osqp", "pgd"):
            if solver == "pgd" and arm.name != "panda":
                continue
            rng = np.random.default_rng(7)
            ctrl = CartesianController(arm, CartesianControllerConfig(solver=solver))
            lower, upper = arm.get_joint_limits()
            vmax = arm.config.kinematic_limits.velocity
            counter.count = 0
            vel_viol = pos_viol = at_limit = 0
            inputs = []
            for q in random_states(arm, rng, count):
                d = rng.normal(size=6)
                twist = d / np.linalg.norm(d) * 10.0 ** rng.uniform(-4, 1)
                dt = float(10.0 ** rng.uniform(-4, -1))
                inputs.append((twist, dt, "hand" if rng.random() < 0.5 else "world", q))
            for twist, dt, frame, q in inputs:
                r = ctrl.step(twist, dt, frame=frame, q=q)
                vel_viol += int(np.any(np.abs(r.qd) > vmax))
                pos_viol += int(np.any(r.q_next > upper) or np.any(r.q_next < lower))
                at_limit += int(np.any(r.q_next == upper) or np.any(r.q_next == lower))
            # Timing: each step's best of three passes over the same sequence.
            subset = inputs if solver != "pgd" else inputs[: count // 10]
            times = np.full(len(subset), np.inf)
            for _ in range(3):
                for i, (twist, dt, frame, q) in enumerate(subset):
                    t0 = time.perf_counter_ns()
                    ctrl.step(twist, dt, frame=frame, q=q)
                    times[i] = min(times[i], time.perf_counter_ns() - t0)
            print(
                f"{arm.name:8s} {solver:6s} velocity violations {vel_viol}, position violations "
                f"{pos_viol}, steps ending exactly on a limit {at_limit}, ulp fallbacks "
                f"{counter.count}; step median {np.median(times) / 1e3:.1f} µs, "
                f"p99 {np.percentile(times, 99) / 1e3:.1f} µs"
            )
    logging.getLogger("mj_manipulator.control.cartesian").removeHandler(counter)
    logging.getLogger("mj_manipulator.control.cartesian").setLevel(logging.WARNING)


def bench_singularity(ur5e: Arm) -> None:
    print("\n== UR5e elbow singularity: twist 5 cm/s along the least-reachable direction ==")
    print(f"{'elbow':>6s} {'s_min':>9s} {'achieved':>9s} {'max|qd| QP':>11s} {'max|qd| pinv':>13s}")
    ctrl = CartesianController(ur5e)
    for elbow in (0.5, 0.1, 0.02, 0.005, 0.0):
        q = np.array([-1.5708, -1.0, elbow, -1.5708, -1.5708, 0.0])
        J = ctrl.jacobian(q)
        U, S, _ = np.linalg.svd(J * WEIGHTS[:, None])
        direction = U[:, -1] / WEIGHTS
        twist = 0.05 * direction / np.linalg.norm(direction[:3])
        r = ctrl.step(twist, DT, q=q)
        pinv = np.abs(np.linalg.pinv(J) @ twist).max()
        print(
            f"{elbow:6.3f} {S[-1]:9.2e} {r.achieved_fraction:9.3f} "
            f"{np.abs(r.qd).max():11.3f} {pinv:13.3f}"
        )


def _twist_quality(J, qd, twist):
    """(direction error in degrees, relative weighted twist error, achieved fraction)."""
    a, w = (J @ qd) * WEIGHTS, twist * WEIGHTS
    cos = a @ w / (np.linalg.norm(a) * np.linalg.norm(w) + 1e-300)
    return (
        float(np.degrees(np.arccos(np.clip(cos, -1, 1)))),
        float(np.linalg.norm(a - w) / np.linalg.norm(w)),
        float(a @ w / (w @ w)),
    )


def bench_direction(arm: Arm, count: int) -> None:
    print(f"\n== saturated twists on {arm.name}: QP vs pseudoinverse post-processing ==")
    rng = np.random.default_rng(3)
    ctrl = CartesianController(arm)
    q = arm.get_joint_positions()
    J = ctrl.jacobian(q)
    pinv = np.linalg.pinv(J)
    vmax = arm.config.kinematic_limits.velocity
    rows = {"QP": [], "pinv + per-joint clamp": [], "pinv + uniform scaling": []}
    for _ in range(count):
        twist = rng.normal(size=6) * np.array([1.0, 1.0, 1.0, 3.0, 3.0, 3.0])
        raw = pinv @ twist
        candidates = {
            "QP": ctrl.step(twist, DT, q=q).qd,
            "pinv + per-joint clamp": np.clip(raw, -vmax, vmax),
            "pinv + uniform scaling": raw * min(1.0, float(np.min(vmax / np.abs(raw)))),
        }
        for name, qd in candidates.items():
            rows[name].append(_twist_quality(J, qd, twist))
    for name, values in rows.items():
        d, e, f = np.median(np.array(values), axis=0)
        print(f"{name:24s} direction error {d:5.1f}°, twist error {e:.3f}, achieved {f:.3f}")

    print(f"\n== a {arm.name} joint at its limit, twist pushing it out: QP vs halting ==")
    lower, upper = arm.get_joint_limits()
    rows = {"QP": [], "pinv, halt the joint": [], "pinv, halt all joints": []}
    for _ in range(count):
        q = rng.uniform(lower + 0.3, upper - 0.3)
        k = int(rng.integers(arm.dof))
        q[k] = upper[k] if rng.random() < 0.5 else lower[k]
        J = ctrl.jacobian(q)
        twist = rng.normal(size=6) * np.array([0.05, 0.05, 0.05, 0.2, 0.2, 0.2])
        raw = np.linalg.pinv(J) @ twist
        crossing = (q + raw * DT > upper) | (q + raw * DT < lower)
        if not crossing.any():
            continue  # only compare steps where the limit actually matters
        halted = np.where(crossing, 0.0, raw)
        candidates = {
            "QP": ctrl.step(twist, DT, q=q).qd,
            "pinv, halt the joint": halted,
            "pinv, halt all joints": np.zeros_like(raw),
        }
        for name, qd in candidates.items():
            rows[name].append(_twist_quality(J, qd, twist))
    print(f"({len(rows['QP'])} of {count} samples push the joint through its limit)")
    for name, values in rows.items():
        d, e, f = np.median(np.array(values), axis=0)
        print(f"{name:24s} direction error {d:5.1f}°, twist error {e:.3f}, achieved {f:.3f}")


def bench_damping(arm: Arm, count: int) -> None:
    print(f"\n== achieved_fraction of a small twist at random {arm.name} states ==")
    rng = np.random.default_rng(9)
    lower, upper = arm.get_joint_limits()
    states = rng.uniform(lower + 0.2, upper - 0.2, size=(count, arm.dof))
    twists = rng.normal(size=(count, 6)) * 0.01
    for damping in (1e-3, 1e-4, 1e-5):
        ctrl = CartesianController(arm, CartesianControllerConfig(damping=damping))
        f = np.array(
            [ctrl.step(t, DT, q=q).achieved_fraction for q, t in zip(states, twists, strict=True)]
        )
        print(
            f"λ={damping:.0e}: median {np.median(f):.4f}, 10th pct {np.percentile(f, 10):.4f}, "
            f"fraction of steps >= 0.99: {np.mean(f >= 0.99):.2f}"
        )


def bench_move(arm: Arm) -> None:
    print(f"\n== move() 5 cm along -z on {arm.name} (kinematic) ==")
    home = arm.get_joint_positions()
    ctrl = CartesianController(arm)
    start = arm.get_ee_pose()
    t0 = time.perf_counter()
    r = ctrl.move(np.array([0, 0, -0.05, 0, 0, 0]), DT, max_distance=0.05)
    wall = time.perf_counter() - t0
    end = arm.get_ee_pose()
    delta = end[:3, 3] - start[:3, 3]
    print(
        f"{r.termination.value}: {r.steps} steps, moved {delta[2] * 1e3:.3f} mm in z, sideways "
        f"{np.linalg.norm(delta[:2]) * 1e6:.1f} µm, rotation drift "
        f"{np.degrees(pose_error(start, end)[1]):.4f}°, {wall / r.steps * 1e6:.0f} µs/step"
    )
    arm.set_joint_positions(home)


def bench_move_to(arm: Arm, spreads, count: int) -> None:
    print(
        f"\n== move_to() on {arm.name}: targets FK(home + U(-s, s)) or FK(U(range)); "
        "success = within 5 mm / 0.05 rad (asked for 1 mm / 0.01 rad) =="
    )
    ctrl = CartesianController(arm)
    home = arm.get_joint_positions()
    lower, upper = arm.get_joint_limits()
    for spread in spreads:
        rng = np.random.default_rng(0)  # same draws for every spread: comparable rows
        ok, steps, worst, kinds, wall = 0, [], np.zeros(2), {}, 0.0
        for _ in range(count):
            if spread is None:  # anywhere in the joint range
                q_target = rng.uniform(lower + 0.05, upper - 0.05)
            else:
                offset = rng.uniform(-spread, spread, arm.dof)
                q_target = np.clip(home + offset, lower + 0.05, upper - 0.05)
            target = arm.forward_kinematics(q_target)
            arm.set_joint_positions(home)
            t0 = time.perf_counter()
            r = ctrl.move_to(target, DT, speed=0.1, angular_speed=1.0, timeout=20.0)
            wall += time.perf_counter() - t0
            dp, dr = pose_error(arm.get_ee_pose(), target)
            ok += int(r.success and dp <= 5e-3 and dr <= 0.05)
            kinds[r.termination.value] = kinds.get(r.termination.value, 0) + 1
            steps.append(r.steps)
            if r.success:
                worst = np.maximum(worst, [dp, dr])
        label = "full range" if spread is None else f"s={spread:.1f} rad"
        print(
            f"{label}: success {ok}/{count} ({ok / count:.0%}), median steps "
            f"{np.median(steps):.0f}, worst converged error {worst[0] * 1e3:.2f} mm / "
            f"{worst[1]:.4f} rad, {wall / max(1, sum(steps)) * 1e6:.0f} µs/step, {kinds}"
        )
    arm.set_joint_positions(home)


def main() -> None:
    """Run every section and print the numbers."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    args = parser.parse_args()
    reps = 1000 if args.quick else 5000
    print(f"load average at start: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    panda, iiwa, ur5e = panda_arm(), iiwa14_arm(), ur5e_arm()
    bench_step_speed([panda, iiwa, ur5e], reps)
    bench_solver_accuracy(panda, 20 if args.quick else 60)
    bench_limits([panda, iiwa, ur5e], 2000 if args.quick else 10_000)
    bench_singularity(ur5e)
    bench_direction(panda, 300)
    bench_direction(ur5e, 300)
    bench_damping(panda, 300 if args.quick else 2000)
    bench_move(panda)
    n = 10 if args.quick else 50
    bench_move_to(panda, (0.3, 0.6, 1.0, None), n)
    bench_move_to(iiwa, (0.3, 0.6, None), n)
    bench_move_to(ur5e, (0.3, 0.6, None), n)


if __name__ == "__main__":
    main()

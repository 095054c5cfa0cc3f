"""Reliability numbers: adversarial calls, E-stop latency, and a console soak with random E-stops.

    MENAGERIE_ROOT=/path/to/menagerie uv run python scripts/bench_reliability.py [--quick]
        [--only calls|estop|soak] [--soak-runs 20]

Prints three sections:

* **adversarial calls**: every public entry point of Arm, CollisionChecker,
  CartesianController, SimContext, Trajectory/retime, TeleopController, GraspManager and
  RobotBase called with each of ~20 bad values (NaN, inf, huge, negative, misshapen, wrongly
  typed, complex, ragged). Each call is classified: a TypeError/ValueError naming the
  argument, a clean failure result, a normal return (the value happened to be valid), or a
  problem (any other exception, an error naming no argument, a hang, NaN in MjData, a joint
  past its limit). Target: no problems.
* **E-stop latency**: a trajectory at the Franka's full speed in physics (SimContext) and on
  the LoopbackDriver (HardwareContext), background loop paced to wall time; ``estop()`` is
  called mid-motion from another thread. Reported: time (simulated and wall) and joint /
  end-effector travel from the call until every joint is below 1e-3 rad/s for good.
* **console soak**: consecutive ``sort_all()`` runs of the recycling scenario, each in a
  worker thread like a console command, with the background loop running and a second
  thread engaging and clearing the E-stop at random; a run that does not return within its
  time budget is a hang.
"""

from __future__ import annotations

import argparse
import logging
import math
import threading
import time
from typing import Any

import numpy as np

from mj_manipulator.core.results import ExecutionResult

STOPPED_SPEED = 1e-3  # rad/s


# ---------------------------------------------------------------------------- adversarial calls
def _bad_values() -> list[tuple[str, Any]]:
    ragged = [[0.0], [0.0, 0.0]]
    return [
        ("nan", math.nan),
        ("inf", math.inf),
        ("-inf", -math.inf),
        ("-1", -1.0),
        ("0", 0.0),
        ("1e308", 1e308),
        ("denormal", 5e-324),
        ("True", True),
        ("'1'", "1"),
        ("None", None),
        ("complex", 1 + 2j),
        ("[]", []),
        ("{}", {}),
        ("object", object()),
        ("ragged", ragged),
        ("zeros(3)", np.zeros(3)),
        ("nan(7)", np.full(7, np.nan)),
        ("inf(7)", np.full(7, np.inf)),
        ("complex(7)", np.zeros(7) + 1j),
        ("zeros(7,1)", np.zeros((7, 1))),
        ("1e308(7)", np.full(7, 1e308)),
        ("nan(4,4)", np.full((4, 4), np.nan)),
    ]


def _entry_points(rig: dict[str, Any]) -> list[tuple[str, Any, tuple[str, ...]]]:
    """(label, call(v), argument names an error must mention)."""
    from mj_manipulator.core.config import KinematicLimits
    from mj_manipulator.execution.driver_link import HardwareFaultConfig
    from mj_manipulator.execution.sim_config import SimContextConfig
    from mj_manipulator.trajectory.trajectory import Trajectory, retime_path

    arm, ctx, checker = rig["arm"], rig["ctx"], rig["checker"]
    cart, teleop, gm, robot = rig["cartesian"], rig["teleop"], rig["gm"], rig["robot"]
    home, T = rig["home"], arm.get_ee_pose()
    twist, dt = np.array([0.0, 0.0, -0.02, 0, 0, 0]), ctx.control_dt
    ts = np.arange(3) * dt
    path = np.array([home, home + 0.01])
    limits = KinematicLimits(np.full(7, 1.0), np.full(7, 4.0))
    traj = Trajectory(ts, np.array([home] * 3), np.zeros((3, 7)), np.zeros((3, 7)), entity="franka")
    sent: list[np.ndarray] = []

    def record(q, qd):
        sent.append(np.asarray(q))

    class Duck:
        def __init__(self, positions):
            self.positions, self.timestamps, self.entity = positions, ts, "franka"

    return [
        ("Arm.forward_kinematics", lambda v: arm.forward_kinematics(v), ("q",)),
        ("Arm.get_jacobian", lambda v: arm.get_jacobian(v), ("q",)),
        ("Arm.set_joint_positions", lambda v: arm.set_joint_positions(v), ("q",)),
        ("Arm.within_limits", lambda v: arm.within_limits(v), ("q",)),
        ("Arm.clip_to_limits", lambda v: arm.clip_to_limits(v), ("q",)),
        ("Arm.inverse_kinematics(pose)", lambda v: arm.inverse_kinematics(v), ("pose",)),
        ("Arm.inverse_kinematics(q_init)", lambda v: arm.inverse_kinematics(T, v), ("q_init",)),
        ("Arm.plan_to_configuration(q)", lambda v: arm.plan_to_configuration(v), ("q",)),
        ("Arm.plan(timeout)", lambda v: arm.plan_to_configuration(home, timeout=v), ("timeout",)),
        ("Arm.plan(seed)", lambda v: arm.plan_to_configuration(home, seed=v), ("seed",)),
        ("Arm.plan_to_pose", lambda v: arm.plan_to_pose(v), ("pose",)),
        ("Arm.retime", lambda v: arm.retime(v), ("path",)),
        ("Arm.retime(control_dt)", lambda v: arm.retime(path, control_dt=v), ("control_dt",)),
        ("Checker.is_valid", lambda v: checker.is_valid(v), ("q",)),
        ("Checker.is_valid_batch", lambda v: checker.is_valid_batch(v), ("qs",)),
        ("Checker.clearance(q)", lambda v: checker.clearance(v), ("q",)),
        (
            "Checker.clearance(max_distance)",
            lambda v: checker.clearance(home, v),
            ("max_distance",),
        ),
        ("Checker.get_contacts", lambda v: checker.get_contacts(v), ("q",)),
        ("Cartesian.step(twist)", lambda v: cart.step(v, dt), ("twist",)),
        ("Cartesian.step(dt)", lambda v: cart.step(twist, v), ("dt",)),
        ("Cartesian.step(q)", lambda v: cart.step(twist, dt, q=v), ("q",)),
        (
            "Cartesian.move(twist)",
            lambda v: cart.move(v, dt, max_distance=0.01, executor=record),
            ("twist",),
        ),
        (
            "Cartesian.move(dt)",
            lambda v: cart.move(twist, v, max_distance=0.01, executor=record),
            ("dt",),
        ),
        (
            "Cartesian.move(max_distance)",
            lambda v: cart.move(twist, dt, max_distance=v, executor=record),
            ("max_distance",),
        ),
        (
            "Cartesian.move(max_duration)",
            lambda v: cart.move(twist, dt, max_duration=v, executor=record),
            ("max_duration",),
        ),
        (
            "Cartesian.move_to(pose)",
            lambda v: cart.move_to(v, dt, executor=record),
            ("target_pose",),
        ),
        (
            "Cartesian.move_to(timeout)",
            lambda v: cart.move_to(T, dt, timeout=v, executor=record),
            ("timeout",),
        ),
        ("SimContext.set_target(q)", lambda v: ctx.set_target("franka", v), ("q",)),
        ("SimContext.set_target(qd)", lambda v: ctx.set_target("franka", home, v), ("qd",)),
        ("SimContext.set_target(name)", lambda v: ctx.set_target(v, home), ("name", "unknown")),
        ("SimContext.step(targets)", lambda v: ctx.step(v), ("targets",)),
        ("SimContext.step({arm: q})", lambda v: ctx.step({"franka": v}), ("targets",)),
        (
            "SimContext.step_cartesian(q)",
            lambda v: ctx.step_cartesian("franka", v, np.zeros(7)),
            ("q",),
        ),
        ("SimContext.step_cartesian(qd)", lambda v: ctx.step_cartesian("franka", home, v), ("qd",)),
        ("SimContext.advance", lambda v: ctx.advance(v), ("seconds",)),
        ("SimContext.execute(item)", lambda v: ctx.execute(v), ("item",)),
        ("SimContext.execute(positions)", lambda v: ctx.execute(Duck(v)), ("item",)),
        ("SimContext.execute(timeout)", lambda v: ctx.execute(traj, timeout=v), ("timeout",)),
        ("SimContext.arm", lambda v: ctx.arm(v), ("arm",)),
        ("SimContext.reset_to_keyframe", lambda v: ctx.reset_to_keyframe(v), ("name", "keyframe")),
        ("SimContextConfig(control_dt)", lambda v: SimContextConfig(control_dt=v), ("control_dt",)),
        ("HardwareFaultConfig", lambda v: HardwareFaultConfig(cycle_timeout=v), ("cycle_timeout",)),
        (
            "Trajectory(timestamps)",
            lambda v: Trajectory(v, traj.positions, traj.velocities, traj.accelerations),
            ("timestamps",),
        ),
        ("Trajectory(positions)", lambda v: Trajectory(ts, v, v, v), ("positions",)),
        ("Trajectory.sample", lambda v: traj.sample(v), ("t",)),
        ("retime_path(path)", lambda v: retime_path(v, limits), ("path",)),
        (
            "retime_path(control_dt)",
            lambda v: retime_path(path, limits, control_dt=v),
            ("control_dt",),
        ),
        (
            "retime_path(max_deviation)",
            lambda v: retime_path(path, limits, max_deviation=v),
            ("max_deviation",),
        ),
        ("Teleop.set_target_twist", lambda v: teleop.set_target_twist(v), ("twist",)),
        (
            "Teleop.set_target_twist(frame)",
            lambda v: teleop.set_target_twist(twist, frame=v),
            ("frame",),
        ),
        ("Teleop.set_target_pose", lambda v: teleop.set_target_pose(v), ("pose",)),
        ("Teleop.set_gripper", lambda v: teleop.set_gripper(v), ("closed",)),
        ("GraspManager.mark_grasped(obj)", lambda v: gm.mark_grasped(v, "franka"), ("obj",)),
        ("GraspManager.mark_grasped(arm)", lambda v: gm.mark_grasped("can_0", v), ("arm",)),
        ("GraspManager.attach_object", lambda v: gm.attach_object("can_0", v), ("body",)),
        ("GraspManager.mark_released", lambda v: gm.mark_released(v), ("obj",)),
        (
            "Robot.pickup(target)",
            lambda v: robot.pickup(v) if v is not None else False,
            ("target",),
        ),
        ("Robot.place(arm)", lambda v: robot.place(arm=v), ("arm",)),
        ("Robot.go_home(arm)", lambda v: robot.go_home(arm=v), ("arm",)),
        ("Robot.holding", lambda v: robot.holding(v), ("arm",)),
        ("Robot.find_objects", lambda v: robot.find_objects(v), ("target",)),
        ("Robot.on_surface", lambda v: robot.on_surface(v), ("object",)),
        ("ctx.arm().grasp", lambda v: ctx.arm("franka").grasp(v), ("object_name",)),
        ("ctx.arm().release", lambda v: ctx.arm("franka").release(v), ("object_name",)),
    ]


def _classify(call, value, names, rig) -> str:
    box: dict[str, Any] = {}

    def run():
        try:
            box["value"] = call(value)
        except (TypeError, ValueError) as exc:
            box["error"] = exc
        except BaseException as exc:
            box["crash"] = exc

    worker = threading.Thread(target=run, daemon=True)
    worker.start()
    worker.join(60.0)
    if worker.is_alive():
        return "hang"
    data, arm = rig["env"].data, rig["arm"]
    lower, upper = arm.get_joint_limits()
    q = arm.get_joint_positions()
    if not all(np.isfinite(getattr(data, f)).all() for f in ("qpos", "qvel", "ctrl")):
        return "NaN in MjData"
    if np.any(q < lower - 5e-3) or np.any(q > upper + 5e-3):
        return "joint past its limit"
    if "crash" in box:
        return f"crash {type(box['crash']).__name__}: {box['crash']}"
    if "error" in box:
        message = str(box["error"])
        return "error" if any(n in message for n in names) else f"unnamed error: {message}"
    result = box.get("value")
    if (isinstance(result, ExecutionResult) and not result.success) or result is False:
        return "failure"
    return "returned"


def bench_calls() -> None:
    from mj_manipulator.collision.checker import CollisionChecker
    from mj_manipulator.control.cartesian import CartesianController
    from mj_manipulator.control.teleop import TeleopController
    from mj_manipulator.demos.franka_setup import build_franka_robot
    from mj_manipulator.execution.sim_context import SimContext

    robot = build_franka_robot({"objects": {"can": 1}}, seed=0)
    arm, env = robot.arms["franka"], robot.env
    with SimContext(
        env.model, env.data, robot.arms, physics=True, grasp_manager=robot.grasp_manager
    ) as ctx:
        robot.bind(ctx)
        teleop = TeleopController(arm, ctx)
        teleop.activate()
        rig = {
            "robot": robot,
            "arm": arm,
            "env": env,
            "ctx": ctx,
            "home": arm.get_joint_positions(),
            "checker": CollisionChecker.for_arm(arm, robot.grasp_manager),
            "cartesian": CartesianController(arm),
            "teleop": teleop,
            "gm": robot.grasp_manager,
        }
        counts: dict[str, int] = {}
        problems: list[str] = []
        total = 0
        start = time.perf_counter()
        for label, call, names in _entry_points(rig):
            for value_name, value in _bad_values():
                outcome = _classify(call, value, names, rig)
                total += 1
                key = outcome.split(":")[0] if outcome.startswith(("crash", "unnamed")) else outcome
                counts[key] = counts.get(key, 0) + 1
                if key not in ("error", "failure", "returned"):
                    problems.append(f"{label}({value_name}): {outcome}")
                if ctx.is_estopped:
                    ctx.clear_estop()
                arm.set_joint_positions(rig["home"])
                ctx.hold()
                for obj in list(robot.grasp_manager.grasped_objects):
                    robot.grasp_manager.mark_released(obj)
        robot.ctx = None
    clean = counts.get("error", 0) + counts.get("failure", 0) + counts.get("returned", 0)
    print(f"\n== adversarial calls ({time.perf_counter() - start:.0f} s)")
    print(f"calls tried: {total}; clear error or clean result: {clean} ({clean / total:.1%})")
    for key in sorted(counts):
        print(f"  {key:<24} {counts[key]}")
    for line in problems[:40]:
        print("  PROBLEM", line)


# ---------------------------------------------------------------------------- E-stop latency
def _full_speed_trajectory(robot, arm):
    home = arm.get_joint_positions()
    goal = home + np.array([1.2, 0.4, -0.8, 0.6, 1.0, -0.5, 1.5])
    plan = arm.plan_to_configuration(goal, seed=0)
    assert plan.success, plan.message
    return arm.retime(plan, control_dt=0.008)


def _one_stop(ctx, arm, traj, fraction: float) -> dict[str, float]:
    samples: list[tuple[float, float, np.ndarray, np.ndarray, np.ndarray]] = []
    ctx.add_tick_hook(
        lambda c: samples.append(
            (
                c.time,
                time.perf_counter(),
                arm.get_joint_positions(),
                arm.get_joint_velocities(),
                arm.get_ee_pose()[:3, 3],
            )
        )
    )
    ctx.start_background(realtime=True)
    results: list[ExecutionResult] = []
    worker = threading.Thread(target=lambda: results.append(ctx.execute(traj)), daemon=True)
    t_start = ctx.time
    worker.start()
    while ctx.time < t_start + fraction * traj.duration:
        time.sleep(0.001)
    wall0, sim0 = time.perf_counter(), ctx.time
    ctx.estop("bench")
    time.sleep(3.0)
    worker.join(10.0)
    ctx.stop_background()
    before = [s for s in samples if s[1] <= wall0]
    after = [s for s in samples if s[1] > wall0]
    ref = before[-1]
    moving = [k for k, s in enumerate(after) if np.abs(s[3]).max() >= STOPPED_SPEED]
    end = moving[-1] + 1 if moving else 0
    stop = after[min(end, len(after) - 1)]
    stopping = after[: end + 1]
    return {
        "speed_at_estop": float(np.abs(ref[3]).max()),
        "sim_latency": stop[0] - sim0,
        "wall_latency": stop[1] - wall0,
        "joint_travel": max(float(np.abs(x[2] - ref[2]).max()) for x in stopping),
        "ee_travel": max(float(np.linalg.norm(x[4] - ref[4])) for x in stopping),
        "rest_offset": float(np.abs(stop[2] - ref[2]).max()),
        "status": results[0].status.value if results else "none",
    }


def bench_estop(quick: bool) -> None:
    from mj_manipulator.demos.franka_setup import build_franka_robot
    from mj_manipulator.execution.hardware import HardwareContext, LoopbackDriver
    from mj_manipulator.execution.sim_context import SimContext

    fractions = [0.5] if quick else [0.3, 0.4, 0.5, 0.6, 0.7]
    print("\n== E-stop latency (estop() mid-motion until every joint < 1e-3 rad/s for good)")
    for mode in ("physics", "loopback"):
        rows = []
        for fraction in fractions:
            robot = build_franka_robot({"objects": {}}, seed=0)
            arm, env = robot.arms["franka"], robot.env
            traj = _full_speed_trajectory(robot, arm)
            if mode == "physics":
                ctx = SimContext(env.model, env.data, robot.arms, physics=True)
            else:
                driver = LoopbackDriver(env.model, robot.arms, world_data=env.data)
                ctx = HardwareContext(env.model, env.data, robot.arms, driver)
            with ctx:
                rows.append(_one_stop(ctx, arm, traj, fraction))
        print(f"{mode}: {len(rows)} stops, trajectory {traj.duration:.2f} s at the arm's limits")
        for r in rows:
            print(
                f"  speed {r['speed_at_estop']:.2f} rad/s -> stopped after "
                f"{r['sim_latency'] * 1e3:.0f} ms sim / {r['wall_latency'] * 1e3:.0f} ms wall, "
                f"peak joint travel {r['joint_travel']:.4f} rad, peak EE travel "
                f"{r['ee_travel'] * 1e3:.1f} mm, at rest {r['rest_offset']:.1e} rad from the "
                f"E-stop pose ({r['status']})"
            )
        for key, unit, scale in (
            ("sim_latency", "ms", 1e3),
            ("ee_travel", "mm", 1e3),
            ("joint_travel", "rad", 1),
        ):
            vals = np.array([r[key] for r in rows]) * scale
            print(f"  {key}: median {np.median(vals):.4g} {unit}, max {vals.max():.4g} {unit}")


# ---------------------------------------------------------------------------- console soak
def bench_soak(runs: int, seed: int) -> None:
    from mj_manipulator.apps.robots import build_robot
    from mj_manipulator.scenarios import load_scenario

    rng = np.random.default_rng(seed)
    scenario = load_scenario("recycling")
    robot = build_robot("franka", scenario, seed=seed)
    sort_all = scenario.bind(robot)["sort_all"]
    hangs, estops, sorted_total, durations = 0, 0, 0, []
    print(f"\n== console soak: {runs} x sort_all() with the background loop and random E-stops")
    with robot.session(physics=False, realtime=False) as ctx:
        ctx.start_background(realtime=True)
        for k in range(runs):
            stop_chaos = threading.Event()

            def chaos(stop: threading.Event = stop_chaos) -> None:
                nonlocal estops
                while not stop.wait(rng.uniform(0.5, 3.0)):
                    ctx.estop("soak")
                    estops += 1
                    time.sleep(rng.uniform(0.05, 0.4))
                    ctx.clear_estop()

            box: dict[str, Any] = {}
            worker = threading.Thread(target=lambda out=box: out.update(r=sort_all()), daemon=True)
            chaos_thread = threading.Thread(target=chaos, daemon=True)
            t0 = time.perf_counter()
            worker.start()
            chaos_thread.start()
            worker.join(600.0)
            stop_chaos.set()
            chaos_thread.join(5.0)
            durations.append(time.perf_counter() - t0)
            if worker.is_alive():
                hangs += 1
                print(f"  run {k}: HANG")
                break
            summary = box.get("r") or {}
            sorted_total += len(summary.get("sorted", []))
            print(f"  run {k}: sorted {len(summary.get('sorted', []))}, {durations[-1]:.1f} s")
            if ctx.is_estopped:
                ctx.clear_estop()
            for name in robot.arms:
                ctx.arm(name).release()
            with ctx.paused():
                robot.reset(scenario, seed=seed + k + 1)
        ctx.stop_background()
    print(
        f"runs {len(durations)}, hangs {hangs}, E-stops {estops}, objects sorted {sorted_total}, "
        f"median run {np.median(durations):.1f} s"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="one E-stop per mode, 3 soak runs")
    parser.add_argument("--only", choices=["calls", "estop", "soak"])
    parser.add_argument("--soak-runs", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    logging.basicConfig(level=logging.ERROR)
    if args.only in (None, "calls"):
        bench_calls()
    if args.only in (None, "estop"):
        bench_estop(args.quick)
    if args.only in (None, "soak"):
        bench_soak(3 if args.quick else args.soak_runs, args.seed)


if __name__ == "__main__":
    main()

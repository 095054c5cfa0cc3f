"""Execution benchmark: carrying a grasped can at full speed, and the cost of one control tick.

(a) Carry test. For each bundled gripper (Franka hand on the Franka, Robotiq 2F-85 on the
iiwa 14) and each seed: one can is scattered on the worktop (layout from the seed), picked
up with ``primitives.pickup``, then carried out to a configuration whose end effector is at
least ``--carry-distance`` away (straight line) and back, both moves planned and retimed at
the arm's full kinematic limits. Afterwards the can must still touch both fingers and its
pose in the hand frame must have moved less than 5 mm (and the largest displacement seen
during the carry is reported too). Pickup failures are counted apart from slips.

(b) Tick cost. ``ctx.tick_cost_percentiles()`` (wall time of ``SimContext.tick``) while a
trajectory runs, for both robots in physics and kinematic mode, repeated ``--rounds`` times
on fresh contexts (the machine may be shared: the table shows every round and the median).

    uv run python scripts/bench_execution.py                 # both parts, 20 seeds
    uv run python scripts/bench_execution.py --part carry --seeds 5
    uv run python scripts/bench_execution.py --part ticks --rounds 3

``--model`` picks the robot models (``auto``: the MuJoCo Menagerie when ``MENAGERIE_ROOT`` or
the mujoco-menagerie cache has them, else built-in; ``menagerie``; ``builtin``). Progress bars
go to stderr when it is a terminal.

Diagnosis flags (not the shipped setup): ``--palm-clearance M`` overrides the grasp templates'
palm clearance, ``--timestep S`` the physics timestep; docs/execution.md explains why.
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import sys
import time
from dataclasses import dataclass, field

import numpy as np
from tqdm import tqdm

from mj_manipulator.apps.robots import build_robot as build_named_robot
from mj_manipulator.core.transforms import pose_inverse, rotation_log
from mj_manipulator.skills import primitives

#: Progress bars go to stderr and switch themselves off when it is not a terminal.
PROGRESS = {"file": sys.stderr, "disable": None, "leave": False}
#: The bundled robots (``mj_manipulator.apps.robots``) and the gripper each one carries.
GRIPPERS = {"franka": "Franka hand", "iiwa14": "Robotiq 2F-85", "ur5e": "Robotiq 2F-85"}
CAN_SCENE = {"objects": {"can": 1}, "fixtures": {}}
#: Largest allowed change of the can's position in the hand frame (m).
SLIP_LIMIT = 0.005
#: Required end-effector path length of one carry (out and back), m.
MIN_PATH_LENGTH = 0.5


def build_robot(name: str, seed: int, timestep: float | None = None, model: str = "auto"):
    """Build a bundled robot with one can on the worktop (optionally another physics timestep)."""
    robot = build_named_robot(name, CAN_SCENE, seed=seed, model=model)
    if timestep is not None:
        robot.env.model.opt.timestep = timestep
    return robot


class TickMeter:
    """Wraps ``ctx.tick`` to record each tick's thread CPU time next to the context's own wall time.

    The CPU time is immune to the process being preempted on a busy machine, which shows up in
    wall-time percentiles as multi-millisecond outliers. ``after_tick`` callbacks run after the
    timing (so a benchmark's own bookkeeping does not count as tick cost).
    """

    def __init__(self, ctx) -> None:
        self.ctx = ctx
        self.cpu: list[float] = []
        self.after_tick: list = []
        self._tick = ctx.tick
        ctx.tick = self._timed_tick

    def _timed_tick(self) -> None:
        start = time.thread_time()
        self._tick()
        self.cpu.append(time.thread_time() - start)
        for callback in self.after_tick:
            callback()

    def reset(self) -> None:
        """Forget the samples so far (also the context's own tick statistics)."""
        self.cpu.clear()
        self.ctx.tick_stats.durations.clear()

    def percentiles_ms(self) -> dict[str, float]:
        """p50/p95 of wall time (``ctx.tick_cost_percentiles``) and of CPU time, in ms."""
        wall = self.ctx.tick_cost_percentiles()
        cpu = np.asarray(self.cpu) if self.cpu else np.zeros(1)
        return {
            "wall_p50": 1000 * wall["p50"],
            "wall_p95": 1000 * wall["p95"],
            "cpu_p50": 1000 * float(np.median(cpu)),
            "cpu_p95": 1000 * float(np.percentile(cpu, 95)),
        }


# ---------------------------------------------------------------------------- carry
@dataclass
class CarryTrial:
    """Outcome of one pick-and-carry."""

    robot: str
    seed: int
    picked: bool
    held_after: bool = False
    end_shift_mm: float = math.nan
    max_shift_mm: float = math.nan
    end_rotation_deg: float = math.nan
    path_length: float = 0.0
    peak_ee_speed: float = 0.0
    carry_time: float = 0.0
    reason: str = ""
    tick_wall_p95_ms: float = math.nan
    tick_cpu_p95_ms: float = math.nan

    @property
    def slipped(self) -> bool:
        """True when a picked-up can was lost or moved in the hand by SLIP_LIMIT or more."""
        return self.picked and (not self.held_after or not self.end_shift_mm < 1000 * SLIP_LIMIT)


def _hand_pose(robot, arm_name: str) -> np.ndarray:
    return robot.arms[arm_name].get_ee_pose()


def _object_in_hand(robot, arm_name: str, obj: str) -> np.ndarray:
    return pose_inverse(_hand_pose(robot, arm_name)) @ robot.env.get_object_pose(obj)


def sample_carry_goal(robot, arm_name: str, rng: np.random.Generator, distance: float):
    """A collision-free configuration (can in hand) whose EE is ``distance`` or more away."""
    arm = robot.arms[arm_name]
    checker = robot.collision_checker(arm_name)
    q_now = arm.get_joint_positions()
    T_now = arm.forward_kinematics(q_now)
    worktop = robot.get_worktop_pose()
    centre = worktop.pose[:3, 3]
    for _ in range(300):
        target = T_now.copy()
        offset = rng.uniform([-0.25, -0.45, 0.0], [0.20, 0.45, 0.15])
        target[:3, 3] = [centre[0] + offset[0], centre[1] + offset[1], T_now[2, 3] + offset[2]]
        if np.linalg.norm(target[:3, 3] - T_now[:3, 3]) < distance:
            continue
        for q in arm.inverse_kinematics(target, q_now)[:3]:
            if checker.is_valid(q):
                return q
    return None


def _ee_path_length(robot, arm_name: str, trajectories) -> tuple[float, float]:
    """Length (m) of the EE polyline through all trajectory samples, and peak EE speed (m/s)."""
    arm = robot.arms[arm_name]
    total, peak = 0.0, 0.0
    for traj in trajectories:
        points = np.array([arm.forward_kinematics(q)[:3, 3] for q in traj.positions])
        steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
        total += float(steps.sum())
        dt = np.diff(traj.timestamps)
        if dt.size:
            peak = max(peak, float(np.max(steps / dt)))
    return total, peak


def carry_trial(
    robot, name: str, seed: int, distance: float, palm_clearance: float | None = None
) -> CarryTrial:
    """Pick up the can, carry it out and back at full speed, and judge the grasp."""
    robot.reset(CAN_SCENE, seed=seed)
    robot.rng = np.random.default_rng(seed)
    if palm_clearance is not None:
        robot.grasp_source.config.hand_overrides["palm_clearance"] = palm_clearance
    arm_name = next(iter(robot.arms))
    arm = robot.arms[arm_name]
    with robot.session(physics=True) as ctx:
        picked = primitives.pickup(robot, "can")
        trial = CarryTrial(name, seed, bool(picked))
        if not picked:
            trial.reason = f"pickup failed: {picked.reason}"
            return trial
        obj = picked.object_name
        ctx.advance(0.2)
        T_ref = _object_in_hand(robot, arm_name, obj)
        q_lift = arm.get_joint_positions()
        q_goal = sample_carry_goal(robot, arm_name, robot.rng, distance)
        if q_goal is None:
            trial.reason = "no carry goal found"
            trial.held_after = robot.gripper_has(arm_name, obj)
            return trial
        out = arm.plan_to_configuration(q_goal, timeout=10.0, seed=seed)
        back = arm.plan_to_configuration(q_lift, start=q_goal, timeout=10.0, seed=seed + 1)
        if not (out.success and back.success):
            trial.reason = "carry planning failed"
            trial.held_after = robot.gripper_has(arm_name, obj)
            return trial
        trajectories = [arm.retime(out), arm.retime(back)]
        trial.path_length, trial.peak_ee_speed = _ee_path_length(robot, arm_name, trajectories)
        shifts: list[float] = []

        def watch() -> None:
            T = _object_in_hand(robot, arm_name, obj)
            shifts.append(float(np.linalg.norm(T[:3, 3] - T_ref[:3, 3])))

        meter = TickMeter(ctx)
        meter.after_tick.append(watch)
        meter.reset()
        t0 = ctx.time
        for traj in trajectories:
            result = ctx.execute(traj)
            if not result:
                trial.reason = f"carry execution {result.status.value}: {result.message}"
                break
        ctx.advance(0.2)
        trial.carry_time = ctx.time - t0
        ticks = meter.percentiles_ms()
        trial.tick_wall_p95_ms, trial.tick_cpu_p95_ms = ticks["wall_p95"], ticks["cpu_p95"]
        T_end = _object_in_hand(robot, arm_name, obj)
        trial.end_shift_mm = 1000 * float(np.linalg.norm(T_end[:3, 3] - T_ref[:3, 3]))
        trial.max_shift_mm = 1000 * max(shifts) if shifts else math.nan
        R_delta = T_ref[:3, :3].T @ T_end[:3, :3]
        trial.end_rotation_deg = math.degrees(float(np.linalg.norm(rotation_log(R_delta))))
        trial.held_after = robot.gripper_has(arm_name, obj) and robot.holding(arm_name) == obj
        if trial.slipped and not trial.reason:
            trial.reason = "not held" if not trial.held_after else "moved in the hand"
        return trial


def run_carry(
    names: list[str],
    seeds: list[int],
    distance: float,
    palm_clearance: float | None = None,
    timestep: float | None = None,
    model: str = "auto",
) -> list[CarryTrial]:
    """Carry trials for every robot and seed; prints one row per trial."""
    trials = []
    print(
        f"{'robot':<8}{'seed':>5}{'picked':>8}{'held':>6}{'end mm':>8}{'max mm':>8}"
        f"{'rot deg':>8}{'path m':>8}{'v m/s':>7}{'p95 wall':>9}{'p95 cpu':>8}  note"
    )
    for name in names:
        robot = build_robot(name, seeds[0], timestep, model)
        for seed in tqdm(seeds, desc=f"carry {name}", unit="seed", **PROGRESS):
            trial = carry_trial(robot, name, seed, distance, palm_clearance)
            trials.append(trial)
            tqdm.write(
                f"{name:<8}{seed:>5}{'yes' if trial.picked else 'no':>8}"
                f"{'yes' if trial.held_after else 'no':>6}{trial.end_shift_mm:>8.2f}"
                f"{trial.max_shift_mm:>8.2f}{trial.end_rotation_deg:>8.2f}"
                f"{trial.path_length:>8.2f}{trial.peak_ee_speed:>7.2f}"
                f"{trial.tick_wall_p95_ms:>9.2f}{trial.tick_cpu_p95_ms:>8.2f}  {trial.reason}"
            )
    return trials


def summarise_carry(trials: list[CarryTrial], names: list[str]) -> str:
    """Per-robot summary table of the carry trials."""
    lines = [
        "",
        f"{'robot':<8}{'gripper':<15}{'picked':>8}{'carried':>9}{'slips':>7}"
        f"{'max end mm':>12}{'max peak mm':>13}{'min path m':>12}",
    ]
    for name in names:
        mine = [t for t in trials if t.robot == name]
        picked = [t for t in mine if t.picked]
        carried = [t for t in picked if not t.slipped and t.path_length >= MIN_PATH_LENGTH]
        slips = [t for t in picked if t.slipped]
        ends = [t.end_shift_mm for t in picked if math.isfinite(t.end_shift_mm)]
        peaks = [t.max_shift_mm for t in picked if math.isfinite(t.max_shift_mm)]
        paths = [t.path_length for t in picked if t.path_length > 0]
        lines.append(
            f"{name:<8}{GRIPPERS[name]:<15}{len(picked):>5}/{len(mine):<2}"
            f"{len(carried):>6}/{len(picked):<2}{len(slips):>7}"
            f"{max(ends, default=math.nan):>12.2f}{max(peaks, default=math.nan):>13.2f}"
            f"{min(paths, default=math.nan):>12.2f}"
        )
    return "\n".join(lines)


# ---------------------------------------------------------------------------- ticks
@dataclass
class TickRound:
    """Tick-cost percentiles of one run (ms): the context's wall time and the thread CPU time."""

    wall_p50: float
    wall_p95: float
    cpu_p50: float
    cpu_p95: float
    ticks: int


@dataclass
class TickSummary:
    """All rounds of one robot and mode."""

    robot: str
    mode: str
    rounds: list[TickRound] = field(default_factory=list)

    def median(self, key: str) -> float:
        """Median over rounds of one percentile field."""
        return float(np.median([getattr(r, key) for r in self.rounds]))


def _tick_trajectories(robot, arm_name: str) -> list:
    """home -> a pose above the far worktop corner -> home, planned once, at full speed."""
    arm = robot.arms[arm_name]
    home = robot.home_configuration(arm_name)
    worktop = robot.get_worktop_pose()
    target = arm.forward_kinematics(home)
    target[:3, 3] = worktop.pose[:3, 3] + np.array([0.1, 0.2, 0.25])
    checker = robot.collision_checker(arm_name)
    goal = next(q for q in arm.inverse_kinematics(target, home) if checker.is_valid(q))
    out = arm.plan_to_configuration(goal, start=home, timeout=10.0, seed=0)
    back = arm.plan_to_configuration(home, start=goal, timeout=10.0, seed=1)
    return [arm.retime(out), arm.retime(back)]


def run_ticks(
    names: list[str],
    rounds: int,
    repeats: int = 3,
    timestep: float | None = None,
    model: str = "auto",
) -> list[TickSummary]:
    """Tick cost in physics and kinematic mode for every robot, ``rounds`` fresh contexts each.

    One round executes the out-and-back trajectory ``repeats`` times.
    """
    summaries = []
    for name in names:
        robot = build_robot(name, 0, timestep, model)
        arm_name = next(iter(robot.arms))
        trajectories = _tick_trajectories(robot, arm_name)
        for physics in (True, False):
            summary = TickSummary(name, "physics" if physics else "kinematic")
            mode = "physics" if physics else "kinematic"
            for _ in tqdm(range(rounds), desc=f"ticks {name} {mode}", unit="round", **PROGRESS):
                robot.home_now()
                with robot.session(physics=physics) as ctx:
                    meter = TickMeter(ctx)
                    meter.reset()
                    for _ in range(repeats):
                        for traj in trajectories:
                            ctx.execute(traj)
                    p = meter.percentiles_ms()
                    summary.rounds.append(TickRound(**p, ticks=len(meter.cpu)))
            summaries.append(summary)
    return summaries


def carry_tick_summaries(trials: list[CarryTrial], names: list[str]) -> list[TickSummary]:
    """Tick cost while carrying (physics, grasp verifier on), one 'round' per carry trial."""
    out = []
    for name in names:
        summary = TickSummary(name, "carrying")
        for t in trials:
            if t.robot == name and math.isfinite(t.tick_wall_p95_ms):
                summary.rounds.append(
                    TickRound(math.nan, t.tick_wall_p95_ms, math.nan, t.tick_cpu_p95_ms, 0)
                )
        if summary.rounds:
            out.append(summary)
    return out


def format_ticks(summaries: list[TickSummary], control_dt_ms: float) -> str:
    """Table of tick-cost percentiles (medians over rounds, best and worst round of p95)."""
    lines = [
        f"{'robot':<8}{'mode':<11}{'rounds':>7}{'ticks':>7}"
        f"{'wall p50':>10}{'wall p95':>10}{'(min..max)':>16}"
        f"{'cpu p50':>9}{'cpu p95':>9}{'p95/dt':>8}",
    ]
    for s in summaries:
        p95 = [r.wall_p95 for r in s.rounds]
        lines.append(
            f"{s.robot:<8}{s.mode:<11}{len(s.rounds):>7}{s.rounds[0].ticks or '':>7}"
            f"{s.median('wall_p50'):>10.3f}{s.median('wall_p95'):>10.3f}"
            f"{f'({min(p95):.3f}..{max(p95):.3f})':>16}"
            f"{s.median('cpu_p50'):>9.3f}{s.median('cpu_p95'):>9.3f}"
            f"{s.median('wall_p95') / control_dt_ms:>8.3f}"
        )
    worst = max(s.median("wall_p95") for s in summaries)
    verdict = "met" if worst < control_dt_ms else "NOT met"
    lines.append(
        f"target median p95 (wall) < control_dt ({control_dt_ms:.0f} ms): {verdict}; "
        "times in ms, wall = ctx.tick_cost_percentiles(), cpu = thread CPU time"
    )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the carry test and/or the tick-cost benchmark and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--part", choices=("all", "carry", "ticks"), default="all")
    parser.add_argument("--robot", choices=("all", *GRIPPERS), default="all")
    parser.add_argument("--seeds", type=int, default=20, help="carry trials per gripper")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--carry-distance", type=float, default=0.35, help="m, straight line")
    parser.add_argument("--rounds", type=int, default=3, help="tick-cost repetitions")
    parser.add_argument(
        "--palm-clearance",
        type=float,
        default=None,
        help="m; override the grasp templates' palm clearance (diagnosis; default: shipped)",
    )
    parser.add_argument(
        "--timestep", type=float, default=None, help="s; override the physics timestep (diagnosis)"
    )
    parser.add_argument("--model", choices=["auto", "menagerie", "builtin"], default="auto")
    args = parser.parse_args(argv)
    if args.seeds < 1 or args.rounds < 1:
        parser.error("--seeds and --rounds must be >= 1")
    if not args.carry_distance > 0:
        parser.error("--carry-distance must be > 0")
    logging.basicConfig(level=logging.ERROR)
    names = list(GRIPPERS) if args.robot == "all" else [args.robot]
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; models {args.model}")

    if args.part in ("all", "carry"):
        t0 = time.perf_counter()
        seeds = list(range(args.first_seed, args.first_seed + args.seeds))
        trials = run_carry(
            names, seeds, args.carry_distance, args.palm_clearance, args.timestep, args.model
        )
        print(summarise_carry(trials, names))
        print(f"carry test took {time.perf_counter() - t0:.0f} s wall")
    summaries: list[TickSummary] = []
    if args.part in ("all", "ticks"):
        summaries += run_ticks(names, args.rounds, timestep=args.timestep, model=args.model)
    if args.part in ("all", "carry"):
        summaries += carry_tick_summaries(trials, names)
    if summaries:
        print()
        print(format_ticks(summaries, 8.0))
    print(f"load average {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

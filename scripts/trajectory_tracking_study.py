"""Commanded-vs-actual joint tracking of a bundled robot in physics mode.

The robot plans a representative motion (home -> a few random reachable configurations with
the hand above the worktop -> home), retimes every move with the arm's full kinematic limits
and executes the moves back to back in a physics ``SimContext``. Every control tick logs the
joint command and the measured joint positions; afterwards the robot holds the final sample
for a while to measure settling.

Per joint and overall it reports:

* RMS and max tracking error while the trajectory runs: the command for trajectory time
  ``t`` against the joints measured at the same simulated time ``t`` (the state the
  controller reads when it sends that command), so any transport delay counts as error;
* peak lag: the signed delay (ms) at which the shifted command best matches the measured
  motion (least squares over tick shifts, refined by a parabola through the best three);
  negative means the measurement leads the command;
* settling time: from the final command sample until every joint stays within 0.1 deg.

It also prints what the tracking depends on: velocity feed-forward on/off, gravity
compensation (share of the arm subtree's mass compensated), the servo gains kp and kd read
from the arm's actuators, their force limits, how many ticks each actuator spent
saturated, and the explicit-damping number ``kd * timestep / M_jj`` (M_jj: joint inertia at
home, armature included). MuJoCo's implicit integrators treat the servo damping implicitly
only while the actuator force is inside its limits; a saturated actuator with a number above
2 can lock into a force-limit limit cycle.

Writes ``<out>/tracking_<robot>.csv`` (t from the first command in s, q_cmd_1..n, q_act_1..n in
rad) and ``<out>/tracking_<robot>.png`` (matplotlib, the ``plots`` extra): one panel per joint
with the command (solid blue) and the measurement (dashed orange) in rad, then one panel with
every joint's tracking error in deg (one colour and line style per joint), against time in s;
a dotted vertical line marks the end of the motion.

``--model`` picks the robot models: ``auto`` (the MuJoCo Menagerie when ``MENAGERIE_ROOT`` or
the mujoco-menagerie cache has them, else built-in), ``menagerie`` or ``builtin``.

    uv run python scripts/trajectory_tracking_study.py --robot franka
    uv run python scripts/trajectory_tracking_study.py --robot iiwa14 --seed 3 --out out/
    uv run python scripts/trajectory_tracking_study.py --robot ur5e --model builtin
"""

from __future__ import annotations

import argparse
import itertools
import logging
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from mj_manipulator.apps.robots import build_robot as build_named_robot
from mj_manipulator.apps.robots import robot_names
from mj_manipulator.core.mujoco_model import subtree_bodies
from mj_manipulator.core.transforms import make_pose, rotation_about
from mj_manipulator.execution.sim_context import SimContext, SimContextConfig

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: The settling band of the study (deg).
SETTLE_BAND_DEG = 0.1
#: How long the final sample is held after the last move (s).
HOLD_AFTER = 1.5
#: The tracking target (deg RMS).
TARGET_RMS_DEG = 1.0


@dataclass
class TrackingLog:
    """Per tick: the command (q, qd) sent at the tick start and the joints measured then."""

    t: np.ndarray
    q_cmd: np.ndarray
    qd_cmd: np.ndarray
    q_act: np.ndarray
    saturated: np.ndarray
    motion_end: float
    control_dt: float
    trajectory_time: float


@dataclass
class TrackingStats:
    """Tracking numbers of one run (angles in degrees, times in seconds)."""

    rms_deg: np.ndarray
    max_deg: np.ndarray
    lag_s: np.ndarray
    settle_s: np.ndarray
    saturated_ticks: np.ndarray
    peak_speed: np.ndarray
    overall_rms_deg: float
    overall_max_deg: float
    overall_lag_s: float
    overall_settle_s: float


@dataclass
class ServoSetup:
    """What the tracking depends on, read from the compiled model."""

    kp: np.ndarray
    kd: np.ndarray
    force_limit: np.ndarray
    joint_inertia: np.ndarray
    damping_number: np.ndarray
    gravcomp_share: float
    timestep: float
    integrator: str


# ---------------------------------------------------------------------------- setup
def build_robot(name: str, seed: int, timestep: float | None = None, model: str = "auto"):
    """Build a bundled robot by name with an empty worktop (optionally another timestep)."""
    robot = build_named_robot(name, {"objects": {}, "fixtures": {}}, seed=seed, model=model)
    if timestep is not None:
        robot.env.model.opt.timestep = timestep
    return robot


def servo_setup(robot, arm_name: str) -> ServoSetup:
    """Servo gains, force limits, joint inertias and gravity compensation of one arm."""
    arm = robot.arms[arm_name]
    model = robot.env.model
    acts = np.asarray(arm.actuator_ids, dtype=int)
    dofs = np.asarray(arm.joint_qvel_indices, dtype=int)
    kp = model.actuator_gainprm[acts, 0].copy()
    kd = -model.actuator_biasprm[acts, 2].copy()
    limited = model.actuator_forcelimited[acts].astype(bool)
    force_limit = np.where(limited, model.actuator_forcerange[acts, 1], np.inf)
    scratch = mujoco.MjData(model)
    scratch.qpos[:] = robot.env.data.qpos
    scratch.qpos[arm.joint_qpos_indices] = robot.home_configuration(arm_name)
    mujoco.mj_forward(model, scratch)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, scratch, M)
    inertia = M[dofs, dofs]
    root = int(model.jnt_bodyid[arm.joint_ids[0]])
    subtree = subtree_bodies(model, root)
    masses = model.body_mass[subtree]
    share = float(np.sum(masses * model.body_gravcomp[subtree]) / np.sum(masses))
    names = {int(v): k for k, v in vars(mujoco.mjtIntegrator).items() if k.startswith("mjINT_")}
    integrator = names.get(int(model.opt.integrator), str(model.opt.integrator))
    return ServoSetup(
        kp=kp,
        kd=kd,
        force_limit=force_limit,
        joint_inertia=inertia,
        damping_number=kd * model.opt.timestep / inertia,
        gravcomp_share=share,
        timestep=float(model.opt.timestep),
        integrator=integrator.removeprefix("mjINT_").lower(),
    )


def sample_goals(robot, arm_name: str, rng: np.random.Generator, count: int) -> list[np.ndarray]:
    """Collision-free configurations with the hand pointing down above the worktop."""
    arm = robot.arms[arm_name]
    checker = robot.collision_checker(arm_name)
    worktop = robot.get_worktop_pose()
    hx, hy = worktop.usable_half_extents
    home = robot.home_configuration(arm_name)
    goals: list[np.ndarray] = []
    previous = home
    down = rotation_about([1.0, 0.0, 0.0], math.pi)
    for _ in range(400):
        if len(goals) == count:
            break
        local = [rng.uniform(-hx, hx), rng.uniform(-hy, hy), rng.uniform(0.15, 0.40)]
        yaw = rotation_about([0.0, 0.0, 1.0], rng.uniform(-math.pi / 2, math.pi / 2))
        pose = worktop.to_world(make_pose(yaw @ down, local))
        for q in arm.inverse_kinematics(pose, home)[:4]:
            if np.max(np.abs(q - previous)) > 0.6 and checker.is_valid(q):
                goals.append(q)
                previous = q
                break
    if len(goals) < count:
        raise RuntimeError(f"found only {len(goals)} of {count} reachable goals above the worktop")
    return goals


def plan_motion(robot, arm_name: str, goals: list[np.ndarray], seed: int) -> list:
    """Retimed trajectories home -> goals... -> home at the arm's full (unscaled) limits."""
    arm = robot.arms[arm_name]
    home = robot.home_configuration(arm_name)
    waypoints = [home, *goals, home]
    trajectories = []
    for k, (start, goal) in enumerate(itertools.pairwise(waypoints)):
        result = arm.plan_to_configuration(goal, start=start, timeout=10.0, seed=seed + k)
        if not result.success:
            raise RuntimeError(f"move {k}: planning {result.status.value}: {result.message}")
        trajectories.append(arm.retime(result))
    return trajectories


# ---------------------------------------------------------------------------- run
def record_execution(
    robot, arm_name: str, trajectories: list, *, feedforward: bool = True
) -> TrackingLog:
    """Execute the moves back to back in physics mode, logging every tick."""
    arm = robot.arms[arm_name]
    env = robot.env
    qpos = np.asarray(arm.joint_qpos_indices, dtype=int)
    acts = np.asarray(arm.actuator_ids, dtype=int)
    model, data = env.model, env.data
    limited = model.actuator_forcelimited[acts].astype(bool)
    limit = model.actuator_forcerange[acts, 1]
    times, q_cmd, qd_cmd, q_act, saturated = [], [], [], [], []
    config = SimContextConfig(control_dt=robot.control_dt, velocity_feedforward=feedforward)
    ctx = SimContext(
        model, data, robot.arms, physics=True, grasp_manager=robot.grasp_manager, config=config
    )
    with ctx:
        robot.bind(ctx)
        dt = ctx.control_dt
        measured = [data.qpos[qpos].copy()]

        def hook(ctx_: SimContext) -> None:
            q, qd = ctx_.get_target(arm_name)
            # This tick's command took effect at its start: pair it with the joints measured
            # then (the end of the previous tick).
            times.append(ctx_.time - dt)
            q_cmd.append(q)
            qd_cmd.append(qd)
            q_act.append(measured[0])
            saturated.append(limited & (np.abs(data.actuator_force[acts]) >= limit - 1e-9))
            measured[0] = data.qpos[qpos].copy()

        ctx.add_tick_hook(hook)
        for traj in trajectories:
            result = ctx.execute(traj)
            if not result:
                raise RuntimeError(f"execution {result.status.value}: {result.message}")
        motion_end = ctx.time - dt  # the final command sample took effect here
        ctx.advance(HOLD_AFTER)
        ctx.remove_tick_hook(hook)
    robot.ctx = None
    t0 = times[0]
    return TrackingLog(
        t=np.asarray(times) - t0,
        q_cmd=np.asarray(q_cmd),
        qd_cmd=np.asarray(qd_cmd),
        q_act=np.asarray(q_act),
        saturated=np.asarray(saturated),
        motion_end=motion_end - t0,
        control_dt=dt,
        trajectory_time=float(sum(tr.duration for tr in trajectories)),
    )


# ---------------------------------------------------------------------------- analysis
def best_lag(q_cmd: np.ndarray, q_act: np.ndarray, dt: float, max_ticks: int = 25) -> float:
    """Signed delay (s) minimising the mean squared gap between shifted command and motion.

    A positive lag means the measurement follows the command late by that much.
    """
    n = q_cmd.shape[0]
    reach = min(max_ticks, n // 3)
    shifts = np.arange(-reach, reach + 1)

    def cost(s: int) -> float:
        if s >= 0:
            return float(np.mean((q_cmd[: n - s] - q_act[s:]) ** 2))
        return float(np.mean((q_cmd[-s:] - q_act[: n + s]) ** 2))

    costs = np.array([cost(int(s)) for s in shifts])
    i = int(np.argmin(costs))
    offset = 0.0
    if 0 < i < len(costs) - 1:
        a, b, c = costs[i - 1], costs[i], costs[i + 1]
        curvature = a - 2 * b + c
        if curvature > 0:
            offset = 0.5 * (a - c) / curvature
    return float((shifts[i] + offset) * dt)


def settling_time(log: TrackingLog, band_rad: float) -> np.ndarray:
    """Per joint: time after the final command until the error stays within ``band_rad``.

    ``inf`` when the joint is still outside the band at the end of the hold window.
    """
    after = log.t >= log.motion_end - 1e-9
    t = log.t[after] - log.motion_end
    err = np.abs(log.q_cmd[after] - log.q_act[after])
    out = np.full(err.shape[1], np.inf)
    for j in range(err.shape[1]):
        outside = np.flatnonzero(err[:, j] >= band_rad)
        if outside.size == 0:
            out[j] = 0.0
        elif outside[-1] < len(t) - 1:
            out[j] = t[outside[-1] + 1]
    return out


def analyse(log: TrackingLog) -> TrackingStats:
    """Tracking statistics of a log."""
    moving = log.t < log.motion_end + 1e-9
    cmd, act = log.q_cmd[moving], log.q_act[moving]
    err = cmd - act
    dt = log.control_dt
    lags = np.array([best_lag(cmd[:, [j]], act[:, [j]], dt) for j in range(err.shape[1])])
    settle = settling_time(log, math.radians(SETTLE_BAND_DEG))
    deg = 180.0 / math.pi
    return TrackingStats(
        rms_deg=np.sqrt(np.mean(err**2, axis=0)) * deg,
        max_deg=np.max(np.abs(err), axis=0) * deg,
        lag_s=lags,
        settle_s=settle,
        saturated_ticks=log.saturated.sum(axis=0),
        peak_speed=np.max(np.abs(log.qd_cmd[moving]), axis=0),
        overall_rms_deg=float(np.sqrt(np.mean(err**2))) * deg,
        overall_max_deg=float(np.max(np.abs(err))) * deg,
        overall_lag_s=best_lag(cmd, act, dt),
        overall_settle_s=float(np.max(settle)),
    )


# ---------------------------------------------------------------------------- output
def write_csv(path: Path, log: TrackingLog, joint_names: list[str]) -> None:
    """CSV with one row per tick: t, commanded joints, measured joints (rad)."""
    header = ["t"] + [f"q_cmd_{n}" for n in joint_names] + [f"q_act_{n}" for n in joint_names]
    table = np.column_stack([log.t, log.q_cmd, log.q_act])
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savetxt(path, table, delimiter=",", header=",".join(header), comments="", fmt="%.9g")


#: Line styles of the per-joint error curves (cycled together with the colour cycle).
ERROR_STYLES = ("-", "--", "-.", ":")


def plot_tracking(log: TrackingLog, joint_names: list[str], robot: str = "robot") -> Figure:
    """Figure with one panel per joint (command vs measurement, rad) and one of the errors (deg).

    Drawn on matplotlib's Agg canvas (no display needed). Commanded curves are solid blue,
    measured ones dashed orange; the error panel gives each joint its own colour and style.
    """
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.gridspec import GridSpec
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "the tracking plot needs matplotlib: pip install 'mj-manipulator[plots]'"
        ) from exc
    n = log.q_cmd.shape[1]
    if len(joint_names) != n:
        raise ValueError(f"joint_names has {len(joint_names)} names for {n} joints")
    columns = 2
    rows = math.ceil(n / columns) + 1
    figure = Figure(figsize=(12.0, 2.6 * rows), layout="constrained")
    FigureCanvasAgg(figure)
    grid = GridSpec(rows, columns, figure=figure)
    figure.suptitle(f"{robot}: commanded vs measured joint positions")
    for j, joint in enumerate(joint_names):
        ax = figure.add_subplot(grid[j // columns, j % columns])
        ax.plot(log.t, log.q_cmd[:, j], color="tab:blue", linestyle="-", label="commanded")
        ax.plot(log.t, log.q_act[:, j], color="tab:orange", linestyle="--", label="measured")
        _mark_motion_end(ax, log.motion_end)
        ax.set_title(joint)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("position (rad)")
        ax.legend(loc="best", fontsize="small")
        ax.grid(True, alpha=0.3)
    ax = figure.add_subplot(grid[rows - 1, :])
    err_deg = np.degrees(log.q_cmd - log.q_act)
    colours = [f"C{k}" for k in range(10)]
    for j, joint in enumerate(joint_names):
        ax.plot(
            log.t,
            err_deg[:, j],
            color=colours[j % len(colours)],
            linestyle=ERROR_STYLES[j % len(ERROR_STYLES)],
            label=joint,
        )
    _mark_motion_end(ax, log.motion_end)
    ax.set_title("tracking error (commanded - measured)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("error (deg)")
    ax.legend(loc="best", fontsize="small", ncol=min(n, 4))
    ax.grid(True, alpha=0.3)
    return figure


def _mark_motion_end(ax, t_end: float) -> None:
    ax.axvline(t_end, color="0.4", linestyle=":", linewidth=1.0, label="end of motion")


def write_plot(path: Path, log: TrackingLog, joint_names: list[str], robot: str = "robot") -> None:
    """Save :func:`plot_tracking` as a PNG."""
    path.parent.mkdir(parents=True, exist_ok=True)
    plot_tracking(log, joint_names, robot).savefig(path, dpi=100)


def _ms(seconds: float) -> str:
    return "never" if not math.isfinite(seconds) else f"{1000 * seconds:.0f}"


def format_report(
    name: str,
    joint_names: list[str],
    stats: TrackingStats,
    log: TrackingLog,
    setup: ServoSetup,
    feedforward: bool,
) -> str:
    """Human-readable tables of the servo setup and the tracking statistics."""
    lines = [
        f"{name}: {log.trajectory_time:.2f} s of trajectory, {len(log.t)} ticks "
        f"(control_dt {1000 * log.control_dt:.0f} ms, timestep {1000 * setup.timestep:.0f} ms, "
        f"integrator {setup.integrator})",
        f"velocity feed-forward {'on' if feedforward else 'OFF'}; gravity compensation on "
        f"{100 * setup.gravcomp_share:.0f}% of the arm subtree's mass",
        "",
        f"{'joint':<10}{'kp':>7}{'kd':>6}{'F max':>7}{'M_jj':>7}{'kd*h/M':>8}"
        f"{'peak qd':>9}{'RMS':>8}{'max':>8}{'lag':>7}{'settle':>8}{'sat':>6}",
        f"{'':<10}{'Nm/rad':>7}{'Nms':>6}{'Nm':>7}{'kgm2':>7}{'':>8}"
        f"{'rad/s':>9}{'deg':>8}{'deg':>8}{'ms':>7}{'ms':>8}{'ticks':>6}",
    ]
    for j, joint in enumerate(joint_names):
        lines.append(
            f"{joint:<10}{setup.kp[j]:>7.0f}{setup.kd[j]:>6.0f}{setup.force_limit[j]:>7.0f}"
            f"{setup.joint_inertia[j]:>7.3f}{setup.damping_number[j]:>8.2f}"
            f"{stats.peak_speed[j]:>9.3f}{stats.rms_deg[j]:>8.3f}{stats.max_deg[j]:>8.3f}"
            f"{1000 * stats.lag_s[j]:>7.1f}{_ms(stats.settle_s[j]):>8}"
            f"{stats.saturated_ticks[j]:>6d}"
        )
    lines.append(
        f"{'overall':<10}{'':>35}{np.max(stats.peak_speed):>9.3f}{stats.overall_rms_deg:>8.3f}"
        f"{stats.overall_max_deg:>8.3f}{1000 * stats.overall_lag_s:>7.1f}"
        f"{_ms(stats.overall_settle_s):>8}{int(stats.saturated_ticks.sum()):>6d}"
    )
    verdict = "met" if stats.overall_rms_deg < TARGET_RMS_DEG else "NOT met"
    lines.append(f"target RMS < {TARGET_RMS_DEG:g} deg: {verdict}")
    risky = [
        joint_names[j]
        for j in range(len(joint_names))
        if stats.saturated_ticks[j] > 0 and setup.damping_number[j] > 2.0
    ]
    if risky:
        lines.append(
            f"warning: {', '.join(risky)} saturated with kd*h/M > 2: the servo damping is "
            "explicit while the force is clamped, which can lock the joint into a force-limit "
            "limit cycle (see docs/execution.md)"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the study for one robot and print its numbers."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robot", choices=robot_names(), default="franka")
    parser.add_argument("--out", type=Path, default=Path("out"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--moves", type=int, default=3, help="random goals between the homes")
    parser.add_argument(
        "--no-feedforward", action="store_true", help="plain position servo (for comparison)"
    )
    parser.add_argument(
        "--timestep", type=float, default=None, help="s; override the physics timestep"
    )
    parser.add_argument("--no-plot", action="store_true", help="skip the PNG")
    parser.add_argument("--model", choices=["auto", "menagerie", "builtin"], default="auto")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    if args.moves < 1:
        parser.error("--moves must be >= 1")

    robot = build_robot(args.robot, args.seed, args.timestep, args.model)
    arm_name = next(iter(robot.arms))
    joint_names = list(robot.arms[arm_name].config.joint_names)
    setup = servo_setup(robot, arm_name)
    rng = np.random.default_rng(args.seed)
    goals = sample_goals(robot, arm_name, rng, args.moves)
    trajectories = plan_motion(robot, arm_name, goals, args.seed)
    feedforward = not args.no_feedforward
    log = record_execution(robot, arm_name, trajectories, feedforward=feedforward)
    stats = analyse(log)

    suffix = (
        ("" if args.model == "auto" else f"_{args.model}")
        + ("" if feedforward else "_noff")
        + ("" if args.timestep is None else f"_dt{1000 * args.timestep:g}ms")
    )
    csv_path = args.out / f"tracking_{args.robot}{suffix}.csv"
    write_csv(csv_path, log, joint_names)
    print(format_report(args.robot, joint_names, stats, log, setup, feedforward))
    print(f"wrote {csv_path}")
    if not args.no_plot:
        png_path = args.out / f"tracking_{args.robot}{suffix}.png"
        write_plot(png_path, log, joint_names, args.robot)
        print(f"wrote {png_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

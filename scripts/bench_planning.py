"""Planner benchmark: MotionBenchMaker Panda problems (vs OMPL RRT-Connect) and a worktop scene.

Usage::

    export MENAGERIE_ROOT=/path/to/mujoco_menagerie
    export MBM_ROOT=/path/to/mbm_panda                     # or pass --mbm-root
    uv run python scripts/bench_planning.py --quick         # a few problems per part
    uv run python scripts/bench_planning.py                 # everything (minutes)
    uv run python scripts/bench_planning.py --skip-mbm      # part b only, no MBM folder needed
    uv pip install ompl                                      # optional, for the comparison

Part a reads ``<MBM folder>/<scenario>_panda/{scene,request}NNNN.yaml``, the MotionBenchMaker
Panda problems; the folder is ``--mbm-root`` or the ``MBM_ROOT`` environment variable
(MoveIt YAML; a tiny parser for that fixed format lives below, so PyYAML is not needed),
turns the obstacles into static MuJoCo geoms around the Menagerie Panda (base at the
origin, fingers fully open: see FINGER_OPENING), checks start and goal with our collision
checker (problems whose start or goal collide with the Menagerie geometry are reported as
invalid, not as failures) and plans with ``Arm.plan_to_configuration`` (timeout 1 s).
OMPL's RRT-Connect, when installed, runs in the same process on the same checker with
the same 5 mm edge resolution (a Python MotionValidator built on our lever-arm bound,
checking every edge at full resolution; OMPL's default range; its solve time only, no
simplification).

Part b plans ``plan_to_configuration`` and ``plan_to_pose`` on the Franka above a worktop
with objects from the catalog.

Every number printed is a median unless stated; times are wall-clock on this machine.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
from tqdm import tqdm

from mj_manipulator.arms.franka import (
    add_franka_ee_site,
    add_franka_finger_exclude,
    create_franka_arm,
)
from mj_manipulator.planning import EdgeResolution, MotionValidator
from mj_manipulator.planning.arm_planner import planning_context
from mj_manipulator.world.environment import Environment
from mj_manipulator.world.menagerie import menagerie_file

#: Environment variable naming the MotionBenchMaker Panda folder (when --mbm-root is not given).
MBM_ROOT_VARIABLE = "MBM_ROOT"
SCENARIOS = ("table_pick", "box", "cage")
#: Progress bars go to stderr and switch themselves off when it is not a terminal.
PROGRESS = {"file": sys.stderr, "disable": None, "leave": False, "unit": "problem"}
PANDA_READY = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785])
#: Finger joint value for the MBM robot (m per finger). The benchmark's robot has its fingers
#: 6.5 cm apart (0.0325); the Menagerie fingers are bulkier, so at 0.0325 most grasp goals of
#: "box" and "cage" touch the target object. Fully open (0.04, pads 8 cm apart) is used instead.
FINGER_OPENING = 0.04


# ---------------------------------------------------------------------------- tiny YAML
def _scalar(text: str):
    text = text.strip()
    if text in ("", '""', "''"):
        return ""
    if text in ("true", "false"):
        return text == "true"
    try:
        return float(text) if re.search(r"[.eE]", text) or text.lstrip("-").isdigit() else text
    except ValueError:
        return text


def _flow(text: str, i: int = 0):
    """Parse a flow collection ([...] or {...}) starting at text[i]; returns (value, next i)."""
    opener = text[i]
    closer = "]" if opener == "[" else "}"
    i += 1
    items: list = []
    mapping: dict = {}
    while True:
        while text[i] in " ,":
            i += 1
        if text[i] == closer:
            return (items if opener == "[" else mapping), i + 1
        if opener == "{":
            colon = text.index(":", i)
            key = text[i:colon].strip()
            i = colon + 1
            while text[i] == " ":
                i += 1
        if text[i] in "[{":
            value, i = _flow(text, i)
        else:
            j = i
            while text[j] not in ",]}":
                j += 1
            value, i = _scalar(text[i:j]), j
        if opener == "[":
            items.append(value)
        else:
            mapping[key] = value


def _value(text: str):
    text = text.strip()
    return _flow(text)[0] if text[:1] in "[{" else _scalar(text)


def load_yaml(path: Path):
    """Parse the block-style YAML subset used by the MotionBenchMaker files."""
    lines = []
    for raw in path.read_text().splitlines():
        if raw.strip() and not raw.lstrip().startswith("#"):
            lines.append((len(raw) - len(raw.lstrip(" ")), raw.strip()))

    def block(k: int, indent: int):
        if lines[k][1].startswith("- "):
            out = []
            while k < len(lines) and lines[k][0] == indent and lines[k][1].startswith("- "):
                body = lines[k][1][2:]
                if ":" in body and not body.startswith(("[", "{")):
                    # a mapping item: re-read its first line as a key at a deeper indent
                    lines[k] = (indent + 2, body)
                    item, k = block(k, indent + 2)
                else:
                    item, k = _value(body), k + 1
                out.append(item)
            return out, k
        out = {}
        while k < len(lines) and lines[k][0] == indent and not lines[k][1].startswith("- "):
            key, _, rest = lines[k][1].partition(":")
            k += 1
            if rest.strip():
                out[key.strip()] = _value(rest)
            elif k < len(lines) and lines[k][0] > indent:
                out[key.strip()], k = block(k, lines[k][0])
            elif k < len(lines) and lines[k][0] == indent and lines[k][1].startswith("- "):
                out[key.strip()], k = block(k, indent)
            else:
                out[key.strip()] = None
        return out, k

    return block(0, lines[0][0])[0]


# ---------------------------------------------------------------------------- MBM scenes
def _quat_xyzw_to_wxyz(q) -> list[float]:
    return [q[3], q[0], q[1], q[2]]


def mbm_env(scene_file: Path) -> Environment:
    """Menagerie Panda (no floor) with the problem's obstacles as static geoms."""
    spec = mujoco.MjSpec.from_file(str(menagerie_file("franka_emika_panda", "panda.xml")))
    add_franka_ee_site(spec)
    add_franka_finger_exclude(spec)
    scene = load_yaml(scene_file)
    for k, obj in enumerate(scene["world"]["collision_objects"]):
        for prim, pose in zip(obj["primitives"], obj["primitive_poses"], strict=True):
            body = spec.worldbody.add_body(
                name=f"obstacle_{k}_{obj.get('id', '')}",
                pos=pose["position"],
                quat=_quat_xyzw_to_wxyz(pose["orientation"]),
            )
            dims = prim["dimensions"]
            if prim["type"] == "box":
                body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[d / 2 for d in dims])
            elif prim["type"] == "cylinder":
                body.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[dims[1], dims[0] / 2])
            elif prim["type"] == "sphere":
                body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[dims[0]])
            else:
                raise ValueError(f"{scene_file}: unsupported primitive {prim['type']!r}")
    env = Environment(spec)
    env.data.qpos[7:9] = FINGER_OPENING
    return env


def mbm_request(request_file: Path) -> tuple[np.ndarray, np.ndarray]:
    """(start, goal) arm configurations of a request file."""
    req = load_yaml(request_file)
    js = req["start_state"]["joint_state"]
    pos = dict(zip(js["name"], js["position"], strict=True))
    start = np.array([pos[f"panda_joint{i}"] for i in range(1, 8)], dtype=float)
    goal_map = {
        c["joint_name"]: c["position"] for c in req["goal_constraints"][0]["joint_constraints"]
    }
    goal = np.array([goal_map[f"panda_joint{i}"] for i in range(1, 8)], dtype=float)
    return start, goal


# ---------------------------------------------------------------------------- OMPL
def ompl_available() -> bool:
    """True when the ``ompl`` Python package imports."""
    try:
        import ompl  # noqa: F401
    except ImportError:
        return False
    return True


def ompl_rrt_connect(space, is_valid, lever_arms, start, goal, timeout: float):
    """OMPL RRT-Connect on our checker, edges checked like ours at 5 mm; (ok, seconds, len)."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_WARN)
    dof = space.dof
    ss_space = ob.RealVectorStateSpace(dof)
    bounds = ob.RealVectorBounds(dof)
    for i in range(dof):
        bounds.setLow(i, float(space.lower[i]))
        bounds.setHigh(i, float(space.upper[i]))
    ss_space.setBounds(bounds)
    si = ob.SpaceInformation(ss_space)

    def to_np(s):
        return np.array([s[i] for i in range(dof)])

    si.setStateValidityChecker(lambda s: bool(is_valid(to_np(s))))
    validator = MotionValidator(space, EdgeResolution(lever_arms, space, 0.005), is_valid)

    class WorkspaceMotionValidator(ob.MotionValidator):
        def checkMotion(self, s1, s2, *args):
            return validator.segment_valid(to_np(s1), to_np(s2), check_end=True)

    mv = WorkspaceMotionValidator(si)
    si.setMotionValidator(mv)
    si.setup()
    ss = og.SimpleSetup(si)
    a, b = ss_space.allocState(), ss_space.allocState()
    for i in range(dof):
        a[i], b[i] = float(start[i]), float(goal[i])
    ss.setStartAndGoalStates(a, b)
    ss.setPlanner(og.RRTConnect(si))
    t0 = time.perf_counter()
    status = ss.solve(timeout)
    elapsed = time.perf_counter() - t0
    ok = bool(status) and ss.haveExactSolutionPath()
    length = 0.0
    if ok:
        p = ss.getSolutionPath()
        pts = np.array([to_np(p.getState(i)) for i in range(p.getStateCount())])
        length = float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
    return ok, elapsed, length, validator.checks


# ---------------------------------------------------------------------------- helpers
def _summary(name: str, times: list[float], ok: int, total: int, lengths: list[float]) -> str:
    if not times:
        return f"{name}: no problems"
    t = np.array(times) * 1e3
    return (
        f"{name}: solved {ok}/{total} ({100.0 * ok / max(total, 1):.1f} %), planning time "
        f"median {np.median(t):.1f} ms, p95 {np.percentile(t, 95):.1f} ms, max {t.max():.1f} ms, "
        f"path length median {np.median(lengths) if lengths else float('nan'):.2f} rad"
    )


def check_cost(env: Environment, arm, n: int = 400) -> tuple[float, float]:
    """Median µs of CollisionChecker.is_valid and of raw mj_kinematics + mj_collision."""
    ctx = planning_context(arm)
    ctx.sync()
    rng = np.random.default_rng(0)
    lo, hi = arm.get_joint_limits()
    qs = lo + rng.random((n, arm.dof)) * (hi - lo)
    t_check = []
    for q in qs:
        t = time.perf_counter()
        ctx.checker.is_valid(q)
        t_check.append(time.perf_counter() - t)
    data = mujoco.MjData(env.model)
    data.qpos[:] = env.data.qpos
    t_raw = []
    for q in qs:
        t = time.perf_counter()
        data.qpos[arm.joint_qpos_indices] = q
        mujoco.mj_kinematics(env.model, data)
        mujoco.mj_collision(env.model, data)
        t_raw.append(time.perf_counter() - t)
    return float(np.median(t_check)) * 1e6, float(np.median(t_raw)) * 1e6


# ---------------------------------------------------------------------------- part a
def run_mbm(args) -> None:
    """MotionBenchMaker problems: ours vs OMPL RRT-Connect on the same checker."""
    use_ompl = ompl_available() and not args.no_ompl
    print(
        f"== MotionBenchMaker Panda ({args.mbm_root}); timeout {args.timeout} s; OMPL: {use_ompl}"
    )
    all_ours, all_ompl, pairs, search_pairs = [], [], [], []
    costs = []
    for scenario in args.scenarios:
        folder = args.mbm_root / f"{scenario}_panda"
        requests = sorted(folder.glob("request*.yaml"))[: args.problems]
        if not requests:
            print(f"-- {scenario}: no request*.yaml in {folder}")
            continue
        ours_t, ours_len, ompl_t, ompl_len = [], [], [], []
        ours_ok = ompl_ok = invalid = cert_fail = 0
        checks, queries, search_t, phases = [], [], [], []
        for k, req in enumerate(tqdm(requests, desc=scenario, **PROGRESS)):
            env = mbm_env(folder / req.name.replace("request", "scene"))
            arm = create_franka_arm(env, with_ik="none")
            start, goal = mbm_request(req)
            arm.set_joint_positions(arm.clip_to_limits(start))
            ctx = planning_context(arm)
            ctx.sync()
            if not (ctx.checker.is_valid(arm.get_joint_positions()) and ctx.checker.is_valid(goal)):
                invalid += 1
                continue
            if not arm.within_limits(goal):
                invalid += 1
                continue
            if k == 0:
                costs.append(check_cost(env, arm))
            r = arm.plan_to_configuration(goal, timeout=args.timeout, seed=k, **args.options)
            ours_t.append(r.planning_time)
            ours_ok += r.success
            if r.success:
                ours_len.append(r.path_length)
            elif r.status.name == "CERTIFICATION_FAILED":
                cert_fail += 1
            checks.append(r.collision_checks)
            queries.append(r.stats.get("clearance_queries", 0.0))
            if r.success:
                search_t.append(r.stats["search_time"])
                phases.append(
                    [r.stats[k] for k in ("search_time", "smoothing_time", "validation_time")]
                )
            if use_ompl:
                ok, dt, length, _ = ompl_rrt_connect(
                    ctx.space,
                    ctx.checker.is_valid,
                    ctx.lever_arms,
                    arm.get_joint_positions(),
                    goal,
                    args.timeout,
                )
                ompl_t.append(dt)
                ompl_ok += ok
                if ok:
                    ompl_len.append(length)
                pairs.append((r.planning_time, dt))
                if r.success:
                    search_pairs.append((r.stats["search_time"], dt))
            if args.verbose:
                tqdm.write(f"  {scenario}/{req.stem}: {r}")
        n_valid = len(requests) - invalid
        print(f"-- {scenario}: {len(requests)} problems, {n_valid} valid under our geometry")
        print("   " + _summary("ours", ours_t, ours_ok, n_valid, ours_len))
        if checks:
            print(
                f"   ours: collision checks median {np.median(checks):.0f}, certificate "
                f"samples median {np.median(queries):.0f}, certification failures {cert_fail}, "
                f"search phase only (solved) median "
                f"{np.median(search_t) * 1e3 if search_t else float('nan'):.1f} ms"
            )
        if phases:
            ph = 1e3 * np.median(np.array(phases), axis=0)
            print(
                f"   ours (solved) medians: search {ph[0]:.1f} ms, smoothing {ph[1]:.1f} ms, "
                f"certifying the final path {ph[2]:.1f} ms"
            )
        if use_ompl:
            print("   " + _summary("OMPL RRT-Connect", ompl_t, ompl_ok, n_valid, ompl_len))
        all_ours += ours_t
        all_ompl += ompl_t
    if costs:
        c = np.array(costs)
        print(
            f"collision check cost: CollisionChecker.is_valid median {np.median(c[:, 0]):.1f} µs, "
            f"raw mj_kinematics+mj_collision {np.median(c[:, 1]):.1f} µs"
        )
    if use_ompl and pairs:
        p = np.array(pairs)
        print(
            f"ratio ours/OMPL of median planning times: "
            f"{np.median(p[:, 0]) / np.median(p[:, 1]):.3f} "
            f"(target <= 0.333); per-problem ratio median {np.median(p[:, 0] / p[:, 1]):.3f}"
        )
        if search_pairs:
            sp = np.array(search_pairs)
            print(
                "ratio of our search phase alone (tree search to a lazily checked path, before "
                f"smoothing and certification) to OMPL: "
                f"{np.median(sp[:, 0]) / np.median(sp[:, 1]):.3f}"
            )


# ---------------------------------------------------------------------------- part b
def worktop_env() -> Environment:
    """Menagerie Panda scene with a worktop and catalog objects on it."""
    from mj_manipulator.world.objects import add_object_to_spec

    spec = mujoco.MjSpec.from_file(str(menagerie_file("franka_emika_panda", "scene.xml")))
    add_franka_ee_site(spec)
    add_franka_finger_exclude(spec)
    top = np.eye(4)
    top[:3, 3] = [0.55, 0.0, 0.16]
    add_object_to_spec(spec, "worktop", "worktop_0", top)
    placements = [
        ("can", [0.45, 0.18]),
        ("can", [0.62, -0.2]),
        ("cracker_box", [0.7, 0.12]),
        ("sugar_box", [0.5, -0.05]),
        ("spam_can", [0.38, -0.22]),
    ]
    for k, (kind, (x, y)) in enumerate(placements):
        T = np.eye(4)
        T[:3, 3] = [x, y, 0.2]
        add_object_to_spec(spec, kind, f"{kind}_{k}", T)
    env = Environment(spec)
    env.data.qpos[:7] = PANDA_READY
    env.data.qpos[7:9] = 0.04
    mujoco.mj_forward(env.model, env.data)
    return env


def worktop_problems(arm, n: int, seed: int):
    """Random EE poses 8-30 cm above the worktop (hand pointing down, random yaw) with a
    collision-free IK solution; returns [(pose, q_goal)]."""
    ctx = planning_context(arm)
    ctx.sync()
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        yaw = rng.uniform(-np.pi, np.pi)
        T = np.eye(4)
        T[:3, :3] = np.array(
            [[np.cos(yaw), np.sin(yaw), 0.0], [np.sin(yaw), -np.cos(yaw), 0.0], [0.0, 0.0, -1.0]]
        )
        T[:3, 3] = [rng.uniform(0.35, 0.75), rng.uniform(-0.3, 0.3), rng.uniform(0.33, 0.55)]
        sols = [q for q in arm.inverse_kinematics(T, PANDA_READY) if ctx.checker.is_valid(q)]
        if sols:
            out.append((T, sols[0]))
    return out


def run_worktop(args) -> None:
    """plan_to_configuration and plan_to_pose on the Franka above a worktop with objects."""
    env = worktop_env()
    arm = create_franka_arm(env)
    cost = check_cost(env, arm)
    problems = worktop_problems(arm, args.worktop_problems, seed=1)
    print(f"== worktop: {len(problems)} problems from the ready pose; options {args.options}")
    print(f"collision check cost: is_valid {cost[0]:.1f} µs, raw {cost[1]:.1f} µs")
    for name in ("plan_to_configuration", "plan_to_pose"):
        times, lengths, ok = [], [], 0
        for k, (T, q) in enumerate(tqdm(problems, desc=name, **PROGRESS)):
            arm.set_joint_positions(PANDA_READY)
            if name == "plan_to_configuration":
                r = arm.plan_to_configuration(q, seed=k, **args.options)
            else:
                r = arm.plan_to_pose(T, seed=k, **args.options)
            times.append(r.planning_time)
            ok += r.success
            if r.success:
                lengths.append(r.path_length)
            if args.verbose:
                tqdm.write(f"  {name} #{k}: {r}")
        target = 30.0 if name == "plan_to_configuration" else 50.0
        earlier = 260.0 if name == "plan_to_configuration" else 390.0
        print("   " + _summary(name, times, ok, len(problems), lengths))
        med = float(np.median(times)) * 1e3
        print(
            f"   {name}: median / target = {med / target:.2f} (target {target:.0f} ms), "
            f"speed-up vs earlier system ({earlier:.0f} ms) = {earlier / med:.1f}x"
        )


def main(argv: list[str] | None = None) -> int:
    """Entry point (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a small subset of every part")
    parser.add_argument("--scenarios", nargs="+", default=list(SCENARIOS), choices=SCENARIOS)
    parser.add_argument("--problems", type=int, default=100, help="MBM problems per scenario")
    parser.add_argument("--worktop-problems", type=int, default=20)
    parser.add_argument("--timeout", type=float, default=1.0, help="MBM timeout per plan (s)")
    parser.add_argument("--no-ompl", action="store_true")
    parser.add_argument("--skip-mbm", action="store_true")
    parser.add_argument("--skip-worktop", action="store_true")
    parser.add_argument("--step-size", type=float, default=None, help="override step_size")
    parser.add_argument("--verbose", action="store_true")
    parser.add_argument(
        "--mbm-root",
        type=Path,
        default=None,
        help=f"MotionBenchMaker Panda folder (default: ${MBM_ROOT_VARIABLE})",
    )
    args = parser.parse_args(argv)
    if args.mbm_root is None and os.environ.get(MBM_ROOT_VARIABLE):
        args.mbm_root = Path(os.environ[MBM_ROOT_VARIABLE])
    if not args.skip_mbm:
        if args.mbm_root is None:
            parser.error(
                f"part a needs the MBM folder: --mbm-root, ${MBM_ROOT_VARIABLE} or --skip-mbm"
            )
        if not args.mbm_root.is_dir():
            parser.error(f"no MBM folder at {args.mbm_root}")
    if args.quick:
        args.problems = min(args.problems, 6)
        args.worktop_problems = min(args.worktop_problems, 6)
    args.options = {} if args.step_size is None else {"step_size": args.step_size}
    if not args.skip_mbm:
        run_mbm(args)
    if not args.skip_worktop:
        run_worktop(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Benchmark CollisionChecker.is_valid against raw mj_kinematics + mj_collision.

Scenes: the bare Menagerie Panda scene, and the Panda with a table and cans resting on it
(settled by physics, so environment-environment contacts exist at every check). For each,
random joint configurations are split into collision-free and colliding sets; every set is
timed call by call, alternating checker and raw MuJoCo on the same configuration, and
summarised by medians, so load from other jobs hits both alike. Each set has two rows:
``is_valid`` (the public query, which checks its argument) and ``is_valid_unchecked`` (the
planner's inner path).

    MENAGERIE_ROOT=/path/to/menagerie uv run python scripts/bench_collision.py
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time

import fcl
import mujoco
import numpy as np
from tqdm import tqdm

from mj_manipulator.collision.checker import CollisionChecker
from mj_manipulator.collision.continuous import ContinuousCollisionChecker, fcl_geometry
from mj_manipulator.collision.grasp_manager import GraspManager
from mj_manipulator.world.menagerie import menagerie_scene

#: Progress bars go to stderr and switch themselves off when it is not a terminal.
PROGRESS = {"file": sys.stderr, "disable": None, "leave": False}

JOINTS = [f"joint{i}" for i in range(1, 8)]


def build_model(with_table: bool) -> mujoco.MjModel:
    """The Menagerie Panda scene, optionally with a table and five cylinder cans."""
    spec = mujoco.MjSpec.from_file(str(menagerie_scene("franka_emika_panda")))
    spec.body("hand").add_site(name="grasp_site", pos=[0.0, 0.0, 0.1034])
    spec.add_exclude(bodyname1="left_finger", bodyname2="right_finger")
    if with_table:
        table = spec.worldbody.add_body(name="table", pos=[0.55, 0.0, 0.2])
        table.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.25, 0.4, 0.2])
        for i in range(5):
            can = spec.worldbody.add_body(name=f"can_{i}", pos=[0.4 + 0.08 * i, 0.2, 0.46])
            can.add_freejoint()
            can.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.03, 0.06], mass=0.3)
    return spec.compile()


def home_data(model: mujoco.MjModel) -> mujoco.MjData:
    """Data at the home keyframe with free objects settled for one simulated second."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    for _ in range(500):
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    return data


def sample_configs(checker: CollisionChecker, rng, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(free, colliding) configurations drawn near home, n of each at most."""
    lo = checker.model.jnt_range[:7, 0]
    hi = checker.model.jnt_range[:7, 1]
    home = checker.live_data.qpos[:7]
    free, hit = [], []
    while len(free) < n or len(hit) < n:
        q = np.clip(home + rng.normal(0.0, 0.9, 7), lo, hi)
        (free if checker.is_valid(q) else hit).append(q)
    return np.array(free[:n]), np.array(hit[:n])


def time_per_call(fn, qs: np.ndarray, repeats: int) -> float:
    """Mean seconds per call of fn(q) over ``repeats`` passes through ``qs``."""
    start = time.perf_counter()
    for _ in range(repeats):
        for q in qs:
            fn(q)
    return (time.perf_counter() - start) / (repeats * len(qs))


def interleaved(fn_a, fn_b, qs: np.ndarray, repeats: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-call µs of two functions called back to back on the same q (robust to load spikes).

    The order alternates from one configuration to the next (a-b, b-a, ...): the second call
    on a configuration finds the model's collision data warm in the cache and runs up to
    4 µs faster (measured), which would otherwise always favour the same side.
    """
    clock = time.perf_counter_ns
    a, b = [], []
    first = True
    for _ in range(repeats):
        for q in qs:
            if first:
                t0 = clock()
                fn_a(q)
                t1 = clock()
                fn_b(q)
                t2 = clock()
                a.append(t1 - t0)
                b.append(t2 - t1)
            else:
                t0 = clock()
                fn_b(q)
                t1 = clock()
                fn_a(q)
                t2 = clock()
                b.append(t1 - t0)
                a.append(t2 - t1)
            first = not first
    return np.array(a) * 1e-3, np.array(b) * 1e-3


def bench_scene(name: str, model: mujoco.MjModel, rng, n: int, blocks: int) -> None:
    data = home_data(model)
    checker = CollisionChecker(model, data, JOINTS, grasp_manager=GraspManager(model, data))
    raw = mujoco.MjData(model)
    raw.qpos[:] = data.qpos
    arm_qpos = model.jnt_qposadr[[model.joint(j).id for j in JOINTS]]

    def raw_check(q):
        raw.qpos[arm_qpos] = q
        mujoco.mj_kinematics(model, raw)
        mujoco.mj_collision(model, raw)

    free, hit = sample_configs(checker, rng, n)
    print(f"\n{name}: ngeom={model.ngeom}, resting contacts at home={data.ncon}")
    print(f"{'set':<10}{'is_valid µs':>13}{'raw µs':>9}{'ratio':>8}{'p25 ratio':>11}{'ncon':>7}")
    for label, qs in (("free", free), ("colliding", hit)):
        ncon = np.mean([(raw_check(q), raw.ncon)[1] for q in qs])
        for check in (checker.is_valid, checker.is_valid_unchecked):
            ours, theirs = interleaved(check, raw_check, qs, blocks)
            a, b = np.median(ours), np.median(theirs)
            low = np.percentile(ours, 25) / np.percentile(theirs, 25)
            tag = label if check == checker.is_valid else "  unchecked"
            print(f"{tag:<10}{a:>13.1f}{b:>9.1f}{a / b:>8.2f}{low:>11.2f}{ncon:>7.1f}")
    clear = []
    for q in free:
        start = time.perf_counter_ns()
        checker.clearance(q, 0.05)
        clear.append((time.perf_counter_ns() - start) * 1e-3)
    print(f"clearance(q, 0.05) on free configs: median {np.median(clear):.0f} µs")
    snap = [time_per_call(lambda q: checker.snapshot(), free[:5], 1) for _ in range(3)]
    print(f"snapshot(): {np.median(snap) * 1e3:.2f} ms")


def bench_continuous(model: mujoco.MjModel, rng, segments: int) -> None:
    data = home_data(model)
    checker = CollisionChecker(model, data, JOINTS)
    ccd = ContinuousCollisionChecker(checker)
    free, _ = sample_configs(checker, rng, 4 * segments)
    home = data.qpos[:7].copy()
    pairs = []
    for q in free:  # short free segments from home, ~0.2 rad long
        q_end = home + 0.2 * (q - home) / np.linalg.norm(q - home)
        if checker.is_valid(q_end):
            pairs.append((home, q_end))
        if len(pairs) == segments:
            break
    start = time.perf_counter()
    samples = tests = certified = 0
    for q0, q1 in pairs:
        result = ccd.check_segment(q0, q1)
        samples += result.samples
        tests += result.fcl_tests
        certified += result.certified
    per_segment = (time.perf_counter() - start) / len(pairs)
    discrete = time_per_call(checker.is_valid, np.array([p[1] for p in pairs]), 20)
    n = len(pairs)
    print(
        f"\npython-fcl certificate, {n} collision-free 0.2-rad segments from home "
        f"({certified} certified): {per_segment * 1e3:.1f} ms per segment "
        f"({samples / n:.0f} poses, {tests / n:.0f} fcl.collide calls) "
        f"= {per_segment / discrete:.0f} discrete MuJoCo checks ({discrete * 1e6:.1f} µs each)"
    )


def fcl_ccd_segment(checker, objects, q0, q1, request, pieces: int) -> bool:
    """True when fcl.continuousCollide (linear motion between sampled poses) finds a hit."""
    g1, g2, _ = checker.distance_pairs()
    poses = []
    for s in np.linspace(0.0, 1.0, pieces + 1):
        data = checker.forward(q0 + s * (q1 - q0))
        poses.append((data.geom_xpos.copy(), data.geom_xmat.copy()))

    def transform(pos, mat, g, center):
        R = mat[g].reshape(3, 3)
        return fcl.Transform(R, pos[g] + R @ center)

    for (pos0, mat0), (pos1, mat1) in itertools.pairwise(poses):
        for a, b in zip(g1, g2, strict=True):
            (oa, ca), (ob, cb) = objects[a], objects[b]
            oa.setTransform(transform(pos0, mat0, a, ca))
            ob.setTransform(transform(pos0, mat0, b, cb))
            result = fcl.ContinuousCollisionResult()
            fcl.continuousCollide(
                oa, transform(pos1, mat1, a, ca), ob, transform(pos1, mat1, b, cb), request, result
            )
            if result.is_collide:
                return True
    return False


def ccd_shape(model: mujoco.MjModel, g: int) -> tuple[fcl.CollisionGeometry, np.ndarray]:
    """FCL shape and its centre in the geom frame, for continuousCollide.

    Planes become a 200 m x 200 m x 1 m slab under z = 0: libccd segfaults on halfspaces.
    """
    if int(model.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_PLANE):
        return fcl.Box(200.0, 200.0, 1.0), np.array([0.0, 0.0, -0.5])
    return fcl_geometry(model, g), np.zeros(3)


def compare_with_fcl_ccd(model: mujoco.MjModel, rng, segments: int, pieces: int = 8) -> None:
    """Reliability of fcl.continuousCollide vs the certificate, against dense MuJoCo sampling."""
    data = home_data(model)
    checker = CollisionChecker(model, data, JOINTS)
    ccd = ContinuousCollisionChecker(checker)
    g1, g2, _ = checker.distance_pairs()
    objects = {}
    for g in {*g1, *g2}:
        shape, center = ccd_shape(model, int(g))
        objects[int(g)] = (fcl.CollisionObject(shape), center)
    solvers = {"libccd": fcl.GJKSolverType.GST_LIBCCD, "indep": fcl.GJKSolverType.GST_INDEP}
    requests = {
        name: fcl.ContinuousCollisionRequest(
            num_max_iterations=100,
            toc_err=1e-4,
            ccd_motion_type=fcl.CCDMotionType.CCDM_LINEAR,
            gjk_solver_type=solver,
            ccd_solver_type=fcl.CCDSolverType.CCDC_CONSERVATIVE_ADVANCEMENT,
        )
        for name, solver in solvers.items()
    }
    home = data.qpos[:7].copy()
    lo, hi = model.jnt_range[:7, 0], model.jnt_range[:7, 1]
    tally = {name: [0, 0, 0.0] for name in [*requests, "certificate"]}  # misses, false, time
    colliding = done = 0
    bar = tqdm(total=segments, desc="CCD segments", unit="segment", **PROGRESS)
    while done < segments:
        q0 = np.clip(home + rng.normal(0.0, 0.5, 7), lo, hi)
        if not checker.is_valid(q0):
            continue
        q1 = np.clip(q0 + rng.normal(0.0, 0.4, 7), lo, hi)
        truth = any(not checker.is_valid(q0 + s * (q1 - q0)) for s in np.linspace(0.0, 1.0, 1001))
        colliding += truth
        done += 1
        bar.update()
        for name, request in requests.items():
            start = time.perf_counter()
            hit = fcl_ccd_segment(checker, objects, q0, q1, request, pieces)
            tally[name][2] += time.perf_counter() - start
            tally[name][0] += truth and not hit
            tally[name][1] += hit and not truth
        start = time.perf_counter()
        flagged = not ccd.check_segment(q0, q1).certified
        tally["certificate"][2] += time.perf_counter() - start
        tally["certificate"][0] += truth and not flagged
        tally["certificate"][1] += flagged and not truth
    bar.close()
    print(
        f"\n{segments} random segments ({colliding} colliding per 1001-sample MuJoCo check); "
        f"fcl.continuousCollide on {pieces} linear pieces per segment vs the certificate:"
    )
    for name, (misses, false, seconds) in tally.items():
        print(
            f"  {name:<12} missed collisions {misses:3d}   flagged free segments {false:3d}   "
            f"{seconds / segments * 1e3:7.1f} ms per segment"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--configs", type=int, default=200, help="configurations per set")
    parser.add_argument("--blocks", type=int, default=10, help="timed passes over the configs")
    parser.add_argument("--segments", type=int, default=20, help="segments for the FCL check")
    parser.add_argument("--compare", type=int, default=30, help="segments for the CCD comparison")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    bench_scene("Panda scene", build_model(False), rng, args.configs, args.blocks)
    table_model = build_model(True)
    bench_scene("Panda + table + 5 cans", table_model, rng, args.configs, args.blocks)
    if args.segments > 0:
        bench_continuous(table_model, rng, args.segments)
    if args.compare > 0:
        compare_with_fcl_ccd(table_model, rng, args.compare)


if __name__ == "__main__":
    main()

"""Measurements of the built-in robot models (prints medians and shares; asserts nothing).

For each built-in robot: build + compile time of the bare model and of the scene (median of
``--repeats``), analytic IK on ``--ik-poses`` random in-limit poses (share solved, worst FK
error of the returned solutions, median solve time), tracking of retimed motions in a
physics ``SimContext`` (RMS and max joint error over ``--seeds`` motions, median), and a
grasp of a 0.35 kg can followed by a 20 cm lift at full speed. With the Menagerie available
(``MENAGERIE_ROOT``) it also compares forward kinematics at ``--fk-configs`` random
configurations and, per link, how the collision primitives cover the Menagerie meshes:
share of mesh vertices inside or within 5 mm, share strictly inside, excess volume.

    uv run python scripts/bench_builtin_models.py
    uv run python scripts/bench_builtin_models.py --repeats 5 --ik-poses 100 --seeds 1
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import mujoco
import numpy as np

from mj_manipulator.arms.franka import (
    add_franka_ee_site,
    add_franka_finger_exclude,
    add_franka_gravcomp,
    add_franka_pad_friction,
    create_franka_arm,
    fix_franka_grip_force,
)
from mj_manipulator.arms.iiwa14 import add_iiwa14_gravcomp, create_iiwa14_arm
from mj_manipulator.arms.ur5e import add_ur5e_gravcomp, create_ur5e_arm
from mj_manipulator.collision.grasp_manager import GraspManager
from mj_manipulator.core.transforms import rotation_log
from mj_manipulator.execution.sim_context import SimContext
from mj_manipulator.grippers._robotiq_2f85_trajectory import (
    ROBOTIQ_2F85_TRAJECTORY,
    ROBOTIQ_2F85_TRAJECTORY_JOINTS,
)
from mj_manipulator.grippers.base import stiffen_finger_contacts
from mj_manipulator.grippers.franka import FRANKA_FINGER_LENGTH, FrankaGripper
from mj_manipulator.grippers.robotiq import (
    ROBOTIQ_2F85_FINGER_LENGTH,
    RobotiqGripper,
    fix_robotiq_grip_force,
)
from mj_manipulator.world.environment import Environment
from mj_manipulator.world.menagerie import MenagerieNotFoundError, menagerie_file
from mj_manipulator.world.models import (
    BUILTIN_2F85_TRAJECTORY,
    BUILTIN_2F85_TRAJECTORY_JOINTS,
    attach_builtin_2f85,
    builtin_model_names,
    builtin_model_spec,
    builtin_scene_spec,
)
from mj_manipulator.world.models.envelope import collidable_mesh_spec, compare_body, compare_posed

#: robot -> (Menagerie file, compared bodies, mesh group of the reference envelope)
MENAGERIE = {
    "franka_emika_panda": ("panda.xml", ("link7", "hand"), 3),
    "kuka_iiwa_14": ("iiwa14.xml", ("link7",), 2),
    "universal_robots_ur5e": ("ur5e.xml", ("wrist_3_link",), 2),
}
ARMS = tuple(MENAGERIE)
CAN_RADIUS, CAN_HALF_HEIGHT, CAN_MASS = 0.033, 0.0615, 0.35
GRIPPER = "gripper/"


def median_ms(fn, repeats: int) -> float:
    """Median wall time of ``fn()`` in milliseconds."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def reference(name: str) -> mujoco.MjSpec | None:
    """The Menagerie spec of ``name``, or None when the Menagerie is unavailable."""
    filename = MENAGERIE[name][0] if name in MENAGERIE else "2f85.xml"
    try:
        return mujoco.MjSpec.from_file(str(menagerie_file(name, filename)))
    except MenagerieNotFoundError:
        return None


# ------------------------------------------------------------------------- robots
def _add_can(spec: mujoco.MjSpec) -> None:
    can = spec.worldbody.add_body(name="can", pos=[2.0, 0.0, 0.4])
    can.add_freejoint(name="can_free")
    can.add_geom(
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[CAN_RADIUS, CAN_HALF_HEIGHT, 0.0],
        mass=CAN_MASS,
        friction=[1.5, 0.05, 0.001],
    )
    spec.worldbody.add_body(name="pedestal", pos=[2.0, 0.0, 0.0]).add_geom(
        type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.05, 0.05, 0.1]
    )


def build(name: str):
    """(env, arm, grasp manager, finger length) set up like the bundled demos."""
    spec = builtin_scene_spec(name)
    if name == "franka_emika_panda":
        add_franka_ee_site(spec)
        add_franka_gravcomp(spec)
        add_franka_finger_exclude(spec)
        add_franka_pad_friction(spec)
        stiffen_finger_contacts(spec, ["left_finger", "right_finger"])
        spec.option.timestep = 0.001
        site = None
    else:
        site = attach_builtin_2f85(spec, "attachment_site", prefix=GRIPPER)
        (add_iiwa14_gravcomp if name == "kuka_iiwa_14" else add_ur5e_gravcomp)(spec)
    _add_can(spec)
    env = Environment(spec)
    gm = GraspManager(env.model, env.data)
    if site is None:
        fix_franka_grip_force(env.model)
        gripper = FrankaGripper(env.model, env.data, arm_name="franka")
        arm = create_franka_arm(env, gripper=gripper, grasp_manager=gm)
        home, finger = env.model.key("home").qpos[:7], FRANKA_FINGER_LENGTH
    else:
        fix_robotiq_grip_force(env.model, prefix=GRIPPER)
        gripper = RobotiqGripper(
            env.model, env.data, prefix=GRIPPER, trajectory=BUILTIN_2F85_TRAJECTORY,
            trajectory_joints=BUILTIN_2F85_TRAJECTORY_JOINTS,
        )  # fmt: skip
        factory = create_iiwa14_arm if name == "kuka_iiwa_14" else create_ur5e_arm
        arm = factory(env, ee_site=site, gripper=gripper, grasp_manager=gm)
        home = (
            [0.0, 0.6, 0.0, -1.4, 0.0, 1.1, 0.0]
            if name == "kuka_iiwa_14"
            else [-1.5708, -1.9, 1.9, -1.5708, -1.5708, 0.0]
        )
        finger = ROBOTIQ_2F85_FINGER_LENGTH
    teleport(env, arm, np.asarray(home, dtype=float))
    return env, arm, gm, finger


def teleport(env: Environment, arm, q: np.ndarray) -> None:
    """Arm to ``q`` with matching servo targets, gripper open, everything at rest."""
    arm.set_joint_positions(q)
    env.data.ctrl[arm.actuator_ids] = q
    env.data.qvel[:] = 0.0
    if arm.gripper is not None:
        arm.gripper.set_kinematic_position(0.0)
    mujoco.mj_forward(env.model, env.data)


# ------------------------------------------------------------------------- measurements
def fk_error(name: str, n: int) -> tuple[float, float] | None:
    """Worst position (m) and rotation (rad) difference to the Menagerie model."""
    ref_spec = reference(name)
    if ref_spec is None:
        return None
    ref, mine = ref_spec.compile(), builtin_model_spec(name).compile()
    bodies = MENAGERIE[name][1]
    d_ref, d_mine = mujoco.MjData(ref), mujoco.MjData(mine)
    worst_p = worst_r = 0.0
    for q in np.random.default_rng(0).uniform(*ref.jnt_range.T, size=(n, ref.njnt)):
        d_ref.qpos[:] = d_mine.qpos[:] = q
        mujoco.mj_kinematics(ref, d_ref)
        mujoco.mj_kinematics(mine, d_mine)
        for b in bodies:
            i, j = ref.body(b).id, mine.body(b).id
            worst_p = max(worst_p, float(np.abs(d_ref.xpos[i] - d_mine.xpos[j]).max()))
            R = d_ref.xmat[i].reshape(3, 3).T @ d_mine.xmat[j].reshape(3, 3)
            worst_r = max(worst_r, float(np.linalg.norm(rotation_log(R))))
    return worst_p, worst_r


def ik_stats(name: str, n: int) -> tuple[float, float, float]:
    """(share solved, worst FK error of the solutions in m, median solve time in ms)."""
    spec = builtin_scene_spec(name)
    if name == "franka_emika_panda":
        add_franka_ee_site(spec)
        arm = create_franka_arm(Environment(spec))
    else:
        arm = (create_iiwa14_arm if name == "kuka_iiwa_14" else create_ur5e_arm)(Environment(spec))
    lo, hi = arm.get_joint_limits()
    solved, worst, times = 0, 0.0, []
    for q in np.random.default_rng(7).uniform(lo, hi, size=(n, arm.dof)):
        target = arm.forward_kinematics(q)
        t0 = time.perf_counter()
        solutions = arm.ik_solver.solve_valid(target)
        times.append(time.perf_counter() - t0)
        solved += bool(solutions)
        for s in solutions[:4]:
            worst = max(
                worst, float(np.linalg.norm(arm.forward_kinematics(s)[:3, 3] - target[:3, 3]))
            )
    return solved / n, worst, 1e3 * statistics.median(times)


def tracking(name: str, seed: int) -> tuple[float, float]:
    """RMS and max joint tracking error (deg) of a retimed home -> random -> home motion."""
    env, arm, gm, _ = build(name)
    q0 = arm.get_joint_positions()
    lo, hi = arm.get_joint_limits()
    goal = np.clip(q0 + np.random.default_rng(seed).uniform(-0.6, 0.6, arm.dof), lo + 0.1, hi - 0.1)
    errors: list[np.ndarray] = []
    measured = [q0.copy()]

    def log(ctx: SimContext) -> None:
        target, _ = ctx.get_target(arm.name)
        errors.append(target - measured[0])
        measured[0] = arm.get_joint_positions()

    with SimContext(env.model, env.data, {arm.name: arm}, physics=True, grasp_manager=gm) as ctx:
        ctx.add_tick_hook(log)
        ctx.execute(arm.retime(np.array([q0, goal, q0])))
    err = np.degrees(np.asarray(errors))
    return float(np.sqrt(np.mean(err**2))), float(np.abs(err).max())


def grasp_and_lift(name: str) -> tuple[bool, float, bool]:
    """(grasped, can rise in m, still held) for a 20 cm lift at full speed."""
    env, arm, gm, finger = build(name)
    q = arm.get_joint_positions()
    T = arm.forward_kinematics(q)
    x = T[:3, 0] - T[2, 0] * np.array([0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    down = np.array([0.0, 0.0, -1.0])
    T[:3, :3] = np.column_stack([x, np.cross(down, x), down])
    T[2, 3] -= 0.2 if name == "franka_emika_panda" else 0.0
    teleport(env, arm, arm.inverse_kinematics(T, q)[0])
    pose = arm.get_ee_pose()
    centre = pose[:3, 3] + pose[:3, 2] * (finger + CAN_HALF_HEIGHT - 0.02)
    model, data = env.model, env.data
    model.body_pos[model.body("pedestal").id] = [*centre[:2], centre[2] - CAN_HALF_HEIGHT - 0.1005]
    adr = model.jnt_qposadr[model.joint("can_free").id]
    data.qpos[adr : adr + 7] = [*centre, 1.0, 0.0, 0.0, 0.0]
    mujoco.mj_forward(model, data)
    can = model.body("can").id
    with SimContext(model, data, {arm.name: arm}, physics=True, grasp_manager=gm) as ctx:
        grasped = ctx.arm(arm.name).grasp("can") == "can"
        z0 = float(data.xpos[can][2])
        q = arm.get_joint_positions()
        up = arm.forward_kinematics(q)
        up[2, 3] += 0.2
        ctx.execute(arm.retime(np.array([q, arm.inverse_kinematics(up, q)[0]])))
        ctx.advance(0.5)
        return grasped, float(data.xpos[can][2]) - z0, bool(arm.gripper.is_holding("can"))


def coverage(name: str) -> list | None:
    """Per-link envelope comparison with the Menagerie meshes (None without the Menagerie)."""
    ref_spec = reference(name)
    if ref_spec is None:
        return None
    group = MENAGERIE[name][2]
    ref = collidable_mesh_spec(ref_spec, (group,)).compile()
    mine = builtin_model_spec(name).compile()
    links = [mine.body(b).name for b in range(1, mine.nbody)]
    return [compare_body(ref, mine, link, reference_groups=(group,)) for link in links]


def gripper_coverage() -> list | None:
    """The gripper's housing and fingers against the Menagerie 2F-85, open, half, closed."""
    ref_spec = reference("robotiq_2f85")
    if ref_spec is None:
        return None
    ref = collidable_mesh_spec(ref_spec, (3,)).compile()
    mine = builtin_model_spec("robotiq_2f85").compile()
    d_ref, d_mine = mujoco.MjData(ref), mujoco.MjData(mine)
    real = ("driver", "coupler", "spring_link", "follower")
    groups = [("housing", ["base_mount", "base"], ["base_mount", "base"])] + [
        (
            f"{s} finger",
            [f"{s}_{p}" for p in real],
            [f"{s}_{p}" for p in ("driver", "follower", "pad")],
        )
        for s in ("left", "right")
    ]
    out = []
    for fraction in (0.0, 0.5, 1.0):
        for model, data, table, joints in (
            (ref, d_ref, ROBOTIQ_2F85_TRAJECTORY, ROBOTIQ_2F85_TRAJECTORY_JOINTS),
            (mine, d_mine, BUILTIN_2F85_TRAJECTORY, BUILTIN_2F85_TRAJECTORY_JOINTS),
        ):
            for i, joint in enumerate(joints):
                q = np.interp(fraction, table[:, 0], table[:, 1 + i])
                data.qpos[model.jnt_qposadr[model.joint(joint).id]] = q
            mujoco.mj_kinematics(model, data)
        for label, ref_bodies, my_bodies in groups:
            result = compare_posed(
                (ref, d_ref),
                (mine, d_mine),
                ref_bodies,
                my_bodies,
                label=f"{label} {fraction:.0%} closed",
                reference_groups=(3,),
            )
            out.append(result)
    return out


# ------------------------------------------------------------------------- main
def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--ik-poses", type=int, default=500)
    parser.add_argument("--fk-configs", type=int, default=1000)
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args(argv)

    print(f"build + compile, median of {args.repeats} (ms)")
    print(f"  {'model':24s} {'bare':>7s} {'scene':>7s} {'menagerie':>10s}")
    for name in builtin_model_names():
        bare = median_ms(lambda n=name: builtin_model_spec(n).compile(), args.repeats)
        scene = median_ms(lambda n=name: builtin_scene_spec(n).compile(), args.repeats)
        ref = reference(name)
        menagerie = (
            f"{median_ms(lambda r=ref: r.copy().compile(), args.repeats):10.2f}" if ref else "-"
        )
        print(f"  {name:24s} {bare:7.2f} {scene:7.2f} {menagerie:>10s}")

    print(f"\nforward kinematics vs Menagerie, worst of {args.fk_configs} configurations")
    for name in ARMS:
        err = fk_error(name, args.fk_configs)
        text = "Menagerie unavailable" if err is None else f"{err[0]:.2e} m, {err[1]:.2e} rad"
        print(f"  {name:24s} {text}")

    print(f"\nanalytic IK (EAIK) on {args.ik_poses} random in-limit poses")
    for name in ARMS:
        share, worst, ms = ik_stats(name, args.ik_poses)
        print(f"  {name:24s} solved {100 * share:6.2f} %  worst FK error {worst:.1e} m  "
              f"median {ms:.3f} ms")  # fmt: skip

    print(f"\nphysics tracking of retimed motions, median over {args.seeds} seeds (deg)")
    for name in ARMS:
        runs = [tracking(name, seed) for seed in range(args.seeds)]
        rms = statistics.median(r[0] for r in runs)
        peak = statistics.median(r[1] for r in runs)
        print(f"  {name:24s} RMS {rms:.3f}  max {peak:.3f}")

    print(f"\ngrasp a {CAN_MASS} kg can, lift 20 cm at full speed")
    for name in ARMS:
        grasped, rise, held = grasp_and_lift(name)
        print(f"  {name:24s} grasped {grasped}  can rose {100 * rise:.1f} cm  held {held}")

    print("\ncollision primitives vs Menagerie meshes, per link")
    print(f"  {'link':36s} {'verts':>6s} {'<=5mm':>7s} {'inside':>7s} {'excess':>7s}")
    for name in (*ARMS, "robotiq_2f85"):
        results = gripper_coverage() if name == "robotiq_2f85" else coverage(name)
        if results is None:
            print(f"  {name}: Menagerie unavailable")
            continue
        for r in results:
            print(f"  {name[:10] + '/' + r.body:36s} {r.vertices:6d} {100 * r.coverage:6.2f}% "
                  f"{100 * r.inside:6.2f}% {100 * r.excess_ratio:6.1f}%")  # fmt: skip
        mean_excess = statistics.mean(r.excess_ratio for r in results)
        print(
            f"  {name[:10] + ' mean excess':28s} {'':6s} {'':7s} {'':7s} {100 * mean_excess:6.1f}%"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())

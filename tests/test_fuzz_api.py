"""Property-based fuzzing of the public API with NaN, inf, huge, negative, misshapen, wrongly
typed and complex arguments.

Every call must end in a ``TypeError``/``ValueError`` whose message names the argument, or
in a clean failure result (a failed ``ExecutionResult``, ``False``, ``None``), or succeed;
never another exception, a hang, a NaN in ``MjData`` or a joint past its limit. Runs on
real parts: the bundled Franka robot, MuJoCo physics, the Cartesian QP, the planner's
checks, the retimer and a teleop controller, all on one shared robot for speed.
"""

from __future__ import annotations

import contextlib
import logging
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mj_manipulator.collision.checker import CollisionChecker
from mj_manipulator.control.cartesian import CartesianController
from mj_manipulator.control.teleop import TeleopController
from mj_manipulator.core.config import KinematicLimits
from mj_manipulator.core.results import ExecutionResult, ExecutionStatus
from mj_manipulator.execution.sim_context import SimContext
from mj_manipulator.trajectory.retiming_settings import RetimingError
from mj_manipulator.trajectory.trajectory import Trajectory, retime_path

FUZZ = settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    database=None,
)
DOF = 7
LIMIT_SLACK = 5e-3  # physics lets a joint resting on its limit go a hair past it

# ---------------------------------------------------------------------------- strategies
NASTY = st.sampled_from(
    [
        math.nan,
        math.inf,
        -math.inf,
        -1.0,
        0.0,
        1e308,
        -1e308,
        5e-324,
        True,
        "1",
        None,
        1 + 2j,
        [],
        {},
        (1, 2),
        object(),
    ]
)
ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True, width=64)
NAMES = st.one_of(st.sampled_from(["franka", "can_0", "hand", "world", "", "FRANKA"]), NASTY)


def vectors(n: int, near: np.ndarray | None = None):
    """Length-``n`` vectors that are mostly wrong: NaN/inf/huge, misshapen, complex, text."""
    options = [
        st.lists(ANY_FLOAT, min_size=n, max_size=n).map(np.array),
        st.lists(ANY_FLOAT, max_size=n + 3).filter(lambda v: len(v) != n).map(np.array),
        st.lists(st.floats(-1, 1), min_size=n, max_size=n).map(lambda v: np.array(v) + 1j),
        st.lists(st.floats(-1, 1), min_size=n, max_size=n).map(lambda v: np.array(v)[:, None]),
        st.lists(st.text(max_size=2), min_size=n, max_size=n),
        NASTY,
    ]
    if near is not None:  # and some good ones, so valid calls run too
        options.append(
            st.lists(st.floats(-0.05, 0.05), min_size=n, max_size=n).map(lambda d: near + d)
        )
    return st.one_of(*options)


def small_or_nasty(high: float):
    """A sane positive number up to ``high`` or a nasty value."""
    return st.one_of(st.floats(1e-3, high), NASTY, ANY_FLOAT)


def only_nasty_numbers():
    """Numbers that must be refused (non-finite, negative, zero, wrong type)."""
    return st.one_of(
        NASTY.filter(lambda v: not (isinstance(v, float) and 0 < v < 1e300)),
        st.floats(max_value=0.0),
    )


# ---------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def rig():
    """The bundled Franka with a can, in a physics SimContext, plus its controllers."""
    from mj_manipulator.demos.franka_setup import build_franka_robot

    logging.getLogger("mj_manipulator").setLevel(logging.ERROR)
    robot = build_franka_robot({"objects": {"can": 1}}, seed=0, model="builtin")
    arm = robot.arms["franka"]
    env = robot.env
    with SimContext(
        env.model, env.data, robot.arms, physics=True, grasp_manager=robot.grasp_manager
    ) as ctx:
        robot.bind(ctx)
        teleop = TeleopController(arm, ctx)
        yield {
            "robot": robot,
            "arm": arm,
            "env": env,
            "ctx": ctx,
            "home": arm.get_joint_positions(),
            "checker": CollisionChecker.for_arm(arm, robot.grasp_manager),
            "cartesian": CartesianController(arm),
            "teleop": teleop,
        }
        robot.ctx = None
    logging.getLogger("mj_manipulator").setLevel(logging.NOTSET)


def _call(fn, *arg_names):
    """Run ``fn``; a TypeError/ValueError must name one of ``arg_names``. Returns its value."""
    try:
        return fn()
    except (TypeError, ValueError) as exc:
        message = str(exc)
        assert message, f"{type(exc).__name__} without a message"
        if arg_names:
            assert any(name in message for name in arg_names), (
                f"{type(exc).__name__}: {message!r} names none of {arg_names}"
            )
        return None


def _assert_sane(rig):
    """No NaN anywhere in MjData and no arm joint past its limit."""
    env, arm = rig["env"], rig["arm"]
    data = env.data
    for field in ("qpos", "qvel", "ctrl", "qacc"):
        assert np.isfinite(getattr(data, field)).all(), f"non-finite data.{field}"
    lower, upper = arm.get_joint_limits()
    q = arm.get_joint_positions()
    assert np.all(q >= lower - LIMIT_SLACK) and np.all(q <= upper + LIMIT_SLACK), q


def _clean_result(result):
    if isinstance(result, ExecutionResult) and not result.success:
        assert result.status is not ExecutionStatus.SUCCEEDED and result.message


def _rehome(rig):
    """Put the arm back at home at rest (between examples that moved it)."""
    ctx, arm = rig["ctx"], rig["arm"]
    if ctx.is_estopped:
        ctx.clear_estop()
    arm.set_joint_positions(rig["home"])
    ctx.hold()


# ---------------------------------------------------------------------------- Arm
@FUZZ
@given(
    q=vectors(DOF),
    pose=st.one_of(vectors(16).map(np.asarray), NASTY),
    seed=st.one_of(NASTY, st.integers()),
)
def test_arm_entry_points(rig, q, pose, seed):
    arm = rig["arm"]
    _call(lambda: arm.forward_kinematics(q), "q")
    _call(lambda: arm.get_jacobian(q), "q")
    _call(lambda: arm.within_limits(q), "q")
    _call(lambda: arm.clip_to_limits(q), "q")
    _call(lambda: arm.set_joint_positions(q), "q")
    shaped = pose.reshape(4, 4) if isinstance(pose, np.ndarray) and pose.size == 16 else pose
    _call(lambda: arm.inverse_kinematics(shaped, q), "pose", "q_init")
    # Always refused before planning starts (a timeout that is not finite and > 0).
    for timeout in (math.nan, math.inf, -1.0, "2"):
        _call(
            lambda t=timeout: arm.plan_to_configuration(q, timeout=t, seed=seed),
            "q",
            "timeout",
            "seed",
        )
    _assert_sane(rig)
    _rehome(rig)


# ---------------------------------------------------------------------------- CollisionChecker
@FUZZ
@given(
    q=vectors(DOF),
    rows=st.lists(vectors(DOF), max_size=3),
    max_distance=small_or_nasty(0.1),
)
def test_collision_checker_entry_points(rig, q, rows, max_distance):
    checker = rig["checker"]
    valid = _call(lambda: checker.is_valid(q), "q")
    assert valid in (None, True, False)
    _call(lambda: checker.is_valid_batch(rows), "qs")
    _call(lambda: checker.clearance(q, max_distance), "q", "max_distance")
    _call(lambda: checker.get_contacts(q), "q")
    _assert_sane(rig)


# ---------------------------------------------------------------------------- Cartesian control
@FUZZ
@given(
    twist=vectors(6, near=np.zeros(6)),
    dt=small_or_nasty(0.02),
    duration=small_or_nasty(0.05),
    distance=st.one_of(st.none(), small_or_nasty(0.02)),
    frame=st.one_of(st.sampled_from(["world", "hand", "base"]), NASTY),
    q=st.one_of(st.none(), vectors(DOF)),
)
def test_cartesian_controller_entry_points(rig, twist, dt, duration, distance, frame, q):
    controller, arm = rig["cartesian"], rig["arm"]
    lower, upper = arm.get_joint_limits()
    sent = []

    def executor(q_cmd, qd_cmd):
        assert np.isfinite(q_cmd).all() and np.isfinite(qd_cmd).all()
        assert np.all(q_cmd >= lower - 1e-9) and np.all(q_cmd <= upper + 1e-9)
        sent.append(q_cmd)

    _call(lambda: controller.step(twist, dt, frame=frame, q=q), "twist", "dt", "frame", "q")
    _call(
        lambda: controller.move(
            twist,
            dt,
            frame=frame,
            max_distance=distance,
            max_duration=duration,
            executor=executor,
        ),
        "twist",
        "dt",
        "frame",
        "max_distance",
        "max_duration",
    )
    assert len(sent) <= 60
    _assert_sane(rig)


# ---------------------------------------------------------------------------- SimContext
def _trajectories(home):
    positions = st.one_of(
        st.lists(vectors(DOF, near=home), min_size=1, max_size=6),
        NASTY,
    )
    times = st.one_of(
        st.lists(ANY_FLOAT, min_size=1, max_size=6),
        st.just("fast"),
        st.lists(st.floats(0.0, 0.3), min_size=1, max_size=6).map(sorted),
    )
    return st.builds(_Duck, positions, times)


class _Duck:
    """Anything with positions and timestamps, like a Trajectory, built from fuzz."""

    def __init__(self, positions, timestamps):
        self.positions = positions
        self.timestamps = timestamps
        self.entity = "franka"


@FUZZ
@given(data=st.data())
def test_sim_context_entry_points(rig, data):
    ctx, home = rig["ctx"], rig["home"]
    q = data.draw(vectors(DOF, near=home), "q")
    qd = data.draw(st.one_of(st.none(), vectors(DOF, near=np.zeros(DOF))), "qd")
    name = data.draw(NAMES, "name")
    _call(lambda: ctx.set_target(name, q, qd), "q", "qd", "name", "'")
    _call(lambda: ctx.step({name: q}), "targets", "name", "'")
    _call(lambda: ctx.step(q), "targets")
    _call(lambda: ctx.step_cartesian(name, q, qd), "q", "qd", "name", "'")
    _call(lambda: ctx.advance(data.draw(small_or_nasty(0.05), "seconds")), "seconds")
    item = data.draw(st.one_of(_trajectories(home), NASTY), "item")
    timeout = data.draw(st.one_of(st.none(), small_or_nasty(2.0)), "timeout")
    _clean_result(_call(lambda: ctx.execute(item, timeout=timeout), "item", "timeout"))
    _call(lambda: ctx.arm(name), "arm", "'")
    _assert_sane(rig)
    _rehome(rig)


@settings(FUZZ, max_examples=20)
@given(
    timestamps=st.one_of(st.lists(ANY_FLOAT, max_size=5).map(np.array), NASTY),
    positions=st.one_of(st.lists(vectors(DOF), max_size=5), NASTY),
    control_dt=small_or_nasty(0.05),
    deviation=small_or_nasty(0.05),
    path=st.one_of(
        st.lists(
            st.lists(st.floats(-0.3, 0.3), min_size=DOF, max_size=DOF), min_size=1, max_size=3
        ),
        st.lists(vectors(DOF), max_size=3),
        NASTY,
    ),
)
def test_trajectory_and_retiming_entry_points(
    rig, timestamps, positions, control_dt, deviation, path
):
    def build():
        return Trajectory(timestamps, positions, positions, positions)

    _call(build, "timestamps", "positions", "velocities", "accelerations")
    limits = KinematicLimits(np.full(DOF, 1.0), np.full(DOF, 4.0))
    # A RetimingError is retiming's own clean failure (for example a path that fails is_valid).
    with contextlib.suppress(RetimingError):
        _call(
            lambda: retime_path(path, limits, control_dt=control_dt, max_deviation=deviation),
            "path",
            "control_dt",
            "max_deviation",
        )
    with contextlib.suppress(RetimingError):
        _call(lambda: rig["arm"].retime(path, control_dt=control_dt), "path", "control_dt")


# ---------------------------------------------------------------------------- teleop
@FUZZ
@given(
    twist=vectors(6, near=np.zeros(6)),
    pose=st.one_of(vectors(16).map(np.asarray), NASTY),
    frame=st.one_of(st.sampled_from(["world", "hand", "tool"]), NASTY),
    steps=st.integers(1, 5),
)
def test_teleop_controller_entry_points(rig, twist, pose, frame, steps):
    teleop = rig["teleop"]
    if not teleop.is_active:
        teleop.activate()
    shaped = pose.reshape(4, 4) if isinstance(pose, np.ndarray) and pose.size == 16 else pose
    _call(lambda: teleop.set_target_twist(twist, frame=frame), "twist", "frame")
    _call(lambda: teleop.set_target_pose(shaped), "pose")
    _call(lambda: teleop.set_gripper(frame), "closed")
    for _ in range(steps):
        teleop.step()
    teleop.clear_target()
    _assert_sane(rig)


# ---------------------------------------------------------------------------- grasp bookkeeping
@FUZZ
@given(obj=NAMES, arm=NAMES, body=NAMES)
def test_grasp_manager_entry_points(rig, obj, arm, body):
    gm = rig["robot"].grasp_manager
    _call(lambda: gm.mark_grasped(obj, arm), "obj", "arm")
    _call(lambda: gm.attach_object(obj, body), "obj", "body")
    _call(lambda: gm.is_grasped(obj), "obj")
    _call(lambda: gm.mark_released(obj), "obj")
    _call(lambda: gm.detach_object(obj), "obj")
    for held in list(gm.grasped_objects):
        gm.mark_released(held)
    for attached in list(gm.attachments):
        gm.detach_object(attached)
    assert gm.get_holder("can_0") is None


# ---------------------------------------------------------------------------- RobotBase
NOT_A_TARGET = st.one_of(
    NASTY.filter(lambda v: v is not None),
    st.text(max_size=6).filter(lambda t: t not in ("", "can", "can_0")),
)


@FUZZ
@given(target=NOT_A_TARGET, arm=st.one_of(st.none(), NAMES), surface=NAMES)
def test_robot_entry_points(rig, target, arm, surface):
    robot = rig["robot"]
    for call in (
        lambda: robot.pickup(target, arm=arm),
        lambda: robot.place(target, arm=arm),
        lambda: robot.go_home(arm=arm),
    ):
        result = _call(call, "target", "arm", "destination")
        assert result in (None, True, False)
        if result is False:
            assert robot.last_result is not None and robot.last_result.reason
    _call(lambda: robot.holding(arm), "arm")
    _call(lambda: robot.find_objects(target), "target")
    _call(lambda: robot.on_surface(target, surface), "object", "surface", "target")
    _assert_sane(rig)
    _rehome(rig)

"""Trajectory sampling and TOPP-RA retiming: limits, endpoints, deviation, fallbacks, errors."""

from __future__ import annotations

import itertools
import math

import mujoco
import numpy as np
import pytest

from mj_manipulator.core.config import KinematicLimits
from mj_manipulator.trajectory.trajectory import (
    DEFAULT_CONTROL_DT,
    RetimingError,
    Trajectory,
    retime_path,
)

FRANKA_LIKE = KinematicLimits(
    velocity=np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]) / 2,
    acceleration=np.array([15, 7.5, 10, 12.5, 15, 20, 20]) / 2,
)
LIMIT_TOLERANCE = 1e-6  # relative overshoot allowed by the acceptance criteria


def random_polyline(rng: np.random.Generator, dof: int = 7) -> np.ndarray:
    """A random walk of 5-30 waypoints with step sizes between 0.05 and 1.5 rad."""
    count = int(rng.integers(5, 31))
    scale = float(np.exp(rng.uniform(np.log(0.02), np.log(0.6))))
    return np.cumsum(rng.normal(scale=scale, size=(count, dof)), axis=0)


def measured_ratios(traj: Trajectory, limits: KinematicLimits) -> tuple[float, float]:
    """Velocity and acceleration ratios to the limits, analytic and finite-difference.

    The finite differences include the arm resting at the ends before and after the motion.
    """
    dt = traj.control_dt or 1.0
    padded = np.concatenate((traj.positions[:1], traj.positions, traj.positions[-1:]))
    fd_vel = np.diff(padded, axis=0) / dt
    fd_acc = np.diff(padded, n=2, axis=0) / dt**2
    v = max(np.abs(traj.velocities / limits.velocity).max(), np.abs(fd_vel / limits.velocity).max())
    a = max(
        np.abs(traj.accelerations / limits.acceleration).max(),
        np.abs(fd_acc / limits.acceleration).max(),
    )
    return float(v), float(a)


def distance_to_polyline(points: np.ndarray, waypoints: np.ndarray) -> np.ndarray:
    """Brute force: each point's Euclidean distance to the nearest polyline segment."""
    a, b = waypoints[:-1], waypoints[1:]
    ab = b - a
    rel = points[:, None, :] - a[None]
    denom = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    t = np.clip(np.einsum("kij,ij->ki", rel, ab) / denom, 0.0, 1.0)
    foot = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points[:, None, :] - foot, axis=2).min(axis=1)


# ---------------------------------------------------------------------------- limits
@pytest.mark.parametrize("seed", range(4))
def test_random_paths_never_exceed_velocity_or_acceleration_limits(seed):
    rng = np.random.default_rng(seed)
    for _ in range(8):
        path = random_polyline(rng)
        max_deviation = float(rng.choice([0.0, 0.005, 0.02, 0.1]))
        control_dt = float(rng.choice([0.002, DEFAULT_CONTROL_DT, 0.02]))
        traj = retime_path(path, FRANKA_LIKE, control_dt=control_dt, max_deviation=max_deviation)
        v_ratio, a_ratio = measured_ratios(traj, FRANKA_LIKE)
        assert v_ratio <= 1.0 + LIMIT_TOLERANCE
        assert a_ratio <= 1.0 + LIMIT_TOLERANCE
        # The limits are actually used, not met by crawling.
        assert max(v_ratio, math.sqrt(a_ratio)) > 0.9
        assert traj.report.velocity_ratio == pytest.approx(v_ratio)
        assert traj.report.acceleration_ratio == pytest.approx(a_ratio)


def test_straight_move_takes_the_time_optimal_trapezoid_time():
    limits = KinematicLimits(velocity=[1.0, 3.0], acceleration=[2.0, 10.0])
    traj = retime_path([[0.0, 0.0], [1.0, 0.5]], limits)
    # Joint 0 limits: ramp 0.5 s covers 0.25 rad each way, 0.5 rad of cruise at 1 rad/s.
    optimal = 1.5
    assert traj.duration == pytest.approx(math.ceil(optimal / 0.008) * 0.008)
    assert np.abs(traj.velocities[:, 0]).max() == pytest.approx(optimal / traj.duration, rel=1e-3)


def test_tiny_motion_with_coarse_control_period_stays_within_limits():
    traj = retime_path([[0.0] * 7, [1e-6] * 7], FRANKA_LIKE, control_dt=0.1)
    assert len(traj) == 2
    v_ratio, a_ratio = measured_ratios(traj, FRANKA_LIKE)
    assert v_ratio <= 1.0 and a_ratio <= 1.0


# ---------------------------------------------------------------------------- endpoints
def test_starts_and_ends_at_rest_exactly_on_the_end_waypoints():
    rng = np.random.default_rng(7)
    for _ in range(5):
        path = random_polyline(rng)
        traj = retime_path(path, FRANKA_LIKE)
        np.testing.assert_array_equal(traj.positions[0], path[0])
        np.testing.assert_array_equal(traj.positions[-1], path[-1])
        np.testing.assert_array_equal(traj.velocities[0], 0.0)
        np.testing.assert_array_equal(traj.velocities[-1], 0.0)
        np.testing.assert_allclose(np.diff(traj.timestamps), DEFAULT_CONTROL_DT, rtol=1e-12)
        assert traj.timestamps[0] == 0.0
        assert traj.control_dt == pytest.approx(DEFAULT_CONTROL_DT)
        assert len(traj) == len(traj.positions) == round(traj.duration / DEFAULT_CONTROL_DT) + 1


# ---------------------------------------------------------------------------- deviation
@pytest.mark.parametrize("max_deviation", [0.0, 0.002, 0.02, 0.2])
def test_every_sample_stays_within_max_deviation_of_the_polyline(max_deviation):
    rng = np.random.default_rng(11)
    worst = 0.0
    for _ in range(5):
        path = random_polyline(rng)
        traj = retime_path(path, FRANKA_LIKE, max_deviation=max_deviation)
        distance = distance_to_polyline(traj.positions, path)
        assert distance.max() <= max_deviation + 1e-9
        assert traj.report.deviation >= distance.max() - 1e-12  # the report is an upper bound
        worst = max(worst, distance.max())
    if 0 < max_deviation <= 0.02:  # larger budgets are capped by half the segment lengths
        assert worst > 0.5 * max_deviation  # the budget is used to cut corners


def test_blending_corners_is_faster_than_stopping_at_each_waypoint():
    rng = np.random.default_rng(3)
    path = random_polyline(rng)
    stops = retime_path(path, FRANKA_LIKE, max_deviation=0.0)
    blended = retime_path(path, FRANKA_LIKE, max_deviation=0.1)
    assert stops.report.strategy == "stop_at_waypoints"
    assert blended.report.strategy == "blended"
    assert blended.duration < 0.9 * stops.duration


def test_a_corner_that_turns_back_becomes_a_stop():
    limits = KinematicLimits(velocity=[1.0, 1.0], acceleration=[1.0, 1.0])
    path = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 0.01]])
    traj = retime_path(path, limits, max_deviation=0.05)
    assert traj.report.stops == 1 and traj.report.blends == 0
    at_corner = np.linalg.norm(traj.positions - path[1], axis=1).argmin()
    assert np.linalg.norm(traj.positions[at_corner] - path[1]) < 1e-3
    assert np.linalg.norm(traj.velocities[at_corner]) < 0.05


# ---------------------------------------------------------------------------- position limits
def test_samples_stay_inside_position_limits_touched_by_the_waypoints():
    lower, upper = np.array([-1.0, -0.5]), np.array([1.0, 0.5])
    path = np.array([[-1.0, -0.5], [1.0, -0.5], [1.0, 0.5], [-1.0, 0.5], [-1.0, -0.5]])
    limits = KinematicLimits(velocity=[2.0, 2.0], acceleration=[5.0, 5.0])
    traj = retime_path(path, limits, max_deviation=0.05, position_limits=(lower, upper))
    assert np.all(traj.positions >= lower) and np.all(traj.positions <= upper)
    assert traj.report.blends == 3


def test_panda_joint_ranges_hold_on_paths_along_their_bounds(builtin_panda):
    model = builtin_panda.spec("panda").compile()
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"joint{i}") for i in range(1, 8)]
    lower, upper = model.jnt_range[ids, 0], model.jnt_range[ids, 1]
    rng = np.random.default_rng(5)
    path = rng.uniform(lower, upper, size=(12, 7))
    path[::2, ::2] = lower[::2]  # every other waypoint sits on the lower bound of some joints
    path[1::2, 1::2] = upper[1::2]
    traj = retime_path(path, FRANKA_LIKE, max_deviation=0.1, position_limits=(lower, upper))
    assert np.all(traj.positions >= lower) and np.all(traj.positions <= upper)


def test_panda_samples_pass_a_mujoco_collision_check(builtin_panda):
    model = builtin_panda.spec().compile()
    data = mujoco.MjData(model)
    home = model.key_qpos[0].copy()
    lower, upper = model.jnt_range[:7, 0], model.jnt_range[:7, 1]

    def collision_free(q):
        data.qpos[:] = home
        data.qpos[:7] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        return data.ncon == 0

    rng = np.random.default_rng(1)
    path = np.clip(home[:7] + rng.uniform(-0.6, 0.6, size=(6, 7)), lower, upper)
    path[0] = home[:7]
    fractions = np.linspace(0.0, 1.0, 200)[:, None]
    dense = np.concatenate([a + fractions * (b - a) for a, b in itertools.pairwise(path)])
    assert all(collision_free(q) for q in dense), "test path must be collision-free"
    traj = retime_path(
        path, FRANKA_LIKE, is_valid=collision_free, position_limits=(lower, upper), entity="panda"
    )
    assert all(collision_free(q) for q in traj.positions)
    assert traj.report.strategy == "blended"
    assert np.all(traj.positions >= lower) and np.all(traj.positions <= upper)


# ---------------------------------------------------------------------------- is_valid
def _right_angle_path() -> np.ndarray:
    return np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [1.0, 1.0, 1.0]])


LIMITS_3 = KinematicLimits(velocity=[1.0, 1.0, 1.0], acceleration=[4.0, 4.0, 4.0])


def test_is_valid_failures_tighten_the_blend_until_samples_pass():
    path = _right_angle_path()
    checked: list[np.ndarray] = []

    def near_polyline(q):
        checked.append(q)
        return distance_to_polyline(q[None], path)[0] <= 0.004

    traj = retime_path(path, LIMITS_3, max_deviation=0.02, is_valid=near_polyline)
    assert traj.report.strategy == "blended_tightened"
    assert traj.report.attempts == 4  # 0.02 -> 0.01 -> 0.005 -> 0.0025 passes
    assert all(near_polyline(q) for q in traj.positions)
    assert len(checked) >= 4 * len(traj)  # every sample of every attempt was checked
    assert traj.report.blends == 2


def test_is_valid_falls_back_to_stopping_on_the_exact_polyline():
    path = _right_angle_path()

    def on_polyline(q):
        return distance_to_polyline(q[None], path)[0] <= 1e-9

    traj = retime_path(path, LIMITS_3, max_deviation=0.02, is_valid=on_polyline)
    assert traj.report.strategy == "stop_at_waypoints"
    assert traj.report.attempts == 5
    assert traj.report.stops == 2
    assert distance_to_polyline(traj.positions, path).max() <= 1e-9


def test_is_valid_failing_on_the_polyline_itself_raises_retiming_error():
    path = _right_angle_path()

    def blocked_middle(q):
        return not (0.4 < q[0] < 0.6 and abs(q[1]) < 1e-9)

    with pytest.raises(RetimingError, match="polyline itself") as info:
        retime_path(path, LIMITS_3, is_valid=blocked_middle)
    assert "is_valid" in info.value.reason


# ---------------------------------------------------------------------------- trivial paths
@pytest.mark.parametrize(
    "path", [[[0.1, 0.2, 0.3]], [[0.1, 0.2, 0.3]] * 4], ids=["one_waypoint", "all_equal"]
)
def test_trivial_paths_give_a_single_sample_at_rest(path):
    traj = retime_path(path, LIMITS_3, entity="arm", joint_names=["a", "b", "c"])
    assert len(traj) == 1 and traj.duration == 0.0
    assert traj.report.strategy == "trivial"
    np.testing.assert_array_equal(traj.positions[0], path[0])
    q, qd, _ = traj.sample(5.0)
    np.testing.assert_array_equal(q, path[0])
    np.testing.assert_array_equal(qd, 0.0)
    assert traj.entity == "arm" and traj.joint_names == ["a", "b", "c"]


def test_repeated_waypoints_inside_a_path_are_ignored():
    path = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    with_repeat = retime_path(path, LIMITS_3)
    without = retime_path(path[[0, 1, 3]], LIMITS_3)
    np.testing.assert_array_equal(with_repeat.positions, without.positions)


def test_retiming_is_deterministic():
    path = random_polyline(np.random.default_rng(21))
    first, second = retime_path(path, FRANKA_LIKE), retime_path(path, FRANKA_LIKE)
    np.testing.assert_array_equal(first.positions, second.positions)
    np.testing.assert_array_equal(first.accelerations, second.accelerations)


def test_from_path_matches_retime_path():
    path = random_polyline(np.random.default_rng(2))
    np.testing.assert_array_equal(
        Trajectory.from_path(path, FRANKA_LIKE, max_deviation=0.05).positions,
        retime_path(path, FRANKA_LIKE, max_deviation=0.05).positions,
    )


# ---------------------------------------------------------------------------- sample()
def cubic_trajectory() -> tuple[Trajectory, np.ndarray]:
    """Samples of a known cubic polynomial (2 joints) at irregular timestamps."""
    coeffs = np.array([[0.3, -1.0], [1.0, 0.5], [-2.0, 0.1], [0.7, -0.4]])
    times = np.array([0.0, 0.1, 0.35, 0.4, 0.9, 1.0])
    return Trajectory(times, *evaluate_cubic(coeffs, times)), coeffs


def evaluate_cubic(coeffs: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, ...]:
    """Position, velocity and acceleration of a polynomial with the given coefficients."""
    powers = np.arange(4)
    q = t[:, None] ** powers @ coeffs
    qd = (powers[1:] * t[:, None] ** powers[:-1]) @ coeffs[1:]
    qdd = (powers[2:] * (powers[2:] - 1) * t[:, None] ** powers[:-2]) @ coeffs[2:]
    return q, qd, qdd


def test_sample_reproduces_a_cubic_exactly_between_samples():
    traj, coeffs = cubic_trajectory()
    t = np.linspace(0.0, 1.0, 57)
    for got, expected in zip(traj.sample(t), evaluate_cubic(coeffs, t), strict=True):
        np.testing.assert_allclose(got, expected, atol=1e-12)


def test_sample_acceleration_stays_between_neighbouring_samples():
    traj = retime_path(random_polyline(np.random.default_rng(12)), FRANKA_LIKE)
    t = np.linspace(0.0, traj.duration, 10 * len(traj))
    _, _, qdd = traj.sample(t)
    k = np.clip(np.searchsorted(traj.timestamps, t, side="right") - 1, 0, len(traj) - 2)
    low = np.minimum(traj.accelerations[k], traj.accelerations[k + 1])
    high = np.maximum(traj.accelerations[k], traj.accelerations[k + 1])
    assert np.all(qdd >= low - 1e-12) and np.all(qdd <= high + 1e-12)


def test_sample_returns_stored_samples_at_timestamps_and_clamps_outside():
    traj = retime_path(random_polyline(np.random.default_rng(4)), FRANKA_LIKE)
    for k in (0, 1, len(traj) // 2, len(traj) - 1):
        q, qd, qdd = traj.sample(traj.timestamps[k])
        np.testing.assert_array_equal(q, traj.positions[k])
        np.testing.assert_array_equal(qd, traj.velocities[k])
        np.testing.assert_array_equal(qdd, traj.accelerations[k])
    np.testing.assert_array_equal(traj.sample(-1.0)[0], traj.positions[0])
    np.testing.assert_array_equal(traj.sample(traj.duration + 3.0)[0], traj.positions[-1])
    np.testing.assert_array_equal(traj.sample(traj.duration + 3.0)[1], 0.0)
    assert traj.sample([0.0, 0.1, 0.2])[0].shape == (3, 7)


def test_sample_velocity_is_the_derivative_of_sample_position():
    traj = retime_path(random_polyline(np.random.default_rng(6)), FRANKA_LIKE)
    t = np.linspace(0.01, traj.duration - 0.01, 40)
    h = 1e-6
    q_plus = traj.sample(t + h)[0]
    q_minus = traj.sample(t - h)[0]
    _, qd, _ = traj.sample(t)
    np.testing.assert_allclose((q_plus - q_minus) / (2 * h), qd, atol=1e-5)


def test_stored_velocities_match_the_motion_of_the_positions():
    traj = retime_path(random_polyline(np.random.default_rng(8)), FRANKA_LIKE, control_dt=0.001)
    central = (traj.positions[2:] - traj.positions[:-2]) / (2 * 0.001)
    np.testing.assert_allclose(central, traj.velocities[1:-1], atol=0.02)
    # Accelerations are analytic: they jump where TOPP-RA switches, and match elsewhere.
    accel = (traj.velocities[2:] - traj.velocities[:-2]) / (2 * 0.001)
    error = np.abs(accel - traj.accelerations[1:-1]) / FRANKA_LIKE.acceleration
    assert np.median(error) < 1e-3


# ---------------------------------------------------------------------------- combination
def test_reversed_plays_the_motion_backwards():
    traj = retime_path(random_polyline(np.random.default_rng(9)), FRANKA_LIKE)
    back = traj.reversed()
    assert back.duration == pytest.approx(traj.duration)
    t = np.array([0.0, 0.37, traj.duration / 2, traj.duration])
    q, qd, qdd = back.sample(t)
    q_fwd, qd_fwd, qdd_fwd = traj.sample(traj.duration - t)
    np.testing.assert_allclose(q, q_fwd, atol=1e-12)
    np.testing.assert_allclose(qd, -qd_fwd, atol=1e-12)
    np.testing.assert_allclose(qdd, qdd_fwd, atol=1e-12)


def test_concatenate_joins_trajectories_that_meet():
    traj = retime_path(random_polyline(np.random.default_rng(10)), FRANKA_LIKE, entity="arm")
    there_and_back = traj.concatenate(traj.reversed())
    assert len(there_and_back) == 2 * len(traj) - 1
    assert there_and_back.duration == pytest.approx(2 * traj.duration)
    np.testing.assert_array_equal(there_and_back.positions[-1], traj.positions[0])
    v_ratio, a_ratio = measured_ratios(there_and_back, FRANKA_LIKE)
    assert v_ratio <= 1.0 + LIMIT_TOLERANCE and a_ratio <= 1.0 + LIMIT_TOLERANCE
    with pytest.raises(ValueError, match="must start at"):
        traj.concatenate(traj)
    with pytest.raises(ValueError, match="entity"):
        traj.concatenate(retime_path(traj.positions[-1:], FRANKA_LIKE, entity="base"))


# ---------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"path": np.zeros(7)}, ValueError, "path must be a 2-D"),
        ({"path": np.zeros((3, 6))}, ValueError, r"shape \(N >= 1, 7\)"),
        ({"path": np.zeros((0, 7))}, ValueError, "path must have shape"),
        ({"path": np.full((3, 7), np.nan)}, ValueError, "NaN or inf"),
        ({"control_dt": 0.0}, ValueError, "control_dt"),
        ({"control_dt": -0.008}, ValueError, "control_dt"),
        ({"control_dt": float("nan")}, ValueError, "control_dt"),
        ({"max_deviation": -0.1}, ValueError, "max_deviation"),
        ({"limits": (np.ones(7), np.ones(7))}, TypeError, "KinematicLimits"),
        ({"limits": KinematicLimits(np.ones(6), np.ones(6))}, ValueError, "match limits"),
        ({"joint_names": ["a", "b"]}, ValueError, "joint_names"),
        ({"deviation_retries": -1}, ValueError, "deviation_retries"),
        ({"is_valid": 3}, TypeError, "is_valid"),
        ({"position_limits": (np.zeros(7),)}, ValueError, "position_limits"),
        ({"position_limits": (np.zeros(6), np.ones(6))}, ValueError, "length 7"),
        ({"position_limits": (np.full(7, 0.5), np.ones(7))}, ValueError, "outside position_limits"),
    ],
)
def test_bad_retiming_input_raises_naming_the_argument(kwargs, error, match):
    args = {"path": np.linspace(0.0, 1.0, 3)[:, None] * np.ones(7), "limits": FRANKA_LIKE}
    args.update(kwargs)
    path, limits = args.pop("path"), args.pop("limits")
    with pytest.raises(error, match=match):
        retime_path(path, limits, **args)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"timestamps": [0.0, 0.1, 0.1]}, "strictly increasing"),
        ({"timestamps": [0.5, 0.6, 0.7]}, "start at 0.0"),
        ({"timestamps": []}, "at least one"),
        ({"positions": np.zeros((2, 2))}, r"positions must have shape \(3, dof\)"),
        ({"velocities": np.zeros((3, 3))}, "velocities must have the shape"),
        ({"accelerations": np.zeros(3)}, "accelerations must be a 2-D"),
        ({"positions": np.full((3, 2), np.inf)}, "positions contains NaN or inf"),
        ({"joint_names": ["only_one"]}, "joint_names must have 2"),
    ],
)
def test_bad_trajectory_arrays_raise(kwargs, match):
    args = {
        "timestamps": [0.0, 0.1, 0.2],
        "positions": np.zeros((3, 2)),
        "velocities": np.zeros((3, 2)),
        "accelerations": np.zeros((3, 2)),
    }
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        Trajectory(**args)


def test_sample_rejects_non_finite_time():
    traj, _ = cubic_trajectory()
    with pytest.raises(ValueError, match="t must be finite"):
        traj.sample(float("nan"))


@pytest.mark.parametrize("control_dt", [1e-9, 1e-7])
def test_a_tiny_control_dt_is_refused_before_anything_is_allocated(control_dt):
    import time

    path = np.array([np.zeros(7), np.full(7, 1.0)])
    start = time.perf_counter()
    with pytest.raises(ValueError, match=r"control_dt .* samples .* more than max_samples"):
        retime_path(path, FRANKA_LIKE, control_dt=control_dt)
    assert time.perf_counter() - start < 5.0


@pytest.mark.parametrize(
    ("kwargs", "error"),
    [
        ({"control_dt": "0.008"}, TypeError),
        ({"control_dt": True}, TypeError),
        ({"control_dt": float("inf")}, ValueError),
        ({"max_deviation": float("nan")}, ValueError),
        ({"deviation_retries": 2.5}, TypeError),
        ({"settings": {"grid_step": 0.1}}, TypeError),
    ],
)
def test_retiming_numbers_are_checked_by_type_and_value(kwargs, error):
    path = np.array([np.zeros(7), np.full(7, 0.1)])
    name = next(iter(kwargs))
    with pytest.raises(error, match=name):
        retime_path(path, FRANKA_LIKE, **kwargs)

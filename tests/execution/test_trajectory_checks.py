"""Nothing unvalidated reaches MjData: targets and trajectories are checked, then resampled."""

from types import SimpleNamespace

import numpy as np
import pytest

from mj_manipulator.execution.sim_context import ExecutionStatus, SimContext
from mj_manipulator.trajectory.trajectory import Trajectory


def _line(q0, q1, n, dt=0.008):
    s = np.linspace(0.0, 1.0, n)[:, None]
    positions = q0 + s * (q1 - q0)
    velocities = np.gradient(positions, dt, axis=0)
    accelerations = np.gradient(velocities, dt, axis=0)
    return Trajectory(np.arange(n) * dt, positions, velocities, accelerations, entity="franka")


def _duck(positions, dt=0.008):
    positions = np.asarray(positions)
    return SimpleNamespace(
        positions=positions, timestamps=np.arange(len(positions)) * dt, entity="franka"
    )


BAD_TARGETS = [
    (np.full(7, np.nan), ValueError, "NaN or inf"),
    (np.full(7, np.inf), ValueError, "NaN or inf"),
    (np.zeros(3), ValueError, r"shape \(7,\)"),
    (np.zeros((7, 1)), ValueError, r"shape \(7,\)"),
    (np.zeros(7, dtype=complex), TypeError, "real"),
    ("home", TypeError, "numeric array"),
    (None, TypeError, "numeric array"),
]


@pytest.mark.parametrize(("value", "error", "match"), BAD_TARGETS)
def test_bad_joint_targets_are_refused_and_nothing_moves(franka_can_scene, value, error, match):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    with SimContext(env.model, env.data, {"franka": arm}, physics=True) as ctx:
        with pytest.raises(error, match=match):
            ctx.set_target("franka", value)
        with pytest.raises(error, match=rf"targets\['franka'\]|{match}"):
            ctx.step({"franka": value})
        with pytest.raises(error, match=match):
            ctx.step_cartesian("franka", value, np.zeros(7))
        if value is not None:  # no velocity means at rest
            with pytest.raises(error, match=match):
                ctx.step_cartesian("franka", q0, value)
        ctx.advance(0.2)
        assert np.isfinite(env.data.qpos).all() and np.isfinite(env.data.ctrl).all()
        assert np.abs(arm.get_joint_positions() - q0).max() < 1e-3


def test_targets_outside_the_joint_limits_are_refused(franka_can_scene):
    env, arm = franka_can_scene
    _, upper = arm.get_joint_limits()
    q = arm.get_joint_positions()
    q[3] = upper[3] + 0.3
    with SimContext(env.model, env.data, {"franka": arm}, physics=True) as ctx:
        with pytest.raises(ValueError, match=r"q\[3\] = .* outside the joint limits of 'franka'"):
            ctx.set_target("franka", q)
        with pytest.raises(ValueError, match=r"targets\['franka'\]\[3\]"):
            ctx.step({"franka": q})
        with pytest.raises(ValueError, match="outside the joint limits"):
            ctx.execute(_duck([arm.get_joint_positions(), q]))


def test_malformed_trajectories_are_refused_before_anything_moves(franka_can_scene):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    nan_path = np.array([q0, q0 + 0.001])
    nan_path[1, 2] = np.nan
    with SimContext(env.model, env.data, {"franka": arm}, physics=False) as ctx:
        with pytest.raises(ValueError, match="item positions contains NaN"):
            ctx.execute(_duck(nan_path))
        with pytest.raises(ValueError, match=r"shape \(N >= 1, 7\)|not one of"):
            ctx.execute(_duck(np.zeros((5, 6))))
        with pytest.raises(TypeError, match="real"):
            ctx.execute(_duck(np.array([q0, q0]) + 0j))
        uneven = SimpleNamespace(
            positions=np.array([q0, q0, q0]), timestamps=np.array([0.0, 0.2, 0.1]), entity="franka"
        )
        with pytest.raises(ValueError, match="strictly increasing"):
            ctx.execute(uneven)
        with pytest.raises(ValueError, match=r"over the velocity limit"):
            ctx.execute(_line(q0, q0 + 0.5, n=10))  # 6 rad/s on a 1 rad/s arm
        with pytest.raises(ValueError, match="item trajectory 1"):
            ctx.execute([_line(q0, q0 + 0.01, n=10), _duck(nan_path)])
        assert ctx.tick_count == 0
    np.testing.assert_array_equal(arm.get_joint_positions(), q0)


@pytest.mark.parametrize("physics", [True, False])
def test_a_trajectory_that_starts_away_from_the_arm_fails_without_moving(franka_can_scene, physics):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    away = q0.copy()
    away[0] += 0.6
    with SimContext(env.model, env.data, {"franka": arm}, physics=physics) as ctx:
        result = ctx.execute(_line(away, away + 0.1, n=100))
        assert result.status is ExecutionStatus.FAILED
        assert "starts 0.6 away from the measured position of 'franka' (joint 0" in result.message
        ctx.advance(0.2)
        assert np.abs(arm.get_joint_velocities()).max() < 1e-3
        assert np.abs(arm.get_joint_positions() - q0).max() < 1e-3


def test_a_trajectory_made_for_another_control_period_is_resampled(franka_can_scene):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    q1 = q0 + 0.2
    fine = _line(q0, q1, n=401, dt=0.004)  # 1.6 s sampled at 250 Hz
    seen = []
    with SimContext(env.model, env.data, {"franka": arm}, physics=False) as ctx:
        ctx.add_tick_hook(lambda c: seen.append((c.time, arm.get_joint_positions())))
        result = ctx.execute(fine)
        assert result.success
        assert result.ticks == 201  # 1.6 s at 8 ms, not 401 ticks played 2x too fast
        assert ctx.time == pytest.approx(201 * 0.008)
    times = np.array([t for t, _ in seen]) - 0.008
    played = np.array([q for _, q in seen])
    expected, _, _ = fine.sample(times)
    np.testing.assert_allclose(played, expected, atol=1e-12)
    np.testing.assert_allclose(played[-1], q1, atol=1e-12)


def test_uneven_and_coarse_duck_trajectories_are_resampled_linearly(franka_can_scene):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    coarse = SimpleNamespace(
        positions=np.array([q0, q0 + 0.05, q0 + 0.1]),
        timestamps=np.array([0.0, 0.1, 0.3]),
        entity="franka",
    )
    with SimContext(env.model, env.data, {"franka": arm}, physics=False) as ctx:
        result = ctx.execute(coarse)
        assert result.success and result.ticks == 39  # ceil(0.3 / 0.008) + 1 samples
    np.testing.assert_allclose(arm.get_joint_positions(), q0 + 0.1, atol=1e-12)


def test_a_trajectory_too_long_for_the_control_period_is_refused(franka_can_scene):
    env, arm = franka_can_scene
    q0 = arm.get_joint_positions()
    endless = SimpleNamespace(
        positions=np.array([q0, q0]), timestamps=np.array([0.0, 1e7]), entity="franka"
    )
    with (
        SimContext(env.model, env.data, {"franka": arm}, physics=False) as ctx,
        pytest.raises(ValueError, match="more than the 500000 allowed"),
    ):
        ctx.execute(endless)

"""EpisodeRecorder on the bundled Franka: samples every k-th tick; teleop targets as actions."""

from __future__ import annotations

import numpy as np
import pytest

from mj_manipulator.control.teleop import TeleopController
from mj_manipulator.datasets import EpisodeRecorder, load_robomimic, write_robomimic

SCENE = {"objects": {"can": 2}}


@pytest.fixture(scope="module")
def robot():
    from mj_manipulator.demos.franka_setup import build_franka_robot

    return build_franka_robot(SCENE, seed=0)


def _teleop_episode(robot, every, steps=30):
    robot.reset(SCENE, seed=0)
    arm = robot.arms["franka"]
    recorder = None
    with robot.session(physics=False) as ctx:
        teleop = TeleopController(arm, ctx)
        recorder = EpisodeRecorder(robot, every=every, teleop=teleop)
        recorder.attach(ctx)
        teleop.activate()
        ticks0 = ctx.tick_count
        for _ in range(steps):
            teleop.set_target_twist([0.05, 0.0, 0.0, 0, 0, 0])
            teleop.step()
        ticks = ctx.tick_count - ticks0
        episode = recorder.finish(task="teleop nudge", success=True, seed=0)
    return episode, ticks


def test_a_teleop_session_records_observations_and_operator_targets(robot, tmp_path):
    episode, ticks = _teleop_episode(robot, every=1)
    assert ticks == 30 and episode.num_frames == 31  # the attach frame plus one per tick
    obs = episode.observations
    assert obs["joint_pos"].shape == (31, 7) and obs["ee_pose"].shape == (31, 7)
    assert obs["object_poses"].shape == (31, 14) and obs["gripper"].shape == (31, 1)
    assert episode.actions["joint_pos"].shape == (31, 8)
    twist = episode.actions["ee_target_twist"]
    np.testing.assert_allclose(twist[-1], [0.05, 0, 0, 0, 0, 0])
    assert np.isnan(episode.actions["ee_target_pose"]).all()  # a twist, not a pose, was given
    # Kinematic mode: the measured joints follow the commanded ones.
    np.testing.assert_allclose(
        obs["joint_pos"][1:], episode.actions["joint_pos"][1:, :7], atol=1e-9
    )
    assert obs["ee_pose"][-1, 0] > obs["ee_pose"][0, 0] + 0.005  # moved along +x
    np.testing.assert_allclose(np.diff(episode.timestamps), 0.008, atol=1e-9)
    assert episode.states is not None and episode.states.shape[0] == 31
    assert episode.model_xml is not None and "<mujoco" in episode.model_xml
    assert episode.names["obs/object_poses"][0].endswith(".x")
    back = load_robomimic(write_robomimic([episode], tmp_path / "teleop.hdf5"))[0]
    np.testing.assert_array_equal(back.actions["ee_target_twist"], twist)
    np.testing.assert_array_equal(back.states, episode.states)


def test_every_kth_tick(robot):
    episode, ticks = _teleop_episode(robot, every=3)
    assert episode.num_frames == 1 + ticks // 3
    assert episode.metadata["frame_dt"] == pytest.approx(3 * 0.008)

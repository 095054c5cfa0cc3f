"""Camera frames: rendering is probed (and skipped cleanly); frames become LeRobot video."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mj_manipulator.datasets import (
    Episode,
    EpisodeRecorder,
    load_lerobot,
    load_robomimic,
    rendering_available,
    write_lerobot,
    write_robomimic,
)


def _episode_with_camera(n=12) -> Episode:
    frames = np.zeros((n, 32, 48, 3), dtype=np.uint8)
    for i in range(n):  # a bright square moving right
        frames[i, 8:24, 2 * i : 2 * i + 16] = (200, 120, 40)
    return Episode(
        timestamps=np.arange(n) * 0.04,
        observations={"joint_pos": np.zeros((n, 7)), "gripper": np.zeros((n, 1))},
        actions={"joint_pos": np.zeros((n, 8))},
        images={"front": frames},
        task="look",
    )


def test_without_rendering_the_recorder_records_no_video():
    from mj_manipulator.demos.franka_setup import build_franka_robot

    if rendering_available():
        pytest.skip("offscreen rendering works here; this checks the headless fallback")
    robot = build_franka_robot({"objects": {"can": 1}}, seed=0)
    with robot.session(physics=False) as ctx:
        recorder = EpisodeRecorder(robot, cameras=["any"])
        recorder.attach(ctx)
        ctx.advance(0.05)
        episode = recorder.finish(task="idle")
    assert episode.images == {} and episode.num_frames > 1


def test_camera_frames_become_a_lerobot_video_feature(tmp_path):
    pytest.importorskip("av", reason="PyAV is not installed (the video extra)")
    episode = _episode_with_camera()
    root = write_lerobot([episode, episode], tmp_path / "ds", fps=25)
    info = json.loads((root / "meta" / "info.json").read_text())
    feature = info["features"]["observation.images.front"]
    assert feature["dtype"] == "video" and feature["shape"] == [32, 48, 3]
    assert feature["info"]["video.fps"] == 25 and info["video_path"].startswith("videos/")
    assert (root / "videos" / "observation.images.front" / "chunk-000" / "file-001.mp4").exists()
    back = load_lerobot(root, videos=True)
    assert len(back) == 2
    frames = back[1].images["front"]
    assert frames.shape == episode.images["front"].shape
    error = np.abs(frames.astype(int) - episode.images["front"].astype(int)).mean()
    assert error < 8  # lossy, but the same pictures
    assert load_lerobot(root)[0].images == {}  # decoding is opt-in


def test_camera_frames_round_trip_through_robomimic(tmp_path):
    episode = _episode_with_camera()
    back = load_robomimic(write_robomimic([episode], tmp_path / "cam.hdf5"))[0]
    np.testing.assert_array_equal(back.images["front"], episode.images["front"])

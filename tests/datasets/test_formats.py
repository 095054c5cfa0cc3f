"""LeRobot v3 and robomimic HDF5: layout, statistics, and round trips of every array."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pyarrow.parquet as pq
import pytest

from mj_manipulator.datasets import (
    Episode,
    LeRobotWriter,
    load_dataset,
    load_lerobot,
    load_robomimic,
    write_lerobot,
    write_robomimic,
)
from mj_manipulator.datasets.robomimic import read_env_args
from mj_manipulator.datasets.stats import RunningStats


def _episode(seed: int, n: int, teleop: bool = False) -> Episode:
    rng = np.random.default_rng(seed)
    actions = {"joint_pos": rng.normal(size=(n, 8))}
    if teleop:
        pose = rng.normal(size=(n, 7))
        pose[: n // 3] = np.nan  # no operator target yet
        actions["ee_target_pose"] = pose
        actions["ee_target_twist"] = np.full((n, 6), np.nan)
    return Episode(
        timestamps=np.arange(n) * 0.008,
        observations={
            "joint_pos": rng.normal(size=(n, 7)),
            "joint_vel": rng.normal(size=(n, 7)),
            "ee_pose": rng.normal(size=(n, 7)),
            "gripper": rng.uniform(size=(n, 1)),
            "object_poses": rng.normal(size=(n, 14)),
        },
        actions=actions,
        names={"obs/joint_pos": [f"j{i}" for i in range(7)]},
        states=rng.normal(size=(n, 30)),
        task="sort the cans",
        success=seed % 2 == 0,
        seed=seed,
        model_xml="<mujoco/>",
    )


def _same(a: Episode, b: Episode, *, exact: bool, states: bool) -> None:
    cast = (lambda x: x) if exact else (lambda x: x.astype(np.float32).astype(float))
    # LeRobot's timestamp column is always float32.
    stamps = a.timestamps if states else a.timestamps.astype(np.float32).astype(float)
    np.testing.assert_array_equal(stamps, b.timestamps)
    assert sorted(a.observations) == sorted(b.observations)
    assert sorted(a.actions) == sorted(b.actions)
    for key in a.observations:
        np.testing.assert_array_equal(cast(a.observations[key]), b.observations[key])
    for key in a.actions:
        np.testing.assert_array_equal(cast(a.actions[key]), b.actions[key])
    assert (a.task, a.success, a.seed) == (b.task, b.success, b.seed)
    assert b.names["obs/joint_pos"] == a.names["obs/joint_pos"]
    if states:
        np.testing.assert_array_equal(a.states, b.states)
        np.testing.assert_array_equal(a.rewards, b.rewards)
        assert b.model_xml == a.model_xml


EPISODES = [_episode(0, 50), _episode(1, 31, teleop=False), _episode(2, 7)]


@pytest.mark.parametrize("dtype", ["float32", "float64"])
def test_lerobot_round_trip(tmp_path, dtype):
    write_lerobot(EPISODES, tmp_path / "ds", fps=125, robot_type="franka", dtype=dtype)
    back = load_lerobot(tmp_path / "ds")
    assert len(back) == len(EPISODES)
    for a, b in zip(EPISODES, back, strict=True):
        _same(a, b, exact=dtype == "float64", states=False)


def test_lerobot_layout_matches_v3(tmp_path):
    root = write_lerobot(EPISODES, tmp_path / "ds", fps=125, robot_type="franka")
    info = json.loads((root / "meta" / "info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == 125
    assert info["total_episodes"] == 3 and info["total_frames"] == 88
    assert info["chunks_size"] == 1000 and info["splits"] == {"train": "0:3"}
    assert info["features"]["action"]["dtype"] == "float32"
    assert info["features"]["action"]["shape"] == [8]
    assert info["features"]["timestamp"] == {"dtype": "float32", "shape": [1], "names": None}
    assert info["features"]["observation.joint_pos"]["names"][0] == "j0"
    data = pq.read_table(root / "data" / "chunk-000" / "file-000.parquet")
    for column in ("episode_index", "frame_index", "timestamp", "index", "task_index"):
        assert column in data.column_names
    assert data.column("index").to_pylist() == list(range(88))
    assert data.column("frame_index").to_pylist()[50:53] == [0, 1, 2]
    episodes = pq.read_table(root / "meta" / "episodes" / "chunk-000" / "file-000.parquet")
    rows = episodes.to_pylist()
    assert [r["length"] for r in rows] == [50, 31, 7]
    assert [r["dataset_from_index"] for r in rows] == [0, 50, 81]
    assert rows[0]["tasks"] == ["sort the cans"]
    tasks = pq.read_table(root / "meta" / "tasks.parquet")
    assert tasks.column("task_index").to_pylist() == [0]
    assert b"pandas" in tasks.schema.metadata  # pandas reads the task text as the index
    stats = json.loads((root / "meta" / "stats.json").read_text())
    joint_pos = np.vstack([e.observations["joint_pos"] for e in EPISODES])
    np.testing.assert_allclose(stats["observation.joint_pos"]["mean"], joint_pos.mean(0))
    np.testing.assert_allclose(stats["observation.joint_pos"]["std"], joint_pos.std(0))
    np.testing.assert_allclose(stats["observation.joint_pos"]["min"], joint_pos.min(0))
    np.testing.assert_allclose(stats["observation.joint_pos"]["max"], joint_pos.max(0))
    assert stats["observation.joint_pos"]["count"] == [88]
    assert not (root / "videos").exists()  # no camera frames: no video feature


def test_lerobot_rolls_over_to_a_new_data_file(tmp_path):
    writer = LeRobotWriter(tmp_path / "ds", fps=125, data_files_size_in_mb=0.005)
    for e in EPISODES:
        writer.add_episode(e)
    writer.close()
    assert len(list((tmp_path / "ds" / "data" / "chunk-000").glob("file-*.parquet"))) >= 2
    for a, b in zip(EPISODES, load_lerobot(tmp_path / "ds"), strict=True):
        _same(a, b, exact=False, states=False)


def test_robomimic_round_trip_and_layout(tmp_path):
    teleop = [_episode(4, 20, teleop=True), *EPISODES]
    path = write_robomimic(teleop, tmp_path / "demos.hdf5", env_args={"env_name": "recycling"})
    back = load_robomimic(path)
    for a, b in zip(teleop, back, strict=True):
        _same(a, b, exact=True, states=True)
    assert load_dataset(path)[0].num_frames == 20
    meta = read_env_args(path)
    assert meta["total"] == 108 and meta["env_args"]["env_name"] == "recycling"
    with h5py.File(path, "r") as f:
        demo = f["data/demo_0"]
        assert demo.attrs["num_samples"] == 20 and demo.attrs["model_file"] == "<mujoco/>"
        assert set(demo) >= {"obs", "actions", "rewards", "dones", "states"}
        assert demo["dones"][-1] == 1 and demo["rewards"].shape == (20,)


def test_running_stats_merge_like_one_pass_and_ignore_nans():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(100, 3))
    x[:10, 1] = np.nan
    stats = RunningStats()
    for part in np.array_split(x, 7):
        stats.add(part)
    out = stats.result()
    np.testing.assert_allclose(out["mean"], np.nanmean(x, 0))
    np.testing.assert_allclose(out["std"], np.nanstd(x, 0))
    np.testing.assert_allclose(out["min"], np.nanmin(x, 0))

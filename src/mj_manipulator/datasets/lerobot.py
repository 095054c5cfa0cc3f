"""Episodes as a LeRobotDataset v3.0 directory, written and read with pyarrow alone.

Layout (as the ``lerobot`` package reads it)::

    meta/info.json                              codebase_version "v3.0", fps, features, totals
    meta/stats.json                             mean/std/min/max/count per feature
    meta/tasks.parquet                          task text (index) -> task_index
    meta/episodes/chunk-000/file-000.parquet    one row per episode: length, tasks, indices
    data/chunk-000/file-000.parquet             one row per frame

Feature names: ``observation.<key>`` per observation array, ``observation.state``
(joint positions and gripper positions together, the conventional policy input),
``action`` (commanded joint positions and gripper commands), ``action.<key>`` for the
other action arrays, ``next.reward`` and ``next.done``; plus the index columns
``timestamp``, ``frame_index``, ``episode_index``, ``index`` and ``task_index``. Data
files roll over at ``data_files_size_in_mb``.

Camera frames (an episode's ``images``, recorded only where offscreen rendering works)
become ``observation.images.<camera>`` video features, one MP4 per episode and camera
under ``videos/`` (PyAV, the ``video`` extra); without PyAV they are dropped with a
warning, and without frames the video features are simply absent.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from mj_manipulator.datasets.episode import Episode
from mj_manipulator.datasets.stats import RunningStats, episode_stats
from mj_manipulator.datasets.video import encode_video, video_encoding_available

logger = logging.getLogger(__name__)

CODEBASE_VERSION = "v3.0"
CHUNK_FILE = "chunk-{chunk_index:03d}/file-{file_index:03d}"
DATA_PATH = "data/" + CHUNK_FILE + ".parquet"
EPISODES_PATH = "meta/episodes/" + CHUNK_FILE + ".parquet"
VIDEO_PATH = "videos/{video_key}/" + CHUNK_FILE + ".mp4"
INDEX_FEATURES = {
    "timestamp": "float32",
    "frame_index": "int64",
    "episode_index": "int64",
    "index": "int64",
    "task_index": "int64",
}


def _pa() -> Any:
    import pyarrow as pa

    return pa


def _pq() -> Any:
    import pyarrow.parquet as pq

    return pq


def _vectors(episode: Episode) -> dict[str, tuple[np.ndarray, list[str]]]:
    """Feature name -> (array (N, k), component names) for one episode."""
    out: dict[str, tuple[np.ndarray, list[str]]] = {}
    obs = episode.observations
    if "joint_pos" in obs and "gripper" in obs:
        state = np.hstack([obs["joint_pos"], obs["gripper"]])
        names = episode.feature_names("obs", "joint_pos") + episode.feature_names("obs", "gripper")
        out["observation.state"] = (state, names)
    for key, arr in obs.items():
        out[f"observation.{key}"] = (arr, episode.feature_names("obs", key))
    for key, arr in episode.actions.items():
        name = "action" if key == "joint_pos" else f"action.{key}"
        out[name] = (arr, episode.feature_names("action", key))
    return out


def _tasks_table(tasks: list[str]) -> Any:
    """tasks.parquet as pandas writes a frame indexed by task text (lerobot reads it so)."""
    pa = _pa()
    table = pa.table(
        {
            "task_index": pa.array(range(len(tasks)), pa.int64()),
            "__index_level_0__": pa.array(tasks, pa.string()),
        }
    )
    pandas_meta = {
        "index_columns": ["__index_level_0__"],
        "column_indexes": [],
        "columns": [
            {"name": "task_index", "field_name": "task_index", "pandas_type": "int64",
             "numpy_type": "int64", "metadata": None},
            {"name": None, "field_name": "__index_level_0__", "pandas_type": "unicode",
             "numpy_type": "object", "metadata": None},
        ],
        "creator": {"library": "pyarrow", "version": pa.__version__},
        "pandas_version": "2.2.0",
    }  # fmt: skip
    return table.replace_schema_metadata({b"pandas": json.dumps(pandas_meta).encode()})


class LeRobotWriter:
    """Appends episodes to a LeRobot v3 dataset directory; :meth:`close` writes the metadata."""

    def __init__(
        self,
        root: str | Path,
        *,
        fps: float,
        robot_type: str | None = None,
        dtype: str = "float32",
        chunks_size: int = 1000,
        data_files_size_in_mb: float = 100.0,
    ) -> None:
        self.root = Path(root)
        if (self.root / "meta" / "info.json").exists():
            raise FileExistsError(f"{self.root} already holds a dataset")
        if dtype not in ("float32", "float64"):
            raise ValueError(f"dtype must be 'float32' or 'float64', got {dtype!r}")
        self.fps, self.robot_type, self.dtype = fps, robot_type, dtype
        self.chunks_size, self.file_limit = chunks_size, data_files_size_in_mb * 2**20
        self.features: dict[str, dict[str, Any]] | None = None
        self.tasks: dict[str, int] = {}
        self.episode_rows: list[dict[str, Any]] = []
        self.stats: dict[str, RunningStats] = {}
        self.total_frames = 0
        self._writer: Any = None
        self._file = (0, 0)
        self._file_bytes = 0

    # ------------------------------------------------------------------ writing
    def _features_of(
        self, vectors: dict[str, tuple[np.ndarray, list[str]]], videos: dict[str, np.ndarray]
    ) -> dict[str, Any]:
        feats: dict[str, Any] = {}
        for name, (arr, names) in vectors.items():
            feats[name] = {"dtype": self.dtype, "shape": [arr.shape[1]], "names": names}
        for name, frames in videos.items():
            feats[name] = {
                "dtype": "video",
                "shape": list(frames.shape[1:]),
                "names": ["height", "width", "channels"],
                "info": None,
            }
        feats["next.reward"] = {"dtype": "float32", "shape": [1], "names": None}
        feats["next.done"] = {"dtype": "bool", "shape": [1], "names": None}
        for name, dtype in INDEX_FEATURES.items():
            feats[name] = {"dtype": dtype, "shape": [1], "names": None}
        return feats

    def _open_file(self) -> None:
        chunk, index = self._file
        path = self.root / DATA_PATH.format(chunk_index=chunk, file_index=index)
        path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = _pq().ParquetWriter(path, self._schema(), compression="snappy")
        self._file_bytes = 0

    def _schema(self) -> Any:
        pa = _pa()
        assert self.features is not None
        fields = []
        for name, ft in self.features.items():
            if ft["dtype"] == "video":
                continue  # stored as MP4 files, not in the parquet
            base = pa.from_numpy_dtype(np.dtype(ft["dtype"]))
            if ft["names"] is None:  # a scalar per frame
                fields.append(pa.field(name, base))
            else:
                fields.append(pa.field(name, pa.list_(base, ft["shape"][0])))
        return pa.schema(fields)

    def add_episode(self, episode: Episode) -> int:
        """Append one episode; returns its episode_index."""
        pa = _pa()
        videos = self._videos_of(episode)
        vectors = _vectors(episode)
        if self.features is None:
            self.features = self._features_of(vectors, videos)
            self._open_file()
        expected = {k for k, ft in self.features.items() if ft["names"] is not None}
        if set(vectors) | set(videos) != expected:
            raise ValueError(
                f"episode features {sorted([*vectors, *videos])} differ from {sorted(expected)}"
            )
        n, ep_index = episode.num_frames, len(self.episode_rows)
        task_index = self.tasks.setdefault(episode.task, len(self.tasks))
        start = self.total_frames
        columns: dict[str, Any] = {}
        for name, (arr, _) in vectors.items():
            width = arr.shape[1]
            flat = pa.array(arr.astype(self.dtype).reshape(-1))
            columns[name] = pa.FixedSizeListArray.from_arrays(flat, width)
        columns["next.reward"] = pa.array(episode.rewards.astype(np.float32))
        columns["next.done"] = pa.array(episode.dones.astype(bool))
        columns["timestamp"] = pa.array(episode.timestamps.astype(np.float32))
        columns["frame_index"] = pa.array(np.arange(n, dtype=np.int64))
        columns["episode_index"] = pa.array(np.full(n, ep_index, dtype=np.int64))
        columns["index"] = pa.array(np.arange(start, start + n, dtype=np.int64))
        columns["task_index"] = pa.array(np.full(n, task_index, dtype=np.int64))
        table = pa.table(columns, schema=self._schema())
        if self._file_bytes and self._file_bytes + table.nbytes > self.file_limit:
            self._writer.close()
            chunk, index = self._file
            index += 1
            if index >= self.chunks_size:
                chunk, index = chunk + 1, 0
            self._file = (chunk, index)
            self._open_file()
        self._writer.write_table(table)
        self._file_bytes += table.nbytes
        row: dict[str, Any] = {
            "episode_index": ep_index,
            "tasks": [episode.task],
            "length": n,
            "data/chunk_index": self._file[0],
            "data/file_index": self._file[1],
            "dataset_from_index": start,
            "dataset_to_index": start + n,
            "meta/episodes/chunk_index": 0,
            "meta/episodes/file_index": 0,
            "success": bool(episode.success),
            "seed": episode.seed,
        }
        for name, frames in videos.items():
            row.update(self._write_video(name, frames, ep_index))
        frame_values = {"timestamp": episode.timestamps, "next.reward": episode.rewards}
        for name, values in [*((k, v[0]) for k, v in vectors.items()), *frame_values.items()]:
            self.stats.setdefault(name, RunningStats()).add(values.reshape(n, -1))
            for stat, value in episode_stats(values.reshape(n, -1)).items():
                row[f"stats/{name}/{stat}"] = value
        self.episode_rows.append(row)
        self.total_frames += n
        return ep_index

    def _videos_of(self, episode: Episode) -> dict[str, np.ndarray]:
        """Feature name -> frames of every camera (none without PyAV)."""
        if not episode.images:
            return {}
        if not video_encoding_available():
            logger.warning("episode has camera frames but PyAV is missing; video not written")
            return {}
        return {f"observation.images.{cam}": frames for cam, frames in episode.images.items()}

    def _write_video(self, name: str, frames: np.ndarray, ep_index: int) -> dict[str, Any]:
        """Encode one episode's camera as its own MP4; its episode-table columns."""
        chunk, index = divmod(ep_index, self.chunks_size)
        path = self.root / VIDEO_PATH.format(video_key=name, chunk_index=chunk, file_index=index)
        info = encode_video(frames, path, float(self.fps))
        assert self.features is not None
        self.features[name]["info"] = info
        pixels = frames.reshape(-1, 3).astype(float) / 255.0
        stats = episode_stats(pixels)
        self.stats.setdefault(name, RunningStats()).add(pixels)
        out: dict[str, Any] = {
            f"videos/{name}/chunk_index": chunk,
            f"videos/{name}/file_index": index,
            f"videos/{name}/from_timestamp": 0.0,
            f"videos/{name}/to_timestamp": len(frames) / float(self.fps),
        }
        for stat, value in stats.items():
            out[f"stats/{name}/{stat}"] = value
        return out

    def close(self) -> Path:
        """Finish the data file and write tasks, episodes, stats and info; returns the root."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        pa, pq = _pa(), _pq()
        meta = self.root / "meta"
        (meta / "episodes" / "chunk-000").mkdir(parents=True, exist_ok=True)
        pq.write_table(_tasks_table(list(self.tasks)), meta / "tasks.parquet")
        if self.episode_rows:
            episodes_path = self.root / EPISODES_PATH.format(chunk_index=0, file_index=0)
            pq.write_table(pa.Table.from_pylist(self.episode_rows), episodes_path)
        stats = {name: s.result() for name, s in self.stats.items()}
        (meta / "stats.json").write_text(json.dumps(stats, indent=2))
        info = {
            "codebase_version": CODEBASE_VERSION,
            "robot_type": self.robot_type,
            "total_episodes": len(self.episode_rows),
            "total_frames": self.total_frames,
            "total_tasks": len(self.tasks),
            "chunks_size": self.chunks_size,
            "data_files_size_in_mb": round(self.file_limit / 2**20),
            "video_files_size_in_mb": 200,
            "fps": self.fps,
            "splits": {"train": f"0:{len(self.episode_rows)}"},
            "data_path": DATA_PATH,
            "video_path": VIDEO_PATH if self._has_video() else None,
            "features": self.features or {},
        }
        (meta / "info.json").write_text(json.dumps(info, indent=2))
        return self.root

    def _has_video(self) -> bool:
        return any(ft["dtype"] == "video" for ft in (self.features or {}).values())

    def __enter__(self) -> LeRobotWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def write_lerobot(episodes: Iterable[Episode], root: str | Path, **kwargs: Any) -> Path:
    """Write ``episodes`` as a new LeRobot v3 dataset at ``root`` (see :class:`LeRobotWriter`)."""
    with LeRobotWriter(root, **kwargs) as writer:
        for episode in episodes:
            writer.add_episode(episode)
    return Path(root)

"""Read a LeRobot v3 dataset written by :class:`~mj_manipulator.datasets.lerobot.LeRobotWriter`."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from mj_manipulator.datasets.episode import Episode
from mj_manipulator.datasets.lerobot import CODEBASE_VERSION
from mj_manipulator.datasets.video import decode_video


def _pq() -> Any:
    import pyarrow.parquet as pq

    return pq


def load_lerobot(root: str | Path, *, videos: bool = False) -> list[Episode]:
    """Read every episode of a dataset written by :class:`LeRobotWriter` (float64 arrays).

    With ``videos=True`` the camera frames are decoded into each episode's ``images``.
    """
    pq = _pq()
    root = Path(root)
    info = json.loads((root / "meta" / "info.json").read_text())
    if info.get("codebase_version") != CODEBASE_VERSION:
        raise ValueError(f"{root}: codebase_version {info.get('codebase_version')!r} is not v3.0")
    episode_files = sorted((root / "meta" / "episodes").glob("chunk-*/file-*.parquet"))
    rows = [r for f in episode_files for r in pq.read_table(f).to_pylist()]
    tasks_table = pq.read_table(root / "meta" / "tasks.parquet").to_pydict()
    tasks = dict(zip(tasks_table["task_index"], tasks_table["__index_level_0__"], strict=True))
    features = info["features"]
    vector_names = [
        k for k, ft in features.items() if ft["names"] is not None and ft["dtype"] != "video"
    ]
    video_names = [k for k, ft in features.items() if ft["dtype"] == "video"]
    frames: dict[tuple[int, int], Any] = {}
    episodes = []
    for row in sorted(rows, key=lambda r: r["episode_index"]):
        key = (row["data/chunk_index"], row["data/file_index"])
        if key not in frames:
            path = root / info["data_path"].format(chunk_index=key[0], file_index=key[1])
            frames[key] = pq.read_table(path)
        table = frames[key]
        first = int(table.column("index")[0].as_py())
        part = table.slice(row["dataset_from_index"] - first, row["length"])
        arrays = {n: np.array(part.column(n).to_pylist(), dtype=float) for n in vector_names}
        obs, actions, names = {}, {}, {}
        for name, arr in arrays.items():
            if name == "observation.state":
                continue  # derived from joint_pos and gripper
            if name.startswith("observation."):
                key_name, group = name[len("observation.") :], "obs"
                obs[key_name] = arr
            else:
                key_name = "joint_pos" if name == "action" else name[len("action.") :]
                group = "action"
                actions[key_name] = arr
            names[f"{group}/{key_name}"] = list(features[name]["names"])
        task_index = int(part.column("task_index")[0].as_py()) if row["length"] else 0
        episodes.append(
            Episode(
                timestamps=np.array(part.column("timestamp").to_pylist(), dtype=float),
                observations=obs,
                actions=actions,
                names=names,
                task=tasks.get(task_index, row["tasks"][0] if row["tasks"] else ""),
                success=bool(row.get("success", False)),
                seed=row.get("seed"),
                images=_episode_videos(root, info, row, video_names) if videos else {},
            )
        )
    return episodes


def _episode_videos(
    root: Path, info: dict[str, Any], row: dict[str, Any], names: list[str]
) -> dict[str, np.ndarray]:
    """camera -> decoded frames of one episode."""
    out = {}
    fps = float(info["fps"])
    for name in names:
        path = root / info["video_path"].format(
            video_key=name,
            chunk_index=row[f"videos/{name}/chunk_index"],
            file_index=row[f"videos/{name}/file_index"],
        )
        frames = decode_video(path)
        first = round(row[f"videos/{name}/from_timestamp"] * fps)
        out[name[len("observation.images.") :]] = frames[first : first + row["length"]]
    return out

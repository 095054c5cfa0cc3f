"""Demonstration datasets: record runs and teleop sessions as episodes; write and read them.

- :class:`EpisodeRecorder` samples a SimContext every k-th tick into an :class:`Episode`;
- :class:`LeRobotWriter` / :func:`load_lerobot`: the LeRobotDataset v3.0 layout (parquet);
- :class:`RobomimicWriter` / :func:`load_robomimic`: robomimic-style HDF5.

The writers need the ``datasets`` extra (``pip install "mj-manipulator[datasets]"``:
pyarrow and h5py); they are imported only when a dataset is written or read.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from mj_manipulator.datasets.episode import Episode
from mj_manipulator.datasets.lerobot import LeRobotWriter, write_lerobot
from mj_manipulator.datasets.lerobot_load import load_lerobot
from mj_manipulator.datasets.recorder import EpisodeRecorder
from mj_manipulator.datasets.robomimic import RobomimicWriter, load_robomimic, write_robomimic
from mj_manipulator.datasets.video import (
    decode_video,
    encode_video,
    rendering_available,
    video_encoding_available,
)

#: Dataset formats by name.
FORMATS = ("lerobot", "robomimic")

__all__ = [
    "FORMATS",
    "Episode",
    "EpisodeRecorder",
    "LeRobotWriter",
    "RobomimicWriter",
    "decode_video",
    "encode_video",
    "load_dataset",
    "load_lerobot",
    "load_robomimic",
    "open_writer",
    "rendering_available",
    "video_encoding_available",
    "write_lerobot",
    "write_robomimic",
]


def open_writer(
    path: str | Path,
    format: str,
    *,
    fps: float,
    robot_type: str | None = None,
    env_args: dict[str, Any] | None = None,
) -> LeRobotWriter | RobomimicWriter:
    """A writer for ``format`` (``"lerobot"``: a directory; ``"robomimic"``: an .hdf5 file)."""
    if format == "lerobot":
        return LeRobotWriter(path, fps=fps, robot_type=robot_type)
    if format == "robomimic":
        return RobomimicWriter(path, env_args={"fps": fps, "robot": robot_type, **(env_args or {})})
    raise ValueError(f"format must be one of {list(FORMATS)}, got {format!r}")


def load_dataset(path: str | Path) -> list[Episode]:
    """Every episode of a dataset in either format (a directory is LeRobot, a file HDF5)."""
    path = Path(path)
    return load_lerobot(path) if path.is_dir() else load_robomimic(path)

"""Episodes as a robomimic-style HDF5 file, written and read with h5py.

Layout::

    data                      attrs: total (frames), env_args (JSON)
    data/demo_<i>             attrs: num_samples, model_file (MJCF text), task, success, seed
    data/demo_<i>/obs/<key>   (N, k) observations; ``<camera>_image`` (N, H, W, 3) uint8
    data/demo_<i>/actions     (N, k) commanded joint positions and gripper commands
    data/demo_<i>/action_<key> further action arrays (teleop EE targets)
    data/demo_<i>/rewards     (N,) sparse: 1 on the last frame of a success
    data/demo_<i>/dones       (N,) 1 on the last frame
    data/demo_<i>/states      (N, S) flat MuJoCo integration state
    data/demo_<i>/timestamps  (N,) seconds since the episode began
    mask/successes            names of the successful demos
"""

from __future__ import annotations

import json
import logging
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from mj_manipulator.datasets.episode import Episode

logger = logging.getLogger(__name__)


def _h5py() -> Any:
    import h5py

    return h5py


class RobomimicWriter:
    """Appends episodes as ``data/demo_<i>`` groups of one HDF5 file."""

    def __init__(
        self, path: str | Path, *, env_args: dict[str, Any] | None = None, compression: str = "gzip"
    ) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.env_args = dict(env_args or {})
        self.compression = compression
        self._file = _h5py().File(self.path, "w-")
        self._data = self._file.create_group("data")
        self.total = 0
        self.count = 0
        self.successes: list[str] = []

    def _dataset(self, group: Any, name: str, values: np.ndarray) -> None:
        compress = self.compression if values.size > 256 else None
        group.create_dataset(name, data=values, compression=compress)

    def add_episode(self, episode: Episode) -> str:
        """Append one episode; returns its group name (``demo_<i>``)."""
        name = f"demo_{self.count}"
        demo = self._data.create_group(name)
        obs = demo.create_group("obs")
        for key, arr in episode.observations.items():
            self._dataset(obs, key, arr)
            obs[key].attrs["names"] = json.dumps(episode.feature_names("obs", key))
        for key, arr in episode.actions.items():
            target = "actions" if key == "joint_pos" else f"action_{key}"
            self._dataset(demo, target, arr)
            demo[target].attrs["names"] = json.dumps(episode.feature_names("action", key))
        self._dataset(demo, "rewards", episode.rewards)
        self._dataset(demo, "dones", episode.dones)
        self._dataset(demo, "timestamps", episode.timestamps)
        if episode.states is not None:
            self._dataset(demo, "states", episode.states)
        demo.attrs["num_samples"] = episode.num_frames
        demo.attrs["model_file"] = episode.model_xml or ""
        demo.attrs["task"] = episode.task
        demo.attrs["success"] = bool(episode.success)
        demo.attrs["seed"] = -1 if episode.seed is None else int(episode.seed)
        for camera, frames in episode.images.items():  # robomimic's image observations
            obs.create_dataset(f"{camera}_image", data=frames, compression=self.compression)
        self.total += episode.num_frames
        self.count += 1
        if episode.success:
            self.successes.append(name)
        return name

    def close(self) -> Path:
        """Write the file-level attributes and close the file; returns its path."""
        if self._file.id.valid:
            self._data.attrs["total"] = self.total
            self._data.attrs["env_args"] = json.dumps(self.env_args)
            mask = self._file.create_group("mask")
            mask.create_dataset("successes", data=np.array(self.successes, dtype="S"))
            self._file.close()
        return self.path

    def __enter__(self) -> RobomimicWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def write_robomimic(episodes: Iterable[Episode], path: str | Path, **kwargs: Any) -> Path:
    """Write ``episodes`` to a new robomimic-style HDF5 file (see :class:`RobomimicWriter`)."""
    with RobomimicWriter(path, **kwargs) as writer:
        for episode in episodes:
            writer.add_episode(episode)
    return Path(path)


def _names(dataset: Any) -> list[str] | None:
    text = dataset.attrs.get("names")
    return None if text is None else list(json.loads(text))


def load_robomimic(path: str | Path) -> list[Episode]:
    """Read every ``data/demo_<i>`` of a file written by :class:`RobomimicWriter`."""
    episodes = []
    with _h5py().File(Path(path), "r") as f:
        data = f["data"]
        demos = sorted(data, key=lambda n: int(n.split("_")[1]))
        for name in demos:
            demo = data[name]
            keys = [k for k in demo["obs"] if not k.endswith("_image")]
            obs = {k: np.asarray(demo["obs"][k][()], dtype=float) for k in keys}
            names = {f"obs/{k}": _names(demo["obs"][k]) for k in keys}
            images = {
                k[: -len("_image")]: np.asarray(demo["obs"][k][()], dtype=np.uint8)
                for k in demo["obs"]
                if k.endswith("_image")
            }
            actions = {"joint_pos": np.asarray(demo["actions"][()], dtype=float)}
            names["action/joint_pos"] = _names(demo["actions"])
            for key in demo:
                if key.startswith("action_"):
                    actions[key[len("action_") :]] = np.asarray(demo[key][()], dtype=float)
                    names[f"action/{key[len('action_') :]}"] = _names(demo[key])
            seed = int(demo.attrs.get("seed", -1))
            episodes.append(
                Episode(
                    timestamps=np.asarray(demo["timestamps"][()], dtype=float),
                    observations=obs,
                    actions=actions,
                    names={k: v for k, v in names.items() if v is not None},
                    states=np.asarray(demo["states"][()]) if "states" in demo else None,
                    task=str(demo.attrs.get("task", "")),
                    success=bool(demo.attrs.get("success", False)),
                    seed=None if seed < 0 else seed,
                    model_xml=str(demo.attrs.get("model_file", "")) or None,
                    images=images,
                )
            )
    return episodes


def read_env_args(path: str | Path) -> dict[str, Any]:
    """The ``data`` group's ``env_args`` (JSON) and ``total`` of a robomimic-style file."""
    with _h5py().File(Path(path), "r") as f:
        attrs = f["data"].attrs
        return {"env_args": json.loads(attrs["env_args"]), "total": int(attrs["total"])}

"""One demonstration episode: per-frame observations and actions, plus what it was."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: Observation keys a recorder fills (each an (N, k) float array).
OBSERVATION_KEYS = ("joint_pos", "joint_vel", "ee_pose", "gripper", "object_poses")
#: Action keys: commanded joint positions and gripper commands (always), teleop EE targets.
ACTION_KEYS = ("joint_pos", "ee_target_pose", "ee_target_twist")


@dataclass
class Episode:
    """Frames sampled from one run or teleop session, and the run's metadata.

    ``observations`` and ``actions`` map a key to an ``(N, k)`` float64 array (one row per
    frame); ``names`` gives the k component names of each key (``"obs/<key>"`` and
    ``"action/<key>"``). ``states`` is the flat MuJoCo integration state per frame (for
    replay). ``success`` is the run's verdict; rewards and dones derive from it.
    """

    timestamps: np.ndarray
    observations: dict[str, np.ndarray]
    actions: dict[str, np.ndarray]
    names: dict[str, list[str]] = field(default_factory=dict)
    states: np.ndarray | None = None
    task: str = ""
    success: bool = False
    seed: int | None = None
    model_xml: str | None = None
    images: dict[str, np.ndarray] = field(default_factory=dict)
    """Camera frames per camera, ``(N, H, W, 3)`` uint8 (only when rendering was available)."""
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.timestamps = np.asarray(self.timestamps, dtype=float).reshape(-1)
        n = len(self.timestamps)
        for group, arrays in (("observations", self.observations), ("actions", self.actions)):
            for key, value in list(arrays.items()):
                arr = np.asarray(value, dtype=float)
                arr = arr.reshape(n, -1) if arr.size or n else arr.reshape(0, 0)
                if arr.shape[0] != n:
                    raise ValueError(f"{group}[{key!r}] has {arr.shape[0]} rows, expected {n}")
                arrays[key] = arr
        if self.states is not None:
            self.states = np.asarray(self.states, dtype=float).reshape(n, -1)

    @property
    def num_frames(self) -> int:
        """Frames in the episode."""
        return len(self.timestamps)

    @property
    def rewards(self) -> np.ndarray:
        """Sparse reward: 1 on the last frame of a successful episode, else 0."""
        out = np.zeros(self.num_frames)
        if self.success and self.num_frames:
            out[-1] = 1.0
        return out

    @property
    def dones(self) -> np.ndarray:
        """1 on the last frame, else 0."""
        out = np.zeros(self.num_frames, dtype=np.int64)
        if self.num_frames:
            out[-1] = 1
        return out

    def feature_names(self, group: str, key: str) -> list[str]:
        """Component names of one array (``group`` is ``"obs"`` or ``"action"``)."""
        arrays = self.observations if group == "obs" else self.actions
        width = arrays[key].shape[1]
        names = self.names.get(f"{group}/{key}")
        if names and len(names) == width:
            return list(names)
        return [f"{key}_{i}" for i in range(width)]


def pose_components(prefix: str) -> list[str]:
    """Component names of a pose stored as position + wxyz quaternion."""
    return [f"{prefix}.{c}" for c in ("x", "y", "z", "qw", "qx", "qy", "qz")]

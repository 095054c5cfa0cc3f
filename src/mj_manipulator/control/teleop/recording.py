"""Teleop recordings: one frame per control step, written to and read from ``.npz`` files."""

from __future__ import annotations

import json
import logging
import time as _time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mj_manipulator.control.teleop.config import TeleopState

logger = logging.getLogger(__name__)

#: Identifies the ``.npz`` layout written by :func:`save_recording`.
RECORDING_FORMAT = "mj_manipulator.teleop_recording"
RECORDING_VERSION = 1
#: Arrays every recording file holds (besides ``metadata``).
_RECORDING_ARRAYS = (
    "t",
    "q",
    "q_command",
    "ee_pose",
    "gripper",
    "target_pose",
    "target_twist",
    "twist_in_hand",
    "state",
)


@dataclass(frozen=True)
class TeleopFrame:
    """One recorded control step: what was measured, what was asked, what was commanded.

    ``q``, ``ee_pose`` and ``gripper`` are measured at ``time`` before the step's command;
    ``q_command`` is the joint target the step sent (the action). ``target_pose`` /
    ``target_twist`` are the operator's live input (None when there was none), the twist in
    the axes named by ``twist_frame`` ("world" or "hand").
    """

    time: float
    q: np.ndarray
    q_command: np.ndarray
    ee_pose: np.ndarray
    gripper: float
    target_pose: np.ndarray | None
    target_twist: np.ndarray | None
    state: TeleopState
    twist_frame: str = "world"


@dataclass
class TeleopRecording:
    """Frames loaded from a recording file, with its metadata; iterates like the frame list."""

    frames: list[TeleopFrame]
    metadata: dict[str, Any]

    def __len__(self) -> int:
        return len(self.frames)

    def __iter__(self) -> Iterator[TeleopFrame]:
        return iter(self.frames)

    def __getitem__(self, index: int) -> TeleopFrame:
        return self.frames[index]


def frames_to_arrays(frames: Sequence[TeleopFrame], dof: int | None = None) -> dict[str, Any]:
    """The recording arrays (see :func:`save_recording`) of a list of frames."""
    n = len(frames)
    if dof is None:
        dof = len(frames[0].q) if n else 0
    out = {
        "t": np.array([f.time for f in frames], dtype=float).reshape(n),
        "q": np.array([f.q for f in frames], dtype=float).reshape(n, dof),
        "q_command": np.array([f.q_command for f in frames], dtype=float).reshape(n, dof),
        "ee_pose": np.array([f.ee_pose for f in frames], dtype=float).reshape(n, 4, 4),
        "gripper": np.array([f.gripper for f in frames], dtype=float).reshape(n),
        "target_pose": np.full((n, 4, 4), np.nan),
        "target_twist": np.full((n, 6), np.nan),
        "twist_in_hand": np.array([f.twist_frame == "hand" for f in frames], dtype=bool),
        "state": np.array([int(f.state) for f in frames], dtype=np.int8).reshape(n),
    }
    for i, f in enumerate(frames):
        if f.target_pose is not None:
            out["target_pose"][i] = f.target_pose
        if f.target_twist is not None:
            out["target_twist"][i] = f.target_twist
    return out


def save_recording(
    frames: Sequence[TeleopFrame], path: str | Path, *, metadata: dict[str, Any] | None = None
) -> Path:
    """Write frames to a compressed ``.npz`` that numpy alone can read; returns the path.

    Arrays: ``t`` (N,), ``q`` (N, dof), ``q_command`` (N, dof), ``ee_pose`` (N, 4, 4),
    ``gripper`` (N,), ``target_pose`` (N, 4, 4, NaN when none), ``target_twist`` (N, 6,
    NaN when none), ``twist_in_hand`` (N,) bool (the twist is in hand axes), ``state`` (N,)
    int8 codes of :class:`TeleopState`, and ``metadata``: a
    JSON string (``json.loads(str(npz["metadata"]))``) with the format name and version,
    the state code names and whatever ``metadata`` adds (e.g.
    :meth:`TeleopController.recording_metadata`).
    """
    frames = list(frames)
    for i, f in enumerate(frames):
        if not isinstance(f, TeleopFrame):
            raise TypeError(f"frames[{i}] must be a TeleopFrame, got {type(f).__name__}")
    user = dict(metadata or {})
    dof = len(frames[0].q) if frames else len(user.get("joint_names", []))
    arrays = frames_to_arrays(frames, dof)
    meta = {
        **user,
        "format": RECORDING_FORMAT,
        "version": RECORDING_VERSION,
        "frames": len(frames),
        "dof": dof,
        "state_codes": {str(int(s)): s.name for s in TeleopState},
        "saved_at": _time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    try:
        text = json.dumps(meta)
    except TypeError as exc:
        raise TypeError(f"metadata must be JSON-serialisable: {exc}") from exc
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, metadata=np.array(text), **arrays)
    logger.info("saved %d teleop frames to %s", len(frames), path)
    return path


def load_recording(path: str | Path) -> TeleopRecording:
    """Read a file written by :func:`save_recording` back into frames and metadata."""
    path = Path(path)
    with np.load(path, allow_pickle=False) as npz:
        missing = [k for k in (*_RECORDING_ARRAYS, "metadata") if k not in npz.files]
        if missing:
            raise ValueError(f"{path} is not a teleop recording (missing arrays {missing})")
        metadata = json.loads(str(npz["metadata"]))
        if metadata.get("format") != RECORDING_FORMAT:
            raise ValueError(f"{path} has format {metadata.get('format')!r}, not a recording")
        arrays = {k: npz[k] for k in _RECORDING_ARRAYS}
    frames = []
    for i in range(arrays["t"].shape[0]):
        pose = arrays["target_pose"][i]
        twist = arrays["target_twist"][i]
        frames.append(
            TeleopFrame(
                time=float(arrays["t"][i]),
                q=arrays["q"][i].copy(),
                q_command=arrays["q_command"][i].copy(),
                ee_pose=arrays["ee_pose"][i].copy(),
                gripper=float(arrays["gripper"][i]),
                target_pose=None if np.isnan(pose).any() else pose.copy(),
                target_twist=None if np.isnan(twist).any() else twist.copy(),
                state=TeleopState(int(arrays["state"][i])),
                twist_frame="hand" if arrays["twist_in_hand"][i] else "world",
            )
        )
    return TeleopRecording(frames, metadata)

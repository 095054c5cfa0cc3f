"""Camera video: whether frames can be rendered here, and MP4 encoding/decoding (PyAV).

Offscreen MuJoCo rendering needs EGL, OSMesa or a display; :func:`rendering_available`
probes for it once. Writing frames as video needs PyAV (the ``video`` extra).
"""

from __future__ import annotations

import functools
import logging
import subprocess
import sys
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

logger = logging.getLogger(__name__)

_PROBE = """
import mujoco
m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size="0.1"/></worldbody></mujoco>')
r = mujoco.Renderer(m, 16, 16)
r.update_scene(mujoco.MjData(m))
r.render()
print("ok")
"""


@functools.cache
def rendering_available(timeout: float = 60.0) -> bool:
    """True when a MuJoCo offscreen renderer works in this environment (probed once).

    The probe runs in a child process, so a GL stack that crashes instead of raising
    cannot take this one down.
    """
    try:
        proc = subprocess.run(
            [sys.executable, "-c", _PROBE],
            capture_output=True,
            text=True,
            timeout=timeout,
            check=False,
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        logger.info("offscreen rendering probe failed: %s", exc)
        return False
    ok = proc.returncode == 0 and proc.stdout.strip().endswith("ok")
    if not ok:
        logger.info("offscreen rendering is not available (probe exit %d)", proc.returncode)
    return ok


#: Codecs tried in order when writing video (the first the local FFmpeg build has).
VIDEO_CODECS = ("libx264", "h264", "mpeg4")


def _av() -> Any:
    try:
        import av
    except ImportError as exc:
        raise ImportError('writing video needs PyAV: pip install "mj-manipulator[video]"') from exc
    return av


def video_encoding_available() -> bool:
    """True when PyAV is installed (camera frames can be written as MP4)."""
    try:
        _av()
    except ImportError:
        return False
    return True


def _codec_name(av: Any) -> str:
    for name in VIDEO_CODECS:
        try:
            av.codec.Codec(name, "w")
        except Exception:  # not in this FFmpeg build
            continue
        return name
    raise RuntimeError(f"none of the video codecs {VIDEO_CODECS} is available")


def encode_video(frames: np.ndarray, path: str | Path, fps: float) -> dict[str, Any]:
    """Write (N, H, W, 3) uint8 frames as an MP4 (yuv420p); returns LeRobot's video info."""
    av = _av()
    frames = np.asarray(frames)
    if frames.ndim != 4 or frames.shape[3] != 3 or frames.dtype != np.uint8:
        raise ValueError(f"frames must be (N, H, W, 3) uint8, got {frames.shape} {frames.dtype}")
    n, height, width, _ = frames.shape
    if height % 2 or width % 2:
        raise ValueError(f"frame height and width must be even for yuv420p, got {height}x{width}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    codec = _codec_name(av)
    rate = Fraction(fps).limit_denominator(1000)
    with av.open(str(path), "w") as container:
        stream = container.add_stream(codec, rate=rate)
        stream.width, stream.height, stream.pix_fmt = width, height, "yuv420p"
        for image in frames:
            frame = av.VideoFrame.from_ndarray(image, format="rgb24")
            for packet in stream.encode(frame):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)
    return {
        "video.height": height,
        "video.width": width,
        "video.codec": codec,
        "video.pix_fmt": "yuv420p",
        "video.is_depth_map": False,
        "video.fps": fps,
        "video.channels": 3,
        "video.frames": n,
        "has_audio": False,
    }


def decode_video(path: str | Path) -> np.ndarray:
    """Every frame of a video file as (N, H, W, 3) uint8 RGB."""
    av = _av()
    with av.open(str(path), "r") as container:
        frames = [f.to_ndarray(format="rgb24") for f in container.decode(video=0)]
    if not frames:
        return np.zeros((0, 0, 0, 3), dtype=np.uint8)
    return np.stack(frames)

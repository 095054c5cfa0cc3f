"""Configuration of the web viewer: where it listens, how often it updates, what it draws."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mj_manipulator.core import validation as check


@dataclass
class WebViewerConfig:
    """Where the viewer listens and how often it updates."""

    host: str = "127.0.0.1"
    #: Preferred port; a busy one makes viser take the next free port (see ``WebViewer.port``).
    port: int = 8080
    scene_rate_hz: float = 30.0
    copy_rate_hz: float = 60.0
    status_rate_hz: float = 5.0
    record_dir: str | Path = "."
    grid: bool = True
    #: Meshes cast and receive shadows (an extra render pass; slow in software WebGL).
    shadows: bool = False
    #: Merge mesh vertices closer than this (m) to send fewer triangles (0: full detail).
    #: 0.005 roughly thirds the Franka's 136k triangles for software-rendered browsers.
    mesh_cell: float = 0.0
    title: str = "mj_manipulator"
    jog_seconds: float = 0.5

    def __post_init__(self) -> None:
        self.port = check.integer(self.port, "port", minimum=0)
        for name in ("scene_rate_hz", "copy_rate_hz", "status_rate_hz", "jog_seconds"):
            setattr(self, name, check.positive(getattr(self, name), name))
        self.mesh_cell = check.non_negative(self.mesh_cell, "mesh_cell")


def config_from_args(args: Any) -> WebViewerConfig:
    """The config of the CLI flags ``--host``, ``--port`` and ``--record-dir`` (if present)."""
    defaults = WebViewerConfig()
    return WebViewerConfig(
        host=getattr(args, "host", defaults.host),
        port=getattr(args, "port", defaults.port),
        record_dir=getattr(args, "record_dir", defaults.record_dir),
    )

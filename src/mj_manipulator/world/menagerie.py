"""Locate MuJoCo Menagerie models through the ``mujoco-menagerie`` package."""

from __future__ import annotations

import logging
import os
from pathlib import Path

logger = logging.getLogger(__name__)

_HINT = (
    "Set MENAGERIE_ROOT to a local MuJoCo Menagerie checkout "
    "(e.g. export MENAGERIE_ROOT=$(realpath ../shared/menagerie)), "
    "or allow mujoco-menagerie to download models."
)


class MenagerieNotFoundError(FileNotFoundError):
    """Raised when a Menagerie model cannot be found locally or downloaded."""


def menagerie_root() -> Path | None:
    """The local Menagerie tree named by ``MENAGERIE_ROOT``, or None when unset or missing."""
    root = os.environ.get("MENAGERIE_ROOT")
    if not root:
        return None
    path = Path(root).expanduser()
    return path if path.is_dir() else None


def menagerie_model_dir(name: str) -> Path:
    """Folder of one Menagerie model (e.g. ``"franka_emika_panda"``)."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"name must be a Menagerie model folder name, got {name!r}")
    root = menagerie_root()
    if root is not None and (root / name).is_dir():
        return root / name
    try:
        import mujoco_menagerie
    except ImportError as exc:  # pragma: no cover - hard dependency
        raise MenagerieNotFoundError(f"mujoco-menagerie is not installed. {_HINT}") from exc
    try:
        robot = mujoco_menagerie.get(name)
    except Exception as exc:
        known = ", ".join(mujoco_menagerie.names()[:12])
        raise MenagerieNotFoundError(
            f"unknown Menagerie model {name!r} (known include: {known}, ...)"
        ) from exc
    try:
        path = Path(robot.path(progress=None))
    except Exception as exc:
        raise MenagerieNotFoundError(
            f"Menagerie model {name!r} is not available: {exc}. {_HINT}"
        ) from exc
    if not path.is_dir():
        raise MenagerieNotFoundError(
            f"Menagerie model {name!r} resolved to missing {path}. {_HINT}"
        )
    return path


def menagerie_file(name: str, filename: str) -> Path:
    """Path of one file inside a Menagerie model folder, e.g. ``panda.xml``."""
    path = menagerie_model_dir(name) / filename
    if not path.is_file():
        options = sorted(p.name for p in path.parent.glob("*.xml"))
        raise MenagerieNotFoundError(
            f"{filename!r} not found in {path.parent}; XML files: {options}"
        )
    return path


def menagerie_scene(name: str) -> Path:
    """Path of a Menagerie model's ``scene.xml``."""
    return menagerie_file(name, "scene.xml")


def menagerie_available(name: str = "franka_emika_panda") -> bool:
    """True when ``name`` resolves without error (tests use this to skip cleanly)."""
    try:
        menagerie_model_dir(name)
    except MenagerieNotFoundError:
        return False
    return True

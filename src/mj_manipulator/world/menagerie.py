"""Locate MuJoCo Menagerie models: ``MENAGERIE_ROOT``, the ``mujoco-menagerie`` cache, a download.

Three places are tried in order. ``MENAGERIE_ROOT`` (a local Menagerie checkout), when set,
is the only one, as in the ``mujoco-menagerie`` package itself. Otherwise a model already
published in the package's cache is used, and a missing one is downloaded, but only after a
quick probe of the download host (:data:`DOWNLOAD_PROBE_TIMEOUT` seconds, once per process
and host): without it an offline machine waits through the package's three retries (about
7 s) for every model before failing.
"""

from __future__ import annotations

import logging
import os
import socket
import threading
import urllib.parse
from dataclasses import dataclass
from pathlib import Path

logger = logging.getLogger(__name__)

_HINT = "Set MENAGERIE_ROOT to a local MuJoCo Menagerie checkout, or use model='builtin'."
#: Seconds the reachability probe of the download host may take (DNS lookup included).
DOWNLOAD_PROBE_TIMEOUT = 2.0
#: Where a model was found: a local checkout, the package cache, or downloaded just now.
ORIGINS = ("MENAGERIE_ROOT", "cache", "download")

_probed: dict[tuple[str, int], bool] = {}
_probe_lock = threading.Lock()


class MenagerieNotFoundError(FileNotFoundError):
    """Raised when a Menagerie model cannot be found locally or downloaded."""

    def __init__(self, reason: str, *, hint: bool = True) -> None:
        super().__init__(f"{reason}. {_HINT}" if hint else reason)
        #: What went wrong, without the advice on how to fix it.
        self.reason = reason


@dataclass(frozen=True)
class MenagerieLocation:
    """One Menagerie model folder and where it was found (one of :data:`ORIGINS`)."""

    path: Path
    origin: str


def menagerie_root() -> Path | None:
    """The local Menagerie tree named by ``MENAGERIE_ROOT``, or None when unset or missing."""
    root = os.environ.get("MENAGERIE_ROOT")
    if not root:
        return None
    path = Path(root).expanduser()
    return path if path.is_dir() else None


def download_host() -> tuple[str, int] | None:
    """(host, port) models are downloaded from (``MENAGERIE_BASE_URL`` honoured); None for files."""
    import mujoco_menagerie

    url = urllib.parse.urlsplit(mujoco_menagerie.Cache().base_url)
    if url.scheme not in ("http", "https") or not url.hostname:
        return None
    try:
        port = url.port
    except ValueError:
        port = None
    return url.hostname, port or (443 if url.scheme == "https" else 80)


def _connects(host: str, port: int, timeout: float) -> bool:
    """True when a TCP connection to ``host:port`` opens within ``timeout`` seconds."""
    outcome: list[bool] = []

    def probe() -> None:
        try:
            socket.create_connection((host, port), timeout=timeout).close()
            outcome.append(True)
        except OSError:
            outcome.append(False)

    # getaddrinfo ignores socket timeouts, so the whole probe runs on a thread we stop waiting for
    thread = threading.Thread(target=probe, name="menagerie-probe", daemon=True)
    thread.start()
    thread.join(timeout)
    return bool(outcome and outcome[0])


def download_host_reachable(timeout: float = DOWNLOAD_PROBE_TIMEOUT) -> bool:
    """Whether the Menagerie download host answers within ``timeout`` s (remembered per host)."""
    host = download_host()
    if host is None:
        return True
    with _probe_lock:
        if host not in _probed:
            _probed[host] = _connects(*host, timeout)
            if not _probed[host]:
                logger.debug("Menagerie download host %s:%d is unreachable", *host)
        return _probed[host]


def locate_menagerie_model(name: str, *, download: bool = True) -> MenagerieLocation:
    """Folder of one Menagerie model (e.g. ``"franka_emika_panda"``) and where it came from."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"name must be a Menagerie model folder name, got {name!r}")
    root = menagerie_root()
    if root is not None and (root / name).is_dir():
        return MenagerieLocation(root / name, "MENAGERIE_ROOT")
    import mujoco_menagerie

    try:
        robot = mujoco_menagerie.get(name)
    except mujoco_menagerie.MenagerieError as exc:
        known = ", ".join(mujoco_menagerie.names()[:12])
        raise MenagerieNotFoundError(
            f"unknown Menagerie model {name!r} (known include: {known}, ...)", hint=False
        ) from exc
    if os.environ.get("MENAGERIE_ROOT"):
        what = "has no folder" if root is not None else "is not a folder, so it has no model"
        raise MenagerieNotFoundError(f"MENAGERIE_ROOT {what} {name!r}")
    cache = mujoco_menagerie.Cache()
    if cache.is_cached(robot):
        return MenagerieLocation(cache.model_path(robot), "cache")
    if not download:
        raise MenagerieNotFoundError(
            f"Menagerie model {name!r} is not in the mujoco-menagerie cache"
        )
    if not download_host_reachable():
        host = download_host()
        where = f"{host[0]} is" if host else "the download host is"
        raise MenagerieNotFoundError(
            f"Menagerie model {name!r} is not in the mujoco-menagerie cache and {where} unreachable"
        )
    try:
        path = Path(robot.path(cache, progress=None))
    except (mujoco_menagerie.MenagerieError, OSError) as exc:
        raise MenagerieNotFoundError(
            f"Menagerie model {name!r} could not be downloaded ({type(exc).__name__}: {exc})"
        ) from exc
    logger.info("downloaded Menagerie model %r", name)
    return MenagerieLocation(path, "download")


def menagerie_model_dir(name: str, *, download: bool = True) -> Path:
    """Folder of one Menagerie model (e.g. ``"franka_emika_panda"``)."""
    return locate_menagerie_model(name, download=download).path


def menagerie_file(name: str, filename: str) -> Path:
    """Path of one file inside a Menagerie model folder, e.g. ``panda.xml``."""
    path = menagerie_model_dir(name) / filename
    if not path.is_file():
        options = sorted(p.name for p in path.parent.glob("*.xml"))
        raise MenagerieNotFoundError(
            f"{filename!r} not found in Menagerie model {name!r}; XML files: {options}",
            hint=False,
        )
    return path


def menagerie_scene(name: str) -> Path:
    """Path of a Menagerie model's ``scene.xml``."""
    return menagerie_file(name, "scene.xml")


def menagerie_available(name: str = "franka_emika_panda", *, download: bool = True) -> bool:
    """True when ``name`` resolves without error (tests use this to choose their models)."""
    try:
        locate_menagerie_model(name, download=download)
    except MenagerieNotFoundError:
        return False
    return True

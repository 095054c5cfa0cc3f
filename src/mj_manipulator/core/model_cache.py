"""A disk cache of compiled MuJoCo models, keyed by everything the compiler reads.

Compiling the Menagerie Franka scene takes 0.6-0.9 s (mesh decoding and convex hulls);
loading the same model from MuJoCo's binary format takes 0.05-0.08 s. Inside
:func:`enabled` (the bundled robots of :mod:`mj_manipulator.apps.robots` use it),
:func:`compile_spec` looks the spec up in a cache directory and compiles only on a miss.

The key is a SHA-256 over the spec's content: every public, non-callable attribute of
every listed element (bodies in tree order, frames, geoms, joints, meshes, tendons with
their wraps, actuators, keyframes, ...; the tree by the names in each body's child lists),
of the option, visual, statistic and compiler structs, the in-memory assets, and the size
and modification time of every file an element names (meshes, textures, height fields,
skins), plus the versions of MuJoCo, of this package and of the cache format. Element ids,
which compiling assigns, are left out, and so are the objects an attribute returns that
are not values (a body's ``parent``, plugins, default classes: see :data:`_READ_STRUCTS`).
A spec whose files cannot all be found is compiled without the cache.

The directory is ``$MJM_CACHE_DIR``, else ``$XDG_CACHE_HOME/mj_manipulator/models``, else
``~/.cache/mj_manipulator/models``; the :data:`MAX_ENTRIES` most recently used models are
kept. ``MJM_MODEL_CACHE=0`` turns the cache off everywhere, ``=1`` on everywhere.
"""

from __future__ import annotations

import contextlib
import contextvars
import functools
import hashlib
import importlib.metadata
import logging
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

logger = logging.getLogger(__name__)

#: Bumped whenever the key or the file layout changes (old entries are then misses).
CACHE_FORMAT = 1
#: Models kept in the cache directory (least recently used ones are deleted).
MAX_ENTRIES = 8
#: Models larger than this (bytes) are not stored.
MAX_MODEL_BYTES = 512 * 1024 * 1024

_ENABLED: contextvars.ContextVar[bool] = contextvars.ContextVar("mjm_model_cache", default=False)
#: Spec-level lists of elements, each hashed in order.
_ELEMENT_LISTS = (
    "bodies", "frames", "geoms", "joints", "sites", "cameras", "lights", "meshes", "skins",
    "hfields", "textures", "materials", "pairs", "excludes", "equalities", "tendons",
    "actuators", "sensors", "numerics", "texts", "tuples", "keys", "plugins", "flexes",
)  # fmt: skip
_STRUCTS = ("option", "visual", "stat", "compiler")
#: Element attributes naming files (resolved against the model, mesh or texture folder).
_FILE_ATTRIBUTES = {
    "meshes": "meshdir", "skins": "meshdir", "hfields": "", "textures": "texturedir",
}  # fmt: skip
#: Not keyed: ids and signatures (compiling assigns them), source line info, and the
#: default class an element was made from (its values are in the element; reading the
#: class through the element crashes MuJoCo's bindings).
_SKIPPED = {"id", "signature", "info", "classname", "childclass"}
_MAX_DEPTH = 6


def cache_dir() -> Path:
    """The directory cached models live in (see the module docstring)."""
    explicit = os.environ.get("MJM_CACHE_DIR")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "mj_manipulator" / "models"


def is_enabled() -> bool:
    """True when :func:`compile_spec` uses the cache here (environment variable first)."""
    forced = os.environ.get("MJM_MODEL_CACHE", "").strip().lower()
    if forced in ("0", "false", "no", "off"):
        return False
    if forced in ("1", "true", "yes", "on"):
        return True
    return _ENABLED.get()


@contextlib.contextmanager
def enabled(on: bool = True) -> Iterator[None]:
    """Use (or, with ``on=False``, do not use) the cache for compiles inside the block."""
    token = _ENABLED.set(on)
    try:
        yield
    finally:
        _ENABLED.reset(token)


# ---------------------------------------------------------------------- the key
#: Structs whose fields are read (nested value structs of the option, visual, statistic and
#: compiler, orientations, tendon wraps). Any other object an attribute returns - another
#: element such as a body's ``parent``, a plugin, a default class - is never touched: the
#: bindings hand out wrappers of null pointers for some of them, and reading one crashes.
#: Elements are keyed where they are listed (``spec.bodies``, ...), the tree by the names
#: in each body's child lists.
_READ_STRUCTS = {
    "MjOption", "MjVisual", "Global", "Quality", "Headlight", "Map", "Scale", "Rgba",
    "MjVisualHeadlight", "MjVisualRgba", "MjStatistic", "MjsCompiler", "MjLROpt",
    "MjsOrientation", "MjsWrap",
}  # fmt: skip
#: Element types whose name is read where a wrap or a child list refers to them.
_NAMED_ELEMENTS = {
    "MjsBody", "MjsGeom", "MjsJoint", "MjsSite", "MjsCamera", "MjsLight", "MjsFrame",
}  # fmt: skip


class _Encoder:
    """Feeds a canonical text form of spec values into a hash."""

    def __init__(self) -> None:
        self.hash = hashlib.sha256()
        self._names: dict[type, list[str]] = {}

    def text(self, value: str) -> None:
        """Add one token."""
        self.hash.update(value.encode())
        self.hash.update(b"\0")

    def _attributes(self, obj: Any) -> list[str]:
        kind = type(obj)
        names = self._names.get(kind)
        if names is None:
            names = []
            for name in dir(obj):
                if name.startswith("_") or name in _SKIPPED:
                    continue
                try:
                    value = getattr(obj, name)
                except Exception:  # write-only or unavailable attributes
                    continue
                if not callable(value) and type(value).__name__ != "MjsCompiler":
                    names.append(name)  # per-element compilers repeat spec.compiler
            self._names[kind] = names
        return names

    def value(self, value: Any, depth: int = 0) -> None:
        """Encode a value of an allowed type; anything else by its type name only."""
        kind = type(value)
        name = kind.__name__
        if value is None or isinstance(value, (bool, int, float, str)):
            self.text(repr(value))
        elif isinstance(value, np.ndarray):
            self.text(f"{value.dtype.str}{value.shape}")
            self.hash.update(np.ascontiguousarray(value).tobytes())
        elif isinstance(value, (bytes, bytearray)):
            self.hash.update(bytes(value))
        elif kind.__module__ == "mujoco._enums":
            self.text(f"{name}={int(value)}")
        elif name.endswith("Vec") and kind.__module__ == "mujoco._specs":
            # MjDoubleVec, MjIntVec, MjStringVec, ...; list() on these takes ~0.2 ms
            self.value([value[i] for i in range(len(value))], depth)
        elif name == "MjsTendonPath":
            self.value([value[i] for i in range(len(value))], depth)  # its MjsWrap items
        elif isinstance(value, dict):
            for key in sorted(value):
                self.text(repr(key))
                self.value(value[key], depth + 1)
        elif isinstance(value, (list, tuple)):
            self.text(f"[{len(value)}")
            for item in value:
                self.value(item, depth + 1)
            self.text("]")
        elif name in _NAMED_ELEMENTS and depth > 0:
            self.text(f"<{name} {value.name!r}>")  # listed in a body or named by a wrap
        elif name in _READ_STRUCTS and depth < _MAX_DEPTH:
            self.struct(value, depth + 1)
        else:
            self.text(f"<{name}>")

    def struct(self, obj: Any, depth: int = 0) -> None:
        """Encode every public, non-callable attribute of ``obj``."""
        self.text(type(obj).__name__)
        for name in self._attributes(obj):
            self.text(name)
            try:
                self.value(getattr(obj, name), depth)
            except Exception as exc:  # an attribute that cannot be read in this state
                self.text(f"!{type(exc).__name__}")


def _referenced_files(spec: mujoco.MjSpec) -> list[Path] | None:
    """Files the spec's elements name, or None when one of them cannot be found."""
    root = Path(spec.modelfiledir or ".")
    files = []
    for kind, folder_attribute in _FILE_ATTRIBUTES.items():
        folder = getattr(spec, folder_attribute, "") if folder_attribute else ""
        for element in getattr(spec, kind):
            names = [getattr(element, "file", "")]
            names += [n for n in getattr(element, "cubefiles", []) or [] if n]
            for name in names:
                if not name or name in spec.assets:
                    continue  # in-memory assets are hashed with the spec
                path = Path(name)
                candidates = [path] if path.is_absolute() else [root / folder / path, root / path]
                found = next((p for p in candidates if p.is_file()), None)
                if found is None:
                    return None
                files.append(found.resolve())
    return files


@functools.cache
def _version() -> str:
    """This package's installed version (part of every key)."""
    try:
        return importlib.metadata.version("mj_manipulator")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover - source checkout
        return "unknown"


def spec_key(spec: mujoco.MjSpec) -> str | None:
    """The cache key of ``spec`` (hex), or None when it cannot be keyed."""
    files = _referenced_files(spec)
    if files is None:
        return None
    enc = _Encoder()
    enc.text(f"format {CACHE_FORMAT} mujoco {mujoco.__version__} mj_manipulator {_version()}")
    for name in ("modelname", "meshdir", "texturedir", "strippath", "nkey", "nstack", "memory"):
        enc.text(name)
        enc.value(getattr(spec, name, None))
    for name in _STRUCTS:
        enc.text(name)
        enc.struct(getattr(spec, name))
    enc.text("assets")
    enc.value(dict(spec.assets))
    for kind in _ELEMENT_LISTS:
        enc.text(kind)
        for element in getattr(spec, kind, []):
            enc.struct(element)
    for path in files:
        stat = path.stat()
        enc.text(f"{path} {stat.st_size} {stat.st_mtime_ns}")
    return enc.hash.hexdigest()


# ---------------------------------------------------------------------- the store
def _store(path: Path, model: mujoco.MjModel) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    os.close(fd)
    try:
        mujoco.mj_saveModel(model, tmp, None)
        if os.path.getsize(tmp) > MAX_MODEL_BYTES:
            return
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    entries = sorted(path.parent.glob("*.mjb"), key=lambda p: p.stat().st_mtime, reverse=True)
    for old in entries[MAX_ENTRIES:]:
        with contextlib.suppress(OSError):
            old.unlink()


def compile_spec(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """``spec.compile()``, served from the cache when it is enabled and holds this spec.

    A cache hit leaves ``spec`` uncompiled (element ids unassigned); compile it yourself if
    you need that.
    """
    if not is_enabled():
        return spec.compile()
    try:
        key = spec_key(spec)
    except Exception as exc:  # never let the cache break a compile
        logger.debug("model cache: cannot key this spec (%s)", exc)
        key = None
    if key is None:
        return spec.compile()
    path = cache_dir() / f"{key}.mjb"
    if path.is_file():
        try:
            model = mujoco.MjModel.from_binary_path(str(path))
            os.utime(path)
            logger.debug("model cache: loaded %s", path.name)
            return model
        except Exception as exc:
            logger.warning("model cache: dropping unreadable %s (%s)", path, exc)
            with contextlib.suppress(OSError):
                path.unlink()
    model = spec.compile()
    try:
        _store(path, model)
    except OSError as exc:
        logger.debug("model cache: could not store %s (%s)", path, exc)
    return model

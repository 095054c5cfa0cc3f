"""Where robot models come from: the MuJoCo Menagerie or the built-in models.

Every bundled setup takes ``model="auto" | "menagerie" | "builtin"``:

* ``"menagerie"``: the MuJoCo Menagerie model (meshes, the reference), from ``MENAGERIE_ROOT``,
  the ``mujoco-menagerie`` package cache, or a download; an error when none works;
* ``"builtin"``: the model built in code from primitives (:mod:`mj_manipulator.world.models`),
  same names, kinematics, limits and servos; needs no files and no network;
* ``"auto"`` (the default): the Menagerie when every model asked for is reachable that way,
  otherwise the built-in ones. That choice and its reason are logged once per process
  (INFO for the Menagerie, WARNING for the fallback).

:func:`resolve_model_source` makes the choice for a group of models (an arm and the gripper
attached to it come from the same source); :func:`model_spec` loads one entry point
(``scene`` by default, or the bare robot such as ``"panda"``, ``"2f85"``, ``"hand"``).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Iterable
from typing import Literal

import mujoco

from mj_manipulator.core.validation import choice
from mj_manipulator.world.menagerie import MenagerieNotFoundError, locate_menagerie_model
from mj_manipulator.world.models import builtin_entry_spec, builtin_model_names

logger = logging.getLogger(__name__)

ModelChoice = Literal["auto", "menagerie", "builtin"]
ModelSource = Literal["menagerie", "builtin"]
#: Accepted values of every ``model=`` argument (and the CLI's ``--model``).
MODEL_CHOICES: tuple[str, ...] = ("auto", "menagerie", "builtin")

_ORIGIN_TEXT = {
    "MENAGERIE_ROOT": "from MENAGERIE_ROOT",
    "cache": "from the mujoco-menagerie cache",
    "download": "downloaded by mujoco-menagerie",
}
_announced: set[str] = set()
_announce_lock = threading.Lock()


def _names(names: str | Iterable[str]) -> tuple[str, ...]:
    group = (names,) if isinstance(names, str) else tuple(names)
    if not group or not all(isinstance(n, str) and n for n in group):
        raise ValueError(f"names must be model folder names, got {names!r}")
    return group


def _announce(level: int, message: str) -> None:
    """Log ``message`` once per process."""
    with _announce_lock:
        if message in _announced:
            return
        _announced.add(message)
    logger.log(level, message)


def _menagerie_origins(names: tuple[str, ...]) -> list[str]:
    """Where each of ``names`` is found in the Menagerie (raises MenagerieNotFoundError)."""
    return [locate_menagerie_model(name).origin for name in names]


def resolve_model_source(names: str | Iterable[str], model: str = "auto") -> ModelSource:
    """``"menagerie"`` or ``"builtin"``: the source ``model`` selects for all of ``names``.

    ``names`` are Menagerie folder names (``"kuka_iiwa_14"``, ``("kuka_iiwa_14",
    "robotiq_2f85")``). ``"auto"`` picks the Menagerie only when every name is available
    there and has a built-in fallback otherwise. Raises ``MenagerieNotFoundError`` when
    ``"menagerie"`` is forced and a model is unavailable, ``ValueError`` for a name without a
    built-in model under ``"builtin"`` (or under ``"auto"`` when the Menagerie lacks it).
    """
    model = choice(model, "model", MODEL_CHOICES)
    group = _names(names)
    label = ", ".join(group)
    missing_builtin = [n for n in group if n not in builtin_model_names()]
    if model == "builtin":
        if missing_builtin:
            raise ValueError(
                f"no built-in model for {missing_builtin}; built-in models: "
                f"{', '.join(builtin_model_names())}"
            )
        return "builtin"
    try:
        origins = _menagerie_origins(group)
    except MenagerieNotFoundError as exc:
        if model == "menagerie" or missing_builtin:
            raise
        _announce(
            logging.WARNING,
            f"robot models: built-in ({label}); {exc.reason}. Set MENAGERIE_ROOT to a local "
            "MuJoCo Menagerie checkout for the Menagerie models (model='menagerie' requires them).",
        )
        return "builtin"
    if model == "auto":
        where = " and ".join(sorted({_ORIGIN_TEXT[o] for o in origins}))
        _announce(logging.INFO, f"robot models: MuJoCo Menagerie ({label}, {where})")
    return "menagerie"


def model_spec(name: str, model: str = "auto", *, entry: str | None = None) -> mujoco.MjSpec:
    """A fresh MjSpec of one entry point of robot ``name`` from the source ``model`` selects.

    ``entry`` is a Menagerie entry-point name: None or ``"scene"`` is the robot in its scene
    (floor, lights), ``"panda"`` / ``"iiwa14"`` / ``"ur5e"`` / ``"2f85"`` the bare robot,
    ``"hand"`` the Franka hand alone. Both sources name bodies, joints, actuators and sites
    alike, so the returned spec is edited the same way whichever it came from.
    """
    source = resolve_model_source(name, model)
    if source == "builtin":
        return builtin_entry_spec(name, entry)
    import mujoco_menagerie

    folder = locate_menagerie_model(name).path
    try:
        file = mujoco_menagerie.get(name).entry(entry).file
    except mujoco_menagerie.UnknownRobotError:  # a folder only MENAGERIE_ROOT has
        file = f"{entry or 'scene'}.xml"
    except mujoco_menagerie.MenagerieError as exc:
        raise ValueError(f"Menagerie model {name!r}: {exc}") from exc
    if not (folder / file).is_file():
        raise MenagerieNotFoundError(f"Menagerie model {name!r} has no {file}", hint=False)
    return mujoco.MjSpec.from_file(str(folder / file))


def reset_model_source_log() -> None:
    """Forget which choices were logged, so the next one is logged again (for tests)."""
    with _announce_lock:
        _announced.clear()

"""Find, load and bind scenario modules.

A scenario is a Python module with a module-level ``scene = {...}`` dict (see
:mod:`mj_manipulator.scenarios.spec`) and, optionally, public functions whose first
parameter is ``robot``. Built-in scenarios are the modules of :mod:`mj_manipulator.demos`
that define ``scene``. More are found in extra search locations: directories of ``.py``
files, or importable package names such as ``"my_robot.demos"``; the environment variable
``MJ_MANIPULATOR_SCENARIO_PATH`` (``os.pathsep``-separated) adds more.

Discovery reads files with :mod:`ast` and never imports them, so listing is cheap and a
broken file does not hide the others; :func:`load_scenario` imports the one you ask for.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib
import importlib.util
import inspect
import logging
import os
import sys
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import numpy as np

from mj_manipulator.scenarios.errors import ScenarioLoadError, ScenarioSpecError
from mj_manipulator.scenarios.scene import SceneRecord, apply_scene
from mj_manipulator.scenarios.spec import ScenarioSpec, parse_scene

logger = logging.getLogger(__name__)

BUILTIN_PACKAGE = "mj_manipulator.demos"
"""Package whose modules with a ``scene`` dict are the built-in scenarios."""
SEARCH_PATH_VARIABLE = "MJ_MANIPULATOR_SCENARIO_PATH"
"""Environment variable with extra scenario directories or packages (os.pathsep-separated)."""

SearchEntry = str | os.PathLike


@dataclass(frozen=True)
class ScenarioInfo:
    """A discovered scenario: its name, one-line description and where it comes from."""

    name: str
    description: str
    source: Path
    module: str | None = None
    """Dotted module name when the scenario belongs to an importable package."""


@dataclass(frozen=True, eq=False)
class Scenario:
    """A loaded scenario: its parsed scene, module and robot-facing functions."""

    name: str
    description: str
    source: Path
    module: ModuleType
    spec: ScenarioSpec
    functions: Mapping[str, Callable]

    def bind(self, robot) -> dict[str, functools.partial]:
        """The scenario functions with ``robot`` filled in, e.g. ``bound["sort_all"]()``."""
        bound = {}
        for name, function in self.functions.items():
            partial = functools.partial(function, robot)
            # functools.partial objects take attributes; typeshed does not declare __name__.
            partial.__name__ = name  # pyright: ignore[reportAttributeAccessIssue]
            partial.__doc__ = function.__doc__
            bound[name] = partial
        return bound

    def apply(
        self, env, worktop, rng: np.random.Generator | int | None = None, **kwargs
    ) -> SceneRecord:
        """Apply this scenario's scene to ``env``; see :func:`apply_scene`."""
        return apply_scene(env, self.spec, worktop, rng, **kwargs)

    def __repr__(self) -> str:
        return f"Scenario({self.name!r}, functions={sorted(self.functions)}, spec={self.spec!r})"


# ---------------------------------------------------------------------- discovery


def _first_line(text: str | None) -> str:
    if not text:
        return ""
    for line in text.strip().splitlines():
        if line.strip():
            return line.strip()
    return ""


def _read_scenario_file(path: Path) -> str | None:
    """Description of a file that assigns a module-level ``scene``; None if it does not."""
    try:
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    except (OSError, SyntaxError, UnicodeDecodeError, ValueError) as exc:
        logger.warning("skipping scenario candidate %s: %s", path, exc)
        return None
    for node in tree.body:
        targets = []
        if isinstance(node, ast.Assign):
            targets = node.targets
        elif isinstance(node, ast.AnnAssign):
            targets = [node.target]
        if any(isinstance(t, ast.Name) and t.id == "scene" for t in targets):
            return _first_line(ast.get_docstring(tree))
    return None


def _scan_directory(directory: Path, package: str | None) -> list[ScenarioInfo]:
    found = []
    for path in sorted(directory.glob("*.py")):
        if path.name.startswith("_"):
            continue
        description = _read_scenario_file(path)
        if description is not None:
            module = f"{package}.{path.stem}" if package else None
            found.append(ScenarioInfo(path.stem, description, path.resolve(), module))
    return found


def _package_directories(package: str) -> list[Path]:
    try:
        module = importlib.import_module(package)
    except Exception as exc:
        logger.warning("scenario package %s could not be imported: %s", package, exc)
        return []
    return [Path(p) for p in getattr(module, "__path__", [])]


def _search_entries(search_paths: Iterable[SearchEntry]) -> list[SearchEntry]:
    if isinstance(search_paths, (str, os.PathLike)):
        search_paths = [search_paths]
    entries = list(search_paths)
    extra = os.environ.get(SEARCH_PATH_VARIABLE, "")
    entries += [e for e in extra.split(os.pathsep) if e]
    return entries


def list_scenarios(search_paths: Iterable[SearchEntry] = ()) -> list[ScenarioInfo]:
    """Built-in scenarios plus those in ``search_paths`` (directories or package names).

    Names are unique: the first location that provides a name wins (built-ins first) and
    later duplicates are skipped with a warning.
    """
    found: list[ScenarioInfo] = []
    for directory in _package_directories(BUILTIN_PACKAGE):
        found += _scan_directory(directory, BUILTIN_PACKAGE)
    for entry in _search_entries(search_paths):
        path = Path(entry).expanduser()
        if path.is_dir():
            found += _scan_directory(path, None)
        elif isinstance(entry, str) and all(p.isidentifier() for p in entry.split(".")):
            for directory in _package_directories(entry):
                found += _scan_directory(directory, entry)
        else:
            logger.warning("scenario search path %s is neither a directory nor a package", entry)
    unique: dict[str, ScenarioInfo] = {}
    for info in found:
        if info.name in unique:
            logger.warning(
                "scenario %r at %s is shadowed by %s",
                info.name,
                info.source,
                unique[info.name].source,
            )
            continue
        unique[info.name] = info
    return list(unique.values())


# ---------------------------------------------------------------------- loading


def _looks_like_path(name: str) -> bool:
    return name.endswith(".py") or "/" in name or os.sep in name


def _import_file(path: Path) -> ModuleType:
    digest = hashlib.sha1(str(path).encode()).hexdigest()[:10]
    module_name = f"mj_manipulator_scenario_{path.stem}_{digest}"
    spec = importlib.util.spec_from_file_location(module_name, path)
    if spec is None or spec.loader is None:
        raise ScenarioLoadError(f"cannot import scenario file {path}", path=str(path))
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as exc:
        del sys.modules[module_name]
        raise ScenarioLoadError(
            f"importing scenario file {path} failed: {type(exc).__name__}: {exc}",
            name=module_name,
            path=str(path),
        ) from exc
    return module


def _import_module(module_name: str, path: Path) -> ModuleType:
    try:
        return importlib.import_module(module_name)
    except Exception as exc:
        raise ScenarioLoadError(
            f"importing scenario module {module_name} ({path}) failed: {type(exc).__name__}: {exc}",
            name=module_name,
            path=str(path),
        ) from exc


def scenario_functions(module: ModuleType) -> dict[str, Callable]:
    """Public functions defined in ``module`` whose first parameter is named ``robot``."""
    functions = {}
    for name, value in vars(module).items():
        if name.startswith("_") or not inspect.isfunction(value):
            continue
        if value.__module__ != module.__name__:
            continue
        parameters = list(inspect.signature(value).parameters.values())
        if (
            parameters
            and parameters[0].name == "robot"
            and parameters[0].kind
            in (
                inspect.Parameter.POSITIONAL_ONLY,
                inspect.Parameter.POSITIONAL_OR_KEYWORD,
            )
        ):
            functions[name] = value
    return dict(sorted(functions.items()))


def scenario_from_module(module: ModuleType, name: str | None = None) -> Scenario:
    """Build a Scenario from an imported module that defines ``scene``."""
    source = Path(getattr(module, "__file__", None) or "<unknown>")
    if not hasattr(module, "scene"):
        raise ScenarioLoadError(
            f"scenario module {source} defines no module-level `scene` dict",
            name=module.__name__,
            path=str(source),
        )
    try:
        spec = parse_scene(module.scene)
    except (ScenarioSpecError, TypeError) as exc:
        raise ScenarioSpecError(f"{source}: {exc}") from exc
    return Scenario(
        name=name or source.stem,
        description=_first_line(module.__doc__),
        source=source,
        module=module,
        spec=spec,
        functions=scenario_functions(module),
    )


def load_scenario(
    name_or_path: str | os.PathLike, search_paths: Iterable[SearchEntry] = ()
) -> Scenario:
    """Load a scenario by name (built-in or in ``search_paths``) or from a ``.py`` file path."""
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise TypeError(
            "name_or_path must be a scenario name or a file path, "
            f"got {type(name_or_path).__name__}"
        )
    if isinstance(name_or_path, os.PathLike) or _looks_like_path(name_or_path):
        path = Path(name_or_path).expanduser().resolve()
        if not path.is_file():
            raise FileNotFoundError(f"name_or_path: no scenario file at {path}")
        return scenario_from_module(_import_file(path), path.stem)
    known = {info.name: info for info in list_scenarios(search_paths)}
    info = known.get(name_or_path)
    if info is None:
        listing = ", ".join(sorted(known)) or "(none)"
        raise ValueError(f"unknown scenario {name_or_path!r}; available scenarios: {listing}")
    if info.module is not None:
        module = _import_module(info.module, info.source)
    else:
        module = _import_file(info.source)
    return scenario_from_module(module, info.name)

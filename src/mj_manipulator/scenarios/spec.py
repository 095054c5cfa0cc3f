"""The ``scene`` dict of a scenario module, parsed and validated into a ScenarioSpec.

A scene dict looks like::

    scene = {
        "objects": {"can": 5},                            # graspable pool: type -> count
        "fixtures": {"yellow_tote": [[0.0, 0.45, 0.0]]},  # stationary objects, worktop frame
        "spawn_count": 3,                                 # optional: random subset of the pool
        "seed": 7,                                        # optional: default layout seed
    }

Fixture entries are positions (x, y, z) or 4x4 poses in the *worktop frame* (see
:mod:`mj_manipulator.scenarios.worktop`): relative to the worktop pose the robot reports,
so one scenario file works on robots whose worktop sits elsewhere in the world.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from mj_manipulator.core.transforms import validate_pose
from mj_manipulator.scenarios.errors import ScenarioSpecError
from mj_manipulator.scenarios.worktop import WorktopPose
from mj_manipulator.world.objects import get_object_type, object_types

SCENE_KEYS: tuple[str, ...] = ("objects", "fixtures", "spawn_count", "seed")
"""The keys a ``scene`` dict may have."""


def _frozen_pose(array: np.ndarray) -> np.ndarray:
    out = np.array(array, dtype=float, copy=True)
    out.flags.writeable = False
    return out


@dataclass(frozen=True, eq=False)
class ScenarioSpec:
    """A validated scene: graspable pool, fixture poses (worktop frame), subset size, seed.

    Build it with :meth:`from_dict`; the constructor expects already validated values.
    """

    objects: Mapping[str, int] = field(default_factory=dict)
    fixtures: Mapping[str, tuple[np.ndarray, ...]] = field(default_factory=dict)
    spawn_count: int | None = None
    seed: int | None = None

    @classmethod
    def from_dict(cls, scene: Mapping) -> ScenarioSpec:
        """Parse and validate a ``scene`` dict; errors name the offending key."""
        return parse_scene(scene)

    @property
    def pool_total(self) -> int:
        """Number of graspable objects in the pool."""
        return sum(self.objects.values())

    @property
    def spawn_total(self) -> int:
        """Number of graspable objects one application of the scene places."""
        return self.pool_total if self.spawn_count is None else self.spawn_count

    def pool(self) -> list[str]:
        """The pool as a sorted list of type names, one entry per object."""
        return [t for t in sorted(self.objects) for _ in range(self.objects[t])]

    def to_dict(self) -> dict:
        """A plain ``scene`` dict (fixture poses as nested lists) that parses back to this spec."""
        scene: dict = {
            "objects": dict(self.objects),
            "fixtures": {t: [p.tolist() for p in poses] for t, poses in self.fixtures.items()},
        }
        if self.spawn_count is not None:
            scene["spawn_count"] = self.spawn_count
        if self.seed is not None:
            scene["seed"] = self.seed
        return scene

    def __repr__(self) -> str:
        fixtures = {t: len(p) for t, p in self.fixtures.items()}
        return (
            f"ScenarioSpec(objects={dict(self.objects)}, fixtures={fixtures}, "
            f"spawn_count={self.spawn_count}, seed={self.seed})"
        )


def parse_scene(scene: ScenarioSpec | Mapping) -> ScenarioSpec:
    """Validate a ``scene`` dict and return its ScenarioSpec (a ScenarioSpec passes through)."""
    if isinstance(scene, ScenarioSpec):
        return scene
    if not isinstance(scene, Mapping):
        raise TypeError(f"scene must be a dict, got {type(scene).__name__}")
    unknown = [k for k in scene if k not in SCENE_KEYS]
    if unknown:
        raise ScenarioSpecError(
            f"scene: unknown key {unknown[0]!r}; valid keys: {', '.join(SCENE_KEYS)}"
        )
    objects = _parse_objects(scene.get("objects", {}))
    fixtures = _parse_fixtures(scene.get("fixtures", {}))
    total = sum(objects.values())
    spawn_count = _parse_optional_int(scene.get("spawn_count"), "spawn_count")
    if spawn_count is not None and spawn_count > total:
        raise ScenarioSpecError(
            f"scene['spawn_count'] = {spawn_count} exceeds the pool of {total} objects "
            f"in scene['objects']"
        )
    seed = _parse_optional_int(scene.get("seed"), "seed")
    return ScenarioSpec(
        objects=MappingProxyType(objects),
        fixtures=MappingProxyType(fixtures),
        spawn_count=spawn_count,
        seed=seed,
    )


def _is_int(value) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def _parse_optional_int(value, key: str) -> int | None:
    if value is None:
        return None
    if not _is_int(value):
        raise ScenarioSpecError(f"scene[{key!r}] must be an integer or None, got {value!r}")
    if value < 0:
        raise ScenarioSpecError(f"scene[{key!r}] must be >= 0, got {value}")
    return int(value)


def _lookup_type(type_name, key: str, allowed: list[str], kind: str):
    if not isinstance(type_name, str):
        raise ScenarioSpecError(f"{key}: type names must be strings, got {type_name!r}")
    if type_name not in object_types():
        raise ScenarioSpecError(
            f"{key}: unknown object type {type_name!r}; {kind} types: {', '.join(allowed)}"
        )
    if type_name not in allowed:
        raise ScenarioSpecError(
            f"{key}: {type_name!r} is a {get_object_type(type_name).category}, not a {kind} "
            f"object; {kind} types: {', '.join(allowed)}"
        )
    return get_object_type(type_name)


def _parse_objects(objects) -> dict[str, int]:
    if not isinstance(objects, Mapping):
        raise ScenarioSpecError(
            f"scene['objects'] must map type names to counts, got {type(objects).__name__}"
        )
    allowed = object_types("graspable")
    counts: dict[str, int] = {}
    for type_name, count in objects.items():
        _lookup_type(type_name, "scene['objects']", allowed, "graspable")
        key = f"scene['objects'][{type_name!r}]"
        if not _is_int(count):
            raise ScenarioSpecError(f"{key} must be an integer count, got {count!r}")
        if count < 0:
            raise ScenarioSpecError(f"{key} must be >= 0, got {count}")
        counts[type_name] = int(count)
    return counts


def _parse_fixtures(fixtures) -> dict[str, tuple[np.ndarray, ...]]:
    if not isinstance(fixtures, Mapping):
        raise ScenarioSpecError(
            f"scene['fixtures'] must map type names to pose lists, got {type(fixtures).__name__}"
        )
    allowed = object_types("fixture") + object_types("container")
    allowed.sort()
    parsed: dict[str, tuple[np.ndarray, ...]] = {}
    for type_name, poses in fixtures.items():
        _lookup_type(type_name, "scene['fixtures']", allowed, "stationary")
        key = f"scene['fixtures'][{type_name!r}]"
        if isinstance(poses, (str, bytes)) or not isinstance(poses, Iterable):
            raise ScenarioSpecError(f"{key} must be a list of [x, y, z] positions or 4x4 poses")
        poses = list(poses)
        if poses and np.asarray(poses[0], dtype=object).ndim == 0:
            raise ScenarioSpecError(
                f"{key} must be a list of poses; wrap a single position in a list: [[x, y, z]]"
            )
        parsed[type_name] = tuple(
            _frozen_pose(_parse_pose(p, f"{key}[{i}]")) for i, p in enumerate(poses)
        )
    return parsed


def _parse_pose(value, key: str) -> np.ndarray:
    """A 4x4 worktop-frame pose from an (x, y, z) position or a 4x4 pose."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioSpecError(f"{key} must be [x, y, z] or a 4x4 pose, got {value!r}") from None
    if array.shape == (3,):
        if not np.all(np.isfinite(array)):
            raise ScenarioSpecError(f"{key} contains NaN or inf")
        T = np.eye(4)
        T[:3, 3] = array
        return T
    if array.shape != (4, 4):
        raise ScenarioSpecError(
            f"{key} must be [x, y, z] or a 4x4 pose, got an array of shape {array.shape}"
        )
    try:
        return validate_pose(array, key)
    except (TypeError, ValueError) as exc:
        raise ScenarioSpecError(str(exc)) from None


# ---------------------------------------------------------------------- env-building helpers


def pool_sizes(*specs: ScenarioSpec | Mapping, include_fixtures: bool = False) -> dict[str, int]:
    """Hidden-pool sizes covering every given scene, for ``Environment.from_spec(objects=...)``.

    Each type gets the largest count any scene asks for. With ``include_fixtures`` the
    fixture types are pooled too, so one environment can host several scenarios whose
    fixtures differ (``apply_scene`` activates and moves pooled fixtures as needed).
    """
    sizes: dict[str, int] = {}
    for spec in map(parse_scene, specs):
        wanted = dict(spec.objects)
        if include_fixtures:
            for type_name, poses in spec.fixtures.items():
                wanted[type_name] = wanted.get(type_name, 0) + len(poses)
        for type_name, count in wanted.items():
            sizes[type_name] = max(sizes.get(type_name, 0), count)
    return dict(sorted(sizes.items()))


def fixture_list(
    spec: ScenarioSpec | Mapping, worktop: WorktopPose | None = None
) -> dict[str, list[np.ndarray]]:
    """Fixture poses for ``Environment.from_spec(fixtures=...)``.

    With a ``worktop`` the poses are world poses, ready to use. Without one they are the
    scene's worktop-frame poses: the environment can still be built before the robot knows
    its worktop, because :func:`apply_scene` moves every fixture into place.
    """
    spec = parse_scene(spec)
    if worktop is None:
        return {t: [np.array(p) for p in poses] for t, poses in spec.fixtures.items()}
    if not isinstance(worktop, WorktopPose):
        raise TypeError(f"worktop must be a WorktopPose or None, got {type(worktop).__name__}")
    return {t: [worktop.pose @ p for p in poses] for t, poses in spec.fixtures.items()}

"""Scatter graspable objects on the worktop: upright, separated, inside the margin.

Placement happens in two stages. :func:`sample_layout` is pure geometry: it draws
(x, y, yaw) for each object by rejection sampling until every footprint lies inside the
worktop (shrunk by its margin) and keeps ``clearance`` from every other footprint, fixture
and keep-out region. :func:`scatter_objects` then activates the objects in an
:class:`~mj_manipulator.world.environment.Environment`, asks MuJoCo for contacts, and re-draws
any object that penetrates something the geometry did not know about (a robot link, an
untracked geom) by more than the tolerance.
"""

from __future__ import annotations

import logging
import math
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from mj_manipulator.core.transforms import make_pose, rotation_about
from mj_manipulator.scenarios.errors import ScatterError
from mj_manipulator.scenarios.footprint import Footprint, footprint_of_type
from mj_manipulator.scenarios.worktop import WorktopPose
from mj_manipulator.world.objects import get_object_type

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class ScatterSettings:
    """Tuning of :func:`scatter_objects`; lengths in metres."""

    clearance: float = 0.03
    """Smallest gap between two footprints (and between a footprint and an obstacle)."""
    lift: float = 0.0005
    """Height above the surface at which objects are released (they drop this far)."""
    tries_per_object: int = 400
    """Random draws for one object before the whole layout is started again."""
    restarts: int = 25
    """Whole-layout restarts before giving up."""
    penetration_tolerance: float = 0.001
    """Contacts deeper than this after placement count as penetration."""
    resample_rounds: int = 20
    """Rounds of re-drawing penetrating objects before giving up."""

    def __post_init__(self) -> None:
        for name in ("clearance", "lift", "penetration_tolerance"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value}")
        for name in ("tries_per_object", "restarts", "resample_rounds"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")


@dataclass(frozen=True)
class Placement:
    """Where one object stands: type, (x, y, yaw) in the worktop frame, and its footprint."""

    type_name: str
    x: float
    y: float
    yaw: float
    footprint: Footprint

    def pose_worktop(self, lift: float = 0.0) -> np.ndarray:
        """Worktop-frame pose (4x4) of the object standing upright at this spot."""
        return make_pose(rotation_about([0.0, 0.0, 1.0], self.yaw), [self.x, self.y, lift])


@dataclass(frozen=True)
class Penetration:
    """A contact deeper than the tolerance between a scattered object and something else."""

    object_name: str
    other: str
    depth: float


@dataclass(frozen=True, eq=False)
class ScatterResult:
    """Objects placed by :func:`scatter_objects`, with their world poses and footprints."""

    names: tuple[str, ...]
    placements: tuple[Placement, ...]
    poses: dict[str, np.ndarray]
    redraws: int

    def footprints(self) -> dict[str, Footprint]:
        """Worktop-frame footprint of each placed object, by name."""
        return {n: p.footprint for n, p in zip(self.names, self.placements, strict=True)}


def _as_footprints(regions, argument: str) -> list[Footprint]:
    if regions is None:
        return []
    if isinstance(regions, Footprint):
        return [regions]
    regions = list(regions)
    for region in regions:
        if not isinstance(region, Footprint):
            raise TypeError(f"{argument} must hold Footprint objects, got {type(region).__name__}")
    return regions


def _minimum_half_extent(type_name: str) -> float:
    """Smaller horizontal half extent of an upright object (a cylinder's radius)."""
    return min(get_object_type(type_name).half_extents[:2])


def _check_feasible(type_names: Sequence[str], worktop: WorktopPose, clearance: float) -> None:
    """Reject requests that cannot fit however the objects are arranged."""
    ux, uy = worktop.usable_half_extents
    needed = 0.0
    for type_name in type_names:
        fp = footprint_of_type(type_name, 0.0, 0.0, 0.0)
        turned = footprint_of_type(type_name, 0.0, 0.0, math.pi / 2)
        if not (fp.fits_inside(ux, uy) or turned.fits_inside(ux, uy)):
            raise ScatterError(
                f"a {type_name!r} does not fit inside the worktop's usable area "
                f"{2 * ux:.3f} x {2 * uy:.3f} m (size minus margin)",
                requested=len(type_names),
            )
        if fp.radius is not None:
            needed += math.pi * (fp.radius + clearance / 2) ** 2
        elif fp.half_extents is not None:
            hx, hy = fp.half_extents
            needed += (2 * hx + clearance) * (2 * hy + clearance)
    available = 4 * ux * uy
    if needed > available:
        raise ScatterError(
            f"cannot fit {len(type_names)} objects: with {clearance:.3f} m clearance they need "
            f"{needed:.3f} m^2 but the worktop's usable area is {available:.3f} m^2",
            requested=len(type_names),
        )


def _draw_placement(
    type_name: str,
    blockers: list[Footprint],
    ux: float,
    uy: float,
    rng: np.random.Generator,
    settings: ScatterSettings,
) -> Placement | None:
    """One placement of ``type_name`` clear of ``blockers``, or None after the allowed tries."""
    inset = _minimum_half_extent(type_name)
    if inset >= min(ux, uy):
        return None
    for _ in range(settings.tries_per_object):
        x = float(rng.uniform(-ux + inset, ux - inset))
        y = float(rng.uniform(-uy + inset, uy - inset))
        yaw = float(rng.uniform(-math.pi, math.pi))
        fp = footprint_of_type(type_name, x, y, yaw)
        if not fp.fits_inside(ux, uy):
            continue
        if all(fp.distance(b) >= settings.clearance for b in blockers):
            return Placement(type_name, x, y, yaw, fp)
    return None


def sample_layout(
    type_names: Sequence[str],
    worktop: WorktopPose,
    rng: np.random.Generator,
    *,
    obstacles: Iterable[Footprint] | Footprint | None = None,
    keep_out: Iterable[Footprint] | Footprint | None = None,
    settings: ScatterSettings | None = None,
) -> list[Placement]:
    """Upright, separated placements (worktop frame) for ``type_names``, in the given order.

    ``obstacles`` are footprints already on the worktop (fixtures); ``keep_out`` are regions
    to leave free (for example around the robot base). Both are worktop-frame footprints.
    Raises :class:`ScatterError` when the objects cannot be fitted.
    """
    settings = ScatterSettings() if settings is None else settings
    if not isinstance(worktop, WorktopPose):
        raise TypeError(f"worktop must be a WorktopPose, got {type(worktop).__name__}")
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    type_names = [get_object_type(t).name for t in type_names]
    fixed = _as_footprints(obstacles, "obstacles") + _as_footprints(keep_out, "keep_out")
    if not type_names:
        return []
    _check_feasible(type_names, worktop, settings.clearance)
    ux, uy = worktop.usable_half_extents
    # Large objects first: they are the hard ones to fit once the worktop fills up.
    order = sorted(
        range(len(type_names)),
        key=lambda i: -footprint_of_type(type_names[i], 0, 0, 0).bounding_radius,
    )
    best = 0
    for attempt in range(settings.restarts):
        placed: dict[int, Placement] = {}
        for i in order:
            blockers = fixed + [p.footprint for p in placed.values()]
            placement = _draw_placement(type_names[i], blockers, ux, uy, rng, settings)
            if placement is None:
                break
            placed[i] = placement
        if len(placed) == len(type_names):
            logger.debug("layout of %d objects found on attempt %d", len(placed), attempt + 1)
            return [placed[i] for i in range(len(type_names))]
        best = max(best, len(placed))
    raise ScatterError(
        f"could not fit {len(type_names)} objects ({dict(Counter(type_names))}) on the worktop "
        f"with {settings.clearance:.3f} m clearance after {settings.restarts} attempts; at most "
        f"{best} fitted. Use fewer objects, a larger worktop or a smaller clearance",
        placed=best,
        requested=len(type_names),
    )


def find_penetrations(env, names: Iterable[str], tolerance: float = 0.001) -> list[Penetration]:
    """Contacts deeper than ``tolerance`` that involve objects ``names`` (needs mj_forward)."""
    model, data = env.model, env.data
    owner = {g: name for name in names for g in env.object_geom_ids(name)}
    found = []
    for contact in data.contact[: data.ncon]:
        if contact.dist >= -tolerance:
            continue
        for mine, theirs in ((contact.geom1, contact.geom2), (contact.geom2, contact.geom1)):
            if mine in owner:
                other = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, theirs)
                found.append(Penetration(owner[mine], other or f"geom {theirs}", -contact.dist))
    return found


def scatter_objects(
    env,
    type_names: Sequence[str],
    worktop: WorktopPose,
    rng: np.random.Generator,
    *,
    obstacles: Iterable[Footprint] | Footprint | None = None,
    keep_out: Iterable[Footprint] | Footprint | None = None,
    settings: ScatterSettings | None = None,
) -> ScatterResult:
    """Activate hidden objects of ``type_names`` in ``env`` at a sampled, verified layout.

    Objects stand upright on their bottom face with random yaw, keep ``clearance`` from
    each other, from ``obstacles`` and from ``keep_out``, stay inside the worktop margin,
    and are checked with MuJoCo contacts: any object penetrating something by more than
    ``settings.penetration_tolerance`` is drawn again. The same ``rng`` state gives the
    same layout. Raises :class:`ScatterError` (activating nothing) when no layout is found.
    """
    settings = ScatterSettings() if settings is None else settings
    type_names = [get_object_type(t).name for t in type_names]
    for type_name, count in Counter(type_names).items():
        hidden = len(env.hidden_objects(type_name))
        if hidden < count:
            raise ValueError(
                f"type_names: {count} {type_name!r} requested but the environment has only "
                f"{hidden} hidden; size the pool with Environment.from_spec(objects=...)"
            )
    fixed = _as_footprints(obstacles, "obstacles") + _as_footprints(keep_out, "keep_out")
    placements = sample_layout(type_names, worktop, rng, obstacles=fixed, settings=settings)
    names = [
        env.activate(p.type_name, worktop.pose @ p.pose_worktop(settings.lift)) for p in placements
    ]
    redraws = 0
    try:
        for _ in range(settings.resample_rounds):
            bad = {
                p.object_name for p in find_penetrations(env, names, settings.penetration_tolerance)
            }
            if not bad:
                break
            redraws += len(bad)
            for i, name in enumerate(names):
                if name in bad:
                    placements[i] = _redraw(i, placements, fixed, worktop, rng, settings)
                    env.set_object_pose(
                        name, worktop.pose @ placements[i].pose_worktop(settings.lift)
                    )
        else:
            deepest = find_penetrations(env, names, settings.penetration_tolerance)
            raise ScatterError(
                f"objects still penetrate the scene after {settings.resample_rounds} rounds of "
                f"re-drawing (e.g. {deepest[0].object_name} into {deepest[0].other} by "
                f"{deepest[0].depth * 1000:.1f} mm); add the obstacle as keep_out",
                placed=len(names) - len({p.object_name for p in deepest}),
                requested=len(names),
            )
    except ScatterError:
        for name in names:
            env.hide(name)
        raise
    poses = {name: env.get_object_pose(name) for name in names}
    logger.info("scattered %d objects (%d redrawn after contact check)", len(names), redraws)
    return ScatterResult(tuple(names), tuple(placements), poses, redraws)


def _redraw(
    index: int,
    placements: list[Placement],
    fixed: list[Footprint],
    worktop: WorktopPose,
    rng: np.random.Generator,
    settings: ScatterSettings,
) -> Placement:
    """A new placement for object ``index`` clear of all the others."""
    blockers = fixed + [p.footprint for j, p in enumerate(placements) if j != index]
    ux, uy = worktop.usable_half_extents
    placement = _draw_placement(placements[index].type_name, blockers, ux, uy, rng, settings)
    if placement is None:
        raise ScatterError(
            f"no free spot left to re-draw a penetrating {placements[index].type_name!r}",
            placed=len(placements) - 1,
            requested=len(placements),
        )
    return placement

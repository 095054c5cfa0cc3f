"""What a scenario run achieved, judged from the simulation state (not from return values)."""

from __future__ import annotations

import contextlib
import json
import logging
import time
from collections.abc import Callable
from contextlib import AbstractContextManager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mj_manipulator.core.transforms import pose_to_pos_quat

logger = logging.getLogger(__name__)


@dataclass
class ObjectVerdict:
    """Final state of one graspable object."""

    name: str
    type: str
    position: list[float]
    quaternion: list[float]
    verdict: str
    container: str | None = None


@dataclass
class ContainerState:
    """Final pose and inner size of one container."""

    name: str
    type: str
    position: list[float]
    quaternion: list[float]
    inner_size: list[float]
    contents: list[str] = field(default_factory=list)


@dataclass
class RunReport:
    """Summary of one scenario run."""

    robot: str
    scenario: str
    function: str | None
    physics: bool
    seed: int | None
    wall_time: float
    sim_time: float
    objects: list[ObjectVerdict]
    containers: list[ContainerState]
    failures: list[dict[str, Any]]
    result: Any = None
    error: str | None = None

    @property
    def placed(self) -> int:
        """Objects verified inside a container."""
        return sum(1 for o in self.objects if o.verdict == "in_container")

    @property
    def total(self) -> int:
        """Graspable objects in the scene."""
        return len(self.objects)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        out = asdict(self)
        out["placed"] = self.placed
        out["total"] = self.total
        out["result"] = _jsonable(self.result)
        return out

    def write_json(self, path: str | Path) -> None:
        """Write the report as JSON."""
        Path(path).write_text(json.dumps(self.to_dict(), indent=2) + "\n")

    def to_text(self) -> str:
        """Human summary for the terminal."""
        lines = [
            f"robot: {self.robot}   scenario: {self.scenario}   "
            f"mode: {'physics' if self.physics else 'kinematic'}   seed: {self.seed}",
            f"verified in place: {self.placed}/{self.total}",
        ]
        for o in self.objects:
            where = o.container or o.verdict
            pos = ", ".join(f"{v:.3f}" for v in o.position)
            lines.append(f"  {o.name:<14} {where:<18} at ({pos})")
        if self.failures:
            lines.append(f"failed attempts: {len(self.failures)}")
            for f in self.failures[:20]:
                lines.append(
                    f"  {f.get('primitive')} {f.get('object') or ''} [{f.get('stage')}]: "
                    f"{f.get('reason')}"
                )
        if self.error:
            lines.append(f"error: {self.error}")
        per = self.wall_time / self.total if self.total else 0.0
        lines.append(
            f"wall time {self.wall_time:.1f} s ({per:.2f} s per object), "
            f"simulated time {self.sim_time:.1f} s"
        )
        return "\n".join(lines)


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return repr(value)


def judge_scene(robot: Any) -> tuple[list[ObjectVerdict], list[ContainerState]]:
    """Verdict for every active graspable object and state of every container."""
    env = robot.env
    active = env.active_objects()
    containers = [n for n in active if env.object_type(n).is_container]
    states = []
    for c in containers:
        pos, quat = pose_to_pos_quat(env.get_object_pose(c))
        opening = env.object_type(c).opening
        states.append(
            ContainerState(
                c, env.object_type_name(c), pos.tolist(), quat.tolist(), list(opening.inner_size)
            )
        )
    verdicts = []
    for name in active:
        if not env.object_type(name).is_graspable:
            continue
        pos, quat = pose_to_pos_quat(env.get_object_pose(name))
        inside = next((c for c in containers if env.object_in_container(name, c)), None)
        if inside is not None:
            verdict = "in_container"
            next(s for s in states if s.name == inside).contents.append(name)
        elif robot.grasp_manager.is_grasped(name):
            verdict = "held"
        elif robot.on_surface(name, tol=0.02, upright=False):
            verdict = "on_worktop"
        else:
            verdict = "elsewhere"
        verdicts.append(
            ObjectVerdict(
                name, env.object_type_name(name), pos.tolist(), quat.tolist(), verdict, inside
            )
        )
    return verdicts, states


def failures_of(robot: Any) -> list[dict[str, Any]]:
    """Every failed attempt recorded by the robot's primitives."""
    out = []
    for res in robot.history:
        for a in res.attempts:
            out.append(
                {
                    "primitive": a.primitive,
                    "stage": a.stage,
                    "reason": a.reason,
                    "object": a.object_name,
                    "arm": a.arm,
                }
            )
    return out


def run_function(
    robot: Any,
    scenario: Any,
    function: str,
    *,
    robot_name: str,
    physics: bool = True,
    viewer: str | None = "none",
    realtime: bool = False,
    started: float | None = None,
    on_session: Callable[[Any], None] | None = None,
    around: Callable[[Any], AbstractContextManager[Any]] | None = None,
    report_interrupt: bool = True,
) -> RunReport:
    """Run ``scenario``'s ``function`` on a reset ``robot`` in a new session; judge the result.

    ``scenario`` is a loaded :class:`~mj_manipulator.scenarios.Scenario`. A function that
    raises, calls ``sys.exit`` or is interrupted (Ctrl-C: the robot is E-stopped, then the
    E-stop is cleared) is reported (``error``), not raised. ``started`` (a
    ``time.perf_counter()`` value, default now) is where ``wall_time`` counts from;
    ``on_session(ctx)`` is called once the session is open (attach tick hooks there, e.g. a
    dataset recorder); ``around(ctx)`` is a context manager held open for the run (e.g. a
    browser viewer). ``realtime`` paces the session to wall-clock time. With
    ``report_interrupt=False`` a Ctrl-C is raised instead (a batch stops on it).
    """
    functions = scenario.functions
    if function not in functions:
        raise ValueError(
            f"scenario {scenario.name!r} has no function {function!r}; "
            f"functions: {', '.join(sorted(functions)) or '(none)'}"
        )
    t0 = time.perf_counter() if started is None else started
    result, error = None, None
    with (
        robot.session(physics=physics, viewer=viewer, realtime=realtime) as ctx,
        around(ctx) if around is not None else contextlib.nullcontext(),
    ):
        if on_session is not None:
            on_session(ctx)
        sim0 = ctx.time
        try:
            result = scenario.bind(robot)[function]()
        except Exception as exc:  # a crash is reported, not raised
            logger.exception("scenario function %s raised", function)
            error = f"{type(exc).__name__}: {exc}"
        except SystemExit as exc:  # so is a scenario that exits the process
            logger.error("scenario function %s called sys.exit(%r)", function, exc.code)
            error = f"the scenario function called sys.exit({exc.code!r})"
        except KeyboardInterrupt:
            if not report_interrupt:
                raise
            ctx.estop("Ctrl-C")
            error = "interrupted (Ctrl-C); the robot was E-stopped"
            ctx.clear_estop()
        if physics:
            ctx.advance(0.5)
        sim_time = ctx.time - sim0
        objects, containers = judge_scene(robot)
    record = getattr(robot, "scene_record", None)
    return RunReport(
        robot=robot_name,
        scenario=scenario.name,
        function=function,
        physics=physics,
        seed=getattr(record, "seed", None),
        wall_time=time.perf_counter() - t0,
        sim_time=sim_time,
        objects=objects,
        containers=containers,
        failures=failures_of(robot),
        result=result,
        error=error,
    )

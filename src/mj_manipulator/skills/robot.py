"""RobotBase: what task code and scenarios talk to (pickup, place, go_home, find_objects).

A concrete robot (see ``demos/franka_setup.py``) subclasses RobotBase, builds its
Environment and Arms, and implements :meth:`get_worktop_pose` and :meth:`reset`. Everything
else (primitives with recovery, object queries, per-arm scopes, E-stop) is generic.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Callable, Iterator, Mapping
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from mj_manipulator.collision.checker import CollisionChecker
from mj_manipulator.core import validation as check
from mj_manipulator.skills import primitives
from mj_manipulator.skills.grasp_sources import CatalogGraspSource, Surface
from mj_manipulator.skills.primitive_types import bound_context
from mj_manipulator.skills.primitives import PrimitiveConfig, PrimitiveResult

if TYPE_CHECKING:  # pragma: no cover
    from mj_manipulator.collision.grasp_manager import GraspManager
    from mj_manipulator.core.protocols import ExecutionContext
    from mj_manipulator.execution.sim_context import SimContext
    from mj_manipulator.model.arm import Arm
    from mj_manipulator.scenarios import WorktopPose
    from mj_manipulator.world.environment import Environment

logger = logging.getLogger(__name__)

#: Called with every finished primitive's result (see :meth:`RobotBase.add_result_listener`).
ResultListener = Callable[[PrimitiveResult], None]


class RobotBase:
    """A robot with one or more arms in an Environment, driven through an ExecutionContext."""

    def __init__(
        self,
        env: Environment,
        arms: Mapping[str, Arm],
        *,
        grasp_manager: GraspManager,
        config: PrimitiveConfig | None = None,
        seed: int | None = None,
        name: str = "robot",
    ) -> None:
        if not arms:
            raise ValueError("arms must name at least one Arm")
        self.env = env
        self.arms: dict[str, Arm] = dict(arms)
        self.grasp_manager = grasp_manager
        self.config = config or PrimitiveConfig()
        self.name = name
        self.rng = np.random.default_rng(check.seed(seed))
        #: Controllable entities beside the arms (e.g. a LinearBase), commanded by sessions.
        self.entities: dict[str, Any] = {}
        self.ctx: ExecutionContext | None = None
        self.last_result: PrimitiveResult | None = None
        self.history: list[PrimitiveResult] = []
        self._result_listeners: list[ResultListener] = []
        self._checkers: dict[str, CollisionChecker] = {}
        self._grasp_source: CatalogGraspSource | None = None

    # ------------------------------------------------------------------ to implement
    def get_worktop_pose(self) -> WorktopPose:
        """World pose and size of the surface objects are scattered on."""
        raise NotImplementedError(f"{type(self).__name__} must implement get_worktop_pose()")

    def reset(self, scene: Any = None, *, seed: int | None = None) -> Any:
        """Put the robot home and (re)apply a scene; returns what was spawned."""
        raise NotImplementedError(f"{type(self).__name__} must implement reset(scene)")

    def position_base(self, primitive: str, target: str | None, arm: str | None) -> None:
        """Hook run before every pickup and place: move a movable base into reach of the goal.

        ``primitive`` is ``"pickup"`` or ``"place"``, ``target`` and ``arm`` its arguments.
        The default does nothing (a fixed base); a robot on a lift or rail overrides it
        (see ``demos/franka_lift_setup.py``). It must not raise: the primitive that follows
        reports what is out of reach.
        """

    # ------------------------------------------------------------------ context
    def bind(self, ctx: ExecutionContext) -> None:
        """Use ``ctx`` (a SimContext or HardwareContext) for all motion."""
        self.ctx = ctx

    @contextlib.contextmanager
    def session(
        self, *, physics: bool = True, viewer: str | None = None, realtime: bool = False
    ) -> Iterator[SimContext]:
        """``with robot.session(physics=True) as ctx:`` — a bound SimContext over the robot."""
        from mj_manipulator.execution.sim_context import SimContext

        ctx = SimContext(
            self.env.model,
            self.env.data,
            self.arms,
            entities=self.entities,
            physics=physics,
            viewer=viewer,
            realtime=realtime,
            grasp_manager=self.grasp_manager,
            control_dt=self.control_dt,
        )
        with ctx:
            # SimContext implements ExecutionContext, but pyright rejects it: its ownership
            # registry's acquire() takes an OwnerLevel where the protocol says int.
            self.bind(cast("ExecutionContext", ctx))
            try:
                yield ctx
            finally:
                self.ctx = None

    control_dt: float = 0.008

    def _require_ctx(self) -> ExecutionContext:
        return bound_context(self)

    def _exclusive(self) -> contextlib.AbstractContextManager:
        """Own the simulation for one primitive (pauses a background loop, if any)."""
        paused = getattr(self._require_ctx(), "paused", None)
        return paused() if paused is not None else contextlib.nullcontext()

    # ------------------------------------------------------------------ results
    def add_result_listener(self, listener: ResultListener) -> None:
        """Call ``listener(result)`` with the PrimitiveResult of every primitive that finishes.

        That is every pickup, place and go_home that got as far as trying (including the
        go_home a failed pickup runs to recover); requests refused up front (nothing held,
        unknown target) return their result without recording it. Listeners run in the
        thread that ran the primitive, in the order they were added.
        """
        if not callable(listener):
            raise TypeError(f"listener must be callable, got {type(listener).__name__}")
        self._result_listeners.append(listener)

    def remove_result_listener(self, listener: ResultListener) -> None:
        """Stop calling ``listener``; a listener that was never added is ignored."""
        with contextlib.suppress(ValueError):
            self._result_listeners.remove(listener)

    def record_result(self, result: PrimitiveResult) -> None:
        """Keep a finished primitive's result (``last_result``, ``history``); tell the listeners.

        A listener that raises is logged and skipped: reporting never fails a primitive.
        """
        self.last_result = result
        self.history.append(result)
        for listener in list(self._result_listeners):
            try:
                listener(result)
            except Exception:
                logger.exception("result listener %r raised", listener)

    # ------------------------------------------------------------------ services
    @property
    def grasp_source(self) -> CatalogGraspSource:
        """Grasp and placement TSRs for this robot's environment (built on first use)."""
        if self._grasp_source is None:
            worktop = self.get_worktop_pose()
            sx, sy = worktop.size
            surface = Surface("worktop", worktop.pose, (sx / 2, sy / 2), worktop.margin)
            self._grasp_source = CatalogGraspSource(self.env, surfaces=[surface])
        return self._grasp_source

    def collision_checker(self, arm_name: str) -> CollisionChecker:
        """Grasp-aware live collision checker of one arm (cached)."""
        checker = self._checkers.get(arm_name)
        if checker is None:
            checker = CollisionChecker.for_arm(self.arms[arm_name], self.grasp_manager)
            self._checkers[arm_name] = checker
        return checker

    def next_seed(self) -> int:
        """A planner seed drawn from the robot's generator (reproducible runs)."""
        return int(self.rng.integers(2**31 - 1))

    def home_configuration(self, arm_name: str) -> np.ndarray:
        """Home joint configuration of one arm (ArmConfig.home, else its current position)."""
        arm = self.arms[arm_name]
        if arm.config.home is not None:
            return np.asarray(arm.config.home, dtype=float)
        return arm.get_joint_positions()

    # ------------------------------------------------------------------ queries
    def holding(self, arm: str | None = None) -> str | None:
        """Name of the object held by ``arm`` (or by any arm), or None."""
        names = [arm] if arm is not None else list(self.arms)
        for name in names:
            if not isinstance(name, str) or name not in self.arms:
                raise ValueError(f"arm: unknown arm {name!r}; arms: {sorted(self.arms)}")
            held = self.grasp_manager.get_grasped_by(name)
            if held:
                return held[0]
        return None

    def gripper_has(self, arm_name: str, object_name: str) -> bool:
        """True when the arm's gripper physically touches ``object_name`` with both fingers."""
        gripper = self.arms[arm_name].gripper
        return bool(gripper is not None and gripper.is_holding(object_name))

    def on_surface(
        self, object_name: str, surface: str = "worktop", tol: float = 0.02, *, upright: bool = True
    ) -> bool:
        """True when an object rests on the named surface, inside its edges (and upright).

        With ``upright=False`` an object lying on its side also counts: its centre must then
        sit no higher above the surface than its largest half-extent (plus ``tol``).
        """
        if not isinstance(object_name, str):
            raise TypeError(f"object_name must be an object name (str), got {object_name!r}")
        if surface != "worktop":
            raise ValueError(f"surface: unknown surface {surface!r}; surfaces: ['worktop']")
        worktop = self.get_worktop_pose()
        T = np.linalg.inv(worktop.pose) @ self.env.get_object_pose(object_name)
        sx, sy = worktop.size
        inside = abs(T[0, 3]) <= sx / 2 and abs(T[1, 3]) <= sy / 2
        if upright:
            return bool(inside and abs(T[2, 3]) <= tol and T[2, 2] > 0.9)
        obj = self.env.object_type(object_name)
        centre = T[:3, :3] @ np.asarray(obj.center) + T[:3, 3]
        return bool(inside and -tol <= centre[2] <= max(obj.half_extents) + tol)

    def find_objects(self, target: str | None = None) -> list[str]:
        """Graspable objects on the worktop matching ``target`` (instance/type), nearest first.

        Objects already inside a container, held, or fallen off the worktop are not listed.
        """
        env = self.env
        names = self.grasp_source.resolve_objects(target)
        containers = [n for n in env.active_objects() if env.object_type(n).is_container]
        out = []
        for name in names:
            if self.grasp_manager.is_grasped(name):
                continue
            if any(env.object_in_container(name, c) for c in containers):
                continue
            if not self.on_surface(name, tol=0.02, upright=False):  # knocked-over ones too
                continue
            out.append(name)
        anchor = np.mean(
            [a.forward_kinematics(self.home_configuration(n))[:3, 3] for n, a in self.arms.items()],
            axis=0,
        )
        return sorted(
            out, key=lambda n: float(np.linalg.norm(env.get_object_pose(n)[:3, 3] - anchor))
        )

    # ------------------------------------------------------------------ primitives
    # Every call updates ``last_result``, including refusals and calls that raise (then
    # its reason names the exception), so a False always comes with a reason.
    def pickup(self, target: str | None = None, *, arm: str | None = None) -> bool:
        """Pick up ``target`` (instance or type name, None = nearest object); True on success."""

        def run() -> PrimitiveResult:
            self.position_base("pickup", target, arm)
            return primitives.pickup(self, target, arm=arm)

        return self._run("pickup", run)

    def place(self, destination: str | None = None, *, arm: str | None = None) -> bool:
        """Place the held object at ``destination`` and verify it got there; True on success."""

        def run() -> PrimitiveResult:
            self.position_base("place", destination, arm)
            return primitives.place(self, destination, arm=arm)

        return self._run("place", run)

    def go_home(self, *, arm: str | None = None) -> bool:
        """Move every arm (or one) to its home configuration; True on success."""
        return self._run("go_home", lambda: primitives.go_home(self, arm=arm))

    def _run(self, name: str, primitive: Callable[[], PrimitiveResult]) -> bool:
        """Run one primitive owning the simulation; keep its result in ``last_result``."""
        try:
            with self._exclusive():
                result = primitive()
        except BaseException as exc:
            reason = "interrupted (Ctrl-C)" if isinstance(exc, KeyboardInterrupt) else repr(exc)
            self.last_result = PrimitiveResult(False, name, reason=reason)
            raise
        self.last_result = result
        return result.success

    def estop(self, reason: str = "E-stop") -> None:
        """Stop all motion now (thread-safe)."""
        if self.ctx is not None:
            self.ctx.estop(reason)

    def clear_estop(self) -> None:
        """Release the E-stop."""
        if self.ctx is not None:
            self.ctx.clear_estop()

    def __getitem__(self, arm_name: str) -> ArmScope:
        """``robot["left"].pickup()``: primitives restricted to one arm."""
        if arm_name not in self.arms:
            raise KeyError(f"unknown arm {arm_name!r}; arms: {sorted(self.arms)}")
        return ArmScope(self, arm_name)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(arms={sorted(self.arms)})"


class ArmScope:
    """The primitives of a RobotBase bound to one arm."""

    def __init__(self, robot: RobotBase, arm_name: str) -> None:
        self.robot = robot
        self.arm_name = arm_name

    @property
    def arm(self) -> Arm:
        """The scoped Arm."""
        return self.robot.arms[self.arm_name]

    def pickup(self, target: str | None = None) -> bool:
        """Pick up with this arm."""
        return self.robot.pickup(target, arm=self.arm_name)

    def place(self, destination: str | None = None) -> bool:
        """Place with this arm."""
        return self.robot.place(destination, arm=self.arm_name)

    def go_home(self) -> bool:
        """Send this arm home."""
        return self.robot.go_home(arm=self.arm_name)

    def holding(self) -> str | None:
        """What this arm holds."""
        return self.robot.holding(self.arm_name)

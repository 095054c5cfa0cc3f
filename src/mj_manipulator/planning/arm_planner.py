"""Planning for an :class:`~mj_manipulator.model.arm.Arm`: fork, checker, IK, certificate.

Each arm gets one :class:`ArmPlanningContext`, created on first use. It owns a fork of the
arm's environment (``env.fork(share_model=True)``: its own MjData, the parent's model read
only) and a grasp-aware :class:`~mj_manipulator.collision.checker.CollisionChecker` on that fork.
At the start of every plan the fork's state is re-copied from the live data, and the lever
arms and pair certificate are rebuilt when the grasp state or the set of collidable geoms
changed. Planning never writes to the live data. Plans on one arm are serialised by a lock.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from mj_manipulator.collision.checker import CollisionChecker
from mj_manipulator.planning.cbirrt import CBiRRT, CBiRRTConfig
from mj_manipulator.planning.joint_space import JointSpace
from mj_manipulator.planning.lever_arms import geom_lever_arms
from mj_manipulator.planning.pair_certifier import PairwiseCertifier
from mj_manipulator.planning.plan_arguments import check_timeout
from mj_manipulator.planning.result import PlanningResult
from mj_manipulator.trajectory.trajectory import Trajectory
from mj_manipulator.tsr import TSR

if TYPE_CHECKING:  # pragma: no cover
    from mj_manipulator.core.protocols import ArmLike as Arm

logger = logging.getLogger(__name__)

_CONTEXT_ATTR = "_planning_context"


def _fork(env: Any) -> Any:
    """A planning fork of ``env`` (sharing its model when the Environment supports it)."""
    try:
        return env.fork(share_model=True)
    except TypeError:
        return env.fork()


class ArmPlanningContext:
    """Everything one arm needs to plan, kept between calls (see the module docstring)."""

    def __init__(self, arm: Arm) -> None:
        self.arm = arm
        self.space = JointSpace.for_arm(arm)
        self.lock = threading.Lock()
        self._make_fork()

    def _make_fork(self) -> None:
        arm = self.arm
        self.fork = _fork(arm.env)
        self.fork_arm = arm.on_environment(self.fork)
        self.checker = CollisionChecker(
            self.fork.model,
            self.fork.data,
            list(arm.config.joint_names),
            grasp_manager=arm.grasp_manager,
            arm_name=arm.name,
            mode="live",
        )
        self._key: tuple | None = None
        self._certifier: PairwiseCertifier | None = None
        self._lever_arms: np.ndarray | None = None

    # ----------------------------------------------------------------- state
    def sync(self) -> None:
        """Copy the live state into the fork and refresh what depends on the grasp state."""
        if self.fork.model is not self.arm.env.model:
            # a private model copy would miss hide/activate in the parent: fork again
            self._make_fork()
        live, fork = self.arm.env.data, self.fork.data
        fork.qpos[:] = live.qpos
        fork.qvel[:] = live.qvel
        fork.mocap_pos[:] = live.mocap_pos
        fork.mocap_quat[:] = live.mocap_quat
        mujoco.mj_kinematics(self.fork.model, fork)
        model = self.fork.model
        gm = self.arm.grasp_manager
        held = tuple(self.checker.held_objects)
        key = (
            -1 if gm is None else gm.version,
            held,
            ((model.geom_contype | model.geom_conaffinity) != 0).tobytes(),
        )
        if key != self._key:
            self._rebuild(held)
            self._key = key

    def _carriers(self, held: Sequence[str]) -> dict[int, int]:
        model = self.fork.model
        gm = self.arm.grasp_manager
        tip = int(model.jnt_bodyid[self.arm.joint_ids[-1]])
        out = {}
        for name in held:
            body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
            att = None if gm is None else gm.get_attachment(name)
            out[int(body)] = int(att.body_id) if att is not None else tip
        return out

    def _rebuild(self, held: Sequence[str]) -> None:
        model = self.fork.model
        posed = self.checker.forward(self.fork.data.qpos[self.arm.joint_qpos_indices].copy())
        R, owner = geom_lever_arms(
            model, posed, self.arm.joint_ids, attached_bodies=self._carriers(held)
        )
        g1, g2, allowance = self.checker.distance_pairs()
        lever_arms = R.max(axis=0)
        self._lever_arms = lever_arms
        self._certifier = PairwiseCertifier(
            model,
            self.checker.forward_unchecked,
            g1,
            g2,
            allowance,
            R,
            owner,
            self.space,
            self.arm.joint_ids,
        )
        logger.debug(
            "planning context for %r: lever arms %s, %d certified pairs, held %s",
            self.arm.name,
            np.round(lever_arms, 3),
            g1.size,
            list(held),
        )

    @property
    def lever_arms(self) -> np.ndarray:
        """Current per-joint lever arms (m/rad) including held objects."""
        if self._lever_arms is None:
            self.sync()
        lever_arms = self._lever_arms
        if lever_arms is None:  # sync always rebuilds on first use
            raise RuntimeError("the planning context has no lever arms after sync")
        return lever_arms

    # ----------------------------------------------------------------- planning
    def _ik(self, pose: np.ndarray, q_init: np.ndarray | None) -> list[np.ndarray]:
        solver = self.arm.ik_solver
        if solver is None:
            raise ValueError(f"arm {self.arm.name!r} has no IK solver")
        return list(solver.solve_valid(pose, q_init))

    def planner(self, config: CBiRRTConfig) -> CBiRRT:
        """A CBiRRT bound to this context's checker, certificate, IK and kinematics."""
        return CBiRRT(
            self.space,
            self.checker.is_valid_unchecked,  # sampled from validated inputs: no re-check
            self.lever_arms,
            certifier=self._certifier,
            ik=None if self.arm.ik_solver is None else self._ik,
            fk=self.fork_arm.forward_kinematics,
            jacobian=self.fork_arm.get_jacobian,
            config=config,
            workspace_origin=self.fork.data.xanchor[int(self.arm.joint_ids[0])].copy(),
        )

    def plan(
        self,
        *,
        goal: Any = None,
        goal_tsrs: Sequence[Any] | None = None,
        constraint_tsrs: Sequence[Any] | None = None,
        start: Any = None,
        timeout: float | None = None,
        seed: int | np.random.Generator | None = None,
        abort_fn: Callable[[], bool] | None = None,
        **options: Any,
    ) -> PlanningResult:
        """Plan from ``start`` (default: the live configuration) to the goal side."""
        t0 = time.perf_counter()
        defaults = self.arm.config.planning_defaults
        timeout = check_timeout(defaults.timeout if timeout is None else timeout)
        if seed is None:
            seed = getattr(defaults, "seed", None)
        if goal_tsrs is not None and self.arm.ik_solver is None:
            raise ValueError(f"arm {self.arm.name!r} has no IK solver; pose/TSR goals need one")
        config = CBiRRTConfig.from_planning_defaults(defaults, **options)
        with self.lock:
            self.sync()
            q_start = self.arm.get_joint_positions() if start is None else start
            setup = time.perf_counter() - t0
            remaining = max(1e-6, timeout - setup)
            result = self.planner(config).plan(
                q_start,
                goal,
                goal_tsrs=goal_tsrs,
                constraint_tsrs=constraint_tsrs,
                timeout=remaining,
                seed=seed,
                abort_fn=abort_fn,
            )
        result.stats["setup_time"] = setup
        result.planning_time = time.perf_counter() - t0
        return result


def planning_context(arm: Arm) -> ArmPlanningContext:
    """The arm's planning context (created on first use and cached on the arm)."""
    ctx = getattr(arm, _CONTEXT_ATTR, None)
    if ctx is None or ctx.arm is not arm:
        ctx = ArmPlanningContext(arm)
        setattr(arm, _CONTEXT_ATTR, ctx)
    return ctx


def plan_for_arm(arm: Arm, **kwargs: Any) -> PlanningResult:
    """Plan for ``arm`` on its planning fork (arguments of :meth:`ArmPlanningContext.plan`)."""
    return planning_context(arm).plan(**kwargs)


def point_tsrs(poses: Any, name: str = "poses") -> list[Any]:
    """One point TSR per EE pose (world frame 4x4); a single 4x4 array gives one TSR."""
    arr = np.asarray(poses, dtype=float) if not isinstance(poses, (list, tuple)) else None
    if arr is not None and arr.shape == (4, 4):
        return [TSR.from_pose(arr)]
    items = list(poses)
    if not items:
        raise ValueError(f"{name} must contain at least one 4x4 pose")
    return [TSR.from_pose(p) for p in items]


def retime_for_arm(arm: Arm, path: Any, *, limits: Any = None, **kwargs: Any) -> Any:
    """Retime ``path`` with the arm's limits; control samples are checked by its checker.

    ``path`` is an (N, dof) array or a successful :class:`PlanningResult`. ``limits``
    (default: the arm's ``KinematicLimits``) may be slower ones, e.g. ``limits.scaled(0.4)``.
    Other keyword arguments go to :meth:`~mj_manipulator.trajectory.trajectory.Trajectory.from_path`
    (e.g. ``control_dt``).
    """
    if isinstance(path, PlanningResult):
        if not path.success:
            raise ValueError(
                f"path is a failed PlanningResult ({path.status.name}: {path.message}); "
                "nothing to retime"
            )
        path = path.path
    ctx = planning_context(arm)
    kwargs.setdefault("is_valid", ctx.checker.is_valid_unchecked)  # finite retimer samples
    kwargs.setdefault("position_limits", arm.get_joint_limits())
    kwargs.setdefault("entity", arm.name)
    kwargs.setdefault("joint_names", list(arm.config.joint_names))
    with ctx.lock:
        ctx.sync()
        limits = arm.config.kinematic_limits if limits is None else limits
        return Trajectory.from_path(path, limits, **kwargs)

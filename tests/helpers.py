"""Helpers shared by several test modules (imported as ``from helpers import ...``)."""

from __future__ import annotations

import functools
import signal
from dataclasses import dataclass

import mujoco
import numpy as np

from mj_manipulator.world.environment import Environment
from mj_manipulator.world.menagerie import menagerie_available
from mj_manipulator.world.model_source import model_spec
from mj_manipulator.world.models import builtin_model_names


@functools.cache
def menagerie_has(*names: str) -> bool:
    """Whether every named Menagerie model is available (checked once per process)."""
    return all(menagerie_available(name) for name in names)


#: Sources every robot test runs on here: built-in always, the Menagerie when it is available.
MODEL_SOURCES = ("builtin", "menagerie") if menagerie_has(*builtin_model_names()) else ("builtin",)


@dataclass(frozen=True)
class RobotModel:
    """One robot model (a Menagerie folder name) from one source, as the tests load it."""

    name: str
    source: str  # "builtin" or "menagerie"

    @property
    def is_builtin(self) -> bool:
        """True for the built-in model."""
        return self.source == "builtin"

    def spec(self, entry: str | None = None) -> mujoco.MjSpec:
        """A fresh spec of an entry point: the scene by default, or e.g. ``"panda"``."""
        return model_spec(self.name, self.source, entry=entry)

    def model(self, entry: str | None = None) -> mujoco.MjModel:
        """The compiled entry point, shared by every caller: read it, never change it."""
        return _compiled(self.name, self.source, entry)

    def env(self, entry: str | None = None):
        """A fresh Environment of the entry point (the scene by default)."""
        from mj_manipulator.world.environment import Environment

        return Environment(self.spec(entry))


@functools.cache
def _compiled(name: str, source: str, entry: str | None) -> mujoco.MjModel:
    return model_spec(name, source, entry=entry).compile()


#: Table-top height of the Panda tabletop test scene (m), and its cans' size (m).
TABLE_TOP = 0.4
CAN_RADIUS, CAN_HALF_HEIGHT = 0.03, 0.06


def panda_tabletop(spec: mujoco.MjSpec, cans: dict[str, tuple[float, float]]) -> mujoco.MjModel:
    """Compile a Panda ``spec`` on a table with free cans at ``cans`` (name -> x, y).

    The table top is at ``TABLE_TOP`` in front of the arm; each can (0.3 kg, geom
    ``<name>_geom``, joint ``<name>_joint``) stands on it. The hand gets ``grasp_site``
    between the fingertips, and the two fingers are excluded from touching each other.
    """
    table = spec.worldbody.add_body(name="table", pos=[0.55, 0.0, TABLE_TOP / 2])
    table.add_geom(name="table_top", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.25, 0.4, 0.2])
    for name, (x, y) in cans.items():
        can = spec.worldbody.add_body(name=name, pos=[x, y, TABLE_TOP + CAN_HALF_HEIGHT])
        can.add_freejoint(name=f"{name}_joint")
        can.add_geom(
            name=f"{name}_geom",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[CAN_RADIUS, CAN_HALF_HEIGHT, 0.0],
            mass=0.3,
        )
    spec.body("hand").add_site(name="grasp_site", pos=[0.0, 0.0, 0.1034])
    spec.add_exclude(bodyname1="left_finger", bodyname2="right_finger")
    return spec.compile()


def env_at_home(model: mujoco.MjModel) -> Environment:
    """A fresh Environment (own MjData) of ``model`` at its home keyframe."""
    env = Environment(model)
    mujoco.mj_resetDataKeyframe(env.model, env.data, 0)
    mujoco.mj_forward(env.model, env.data)
    return env


def reach(env, site_pos, q0=None) -> np.ndarray:
    """Panda configuration putting ``grasp_site`` at ``site_pos``, hand pointing down (DLS IK)."""
    model = env.model
    scratch = mujoco.MjData(model)
    scratch.qpos[:] = env.data.qpos
    site = model.site("grasp_site").id
    R_goal = np.diag([1.0, -1.0, -1.0])
    q = env.data.qpos[:7].copy() if q0 is None else np.array(q0, dtype=float)
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    for _ in range(200):
        scratch.qpos[:7] = q
        mujoco.mj_kinematics(model, scratch)
        mujoco.mj_comPos(model, scratch)
        R_err = R_goal @ scratch.site_xmat[site].reshape(3, 3).T
        rot_err = 0.5 * np.array(
            [R_err[2, 1] - R_err[1, 2], R_err[0, 2] - R_err[2, 0], R_err[1, 0] - R_err[0, 1]]
        )
        err = np.concatenate([np.asarray(site_pos) - scratch.site_xpos[site], rot_err])
        if np.linalg.norm(err) < 1e-10:
            break
        mujoco.mj_jacSite(model, scratch, jacp, jacr, site)
        J = np.vstack([jacp[:, :7], jacr[:, :7]])
        q = q + J.T @ np.linalg.solve(J @ J.T + 1e-8 * np.eye(6), err)
        q = np.clip(q, model.jnt_range[:7, 0], model.jnt_range[:7, 1])
    assert np.linalg.norm(err) < 1e-8, "test IK did not converge"
    return q


def default_sigint() -> None:
    """Give a child process the default Ctrl-C handling (pass as ``preexec_fn``).

    A shell starts background jobs with SIGINT ignored; a child would inherit that, and
    Python would then install no KeyboardInterrupt handler, so a test's SIGINT would vanish.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)

"""The robot factories get analytic EAIK solvers on the built-in models; they solve every pose."""

from __future__ import annotations

import numpy as np
import pytest

from mj_manipulator.arms.eaik_solver import MuJoCoEAIKSolver
from mj_manipulator.arms.franka import add_franka_ee_site, create_franka_arm
from mj_manipulator.arms.iiwa14 import create_iiwa14_arm
from mj_manipulator.arms.ur5e import create_ur5e_arm
from mj_manipulator.world.environment import Environment
from mj_manipulator.world.models import builtin_scene_spec

FK_TOL = 1e-9


def _panda_env() -> Environment:
    spec = builtin_scene_spec("franka_emika_panda")
    add_franka_ee_site(spec)
    return Environment(spec)


FACTORIES = {
    "franka": lambda: create_franka_arm(_panda_env()),
    "iiwa14": lambda: create_iiwa14_arm(Environment(builtin_scene_spec("kuka_iiwa_14"))),
    "ur5e": lambda: create_ur5e_arm(Environment(builtin_scene_spec("universal_robots_ur5e"))),
}


@pytest.mark.parametrize("name", list(FACTORIES))
def test_eaik_solves_every_random_in_limit_pose(name):
    arm = FACTORIES[name]()
    assert isinstance(arm.ik_solver, MuJoCoEAIKSolver)
    lo, hi = arm.get_joint_limits()
    solved = 0
    for q in np.random.default_rng(7).uniform(lo, hi, size=(500, arm.dof)):
        target = arm.forward_kinematics(q)
        solutions = arm.ik_solver.solve_valid(target)
        solved += bool(solutions)
        for s in solutions[:4]:
            assert arm.within_limits(s)
            T = arm.forward_kinematics(s)
            assert np.linalg.norm(T[:3, 3] - target[:3, 3]) <= FK_TOL
            assert np.abs(T[:3, :3] - target[:3, :3]).max() <= FK_TOL
    assert solved == 500


def test_link_frames_hold_no_rounding_residue():
    """Link offsets and rotations are exact: zeros are zeros, quarter turns are sqrt(1/2)."""
    exact = {0.0, 1.0, -1.0, float(np.sqrt(0.5)), -float(np.sqrt(0.5))}
    for name in ("franka_emika_panda", "kuka_iiwa_14", "universal_robots_ur5e"):
        model = builtin_scene_spec(name).compile()
        for b in range(1, model.nbody):
            pos, quat = model.body_pos[b], model.body_quat[b]
            assert not ((np.abs(pos) > 0) & (np.abs(pos) < 1e-9)).any(), (name, b, pos)
            if model.body(b).name != "hand":  # the hand is turned -45° about z
                assert set(quat.tolist()) <= exact, (name, model.body(b).name, quat)

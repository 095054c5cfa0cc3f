"""Batch planning: the same problems give identical paths on one worker or two."""

from __future__ import annotations

import numpy as np
from batch_support import BUILDER, PAIR

from mj_manipulator.arms.franka import FRANKA_HOME
from mj_manipulator.batch import PlanProblem, PlanWorld, ProcessPoolBackend, plan_batch
from mj_manipulator.tsr import TSR


def _problems():
    home = np.array(FRANKA_HOME, dtype=float)
    goals = [home + np.array([0.5, 0.2, -0.3, 0.3, 0.0, 0.2, 0.4]) * s for s in (1.0, -0.8)]
    pose = np.eye(4)
    pose[:3, :3] = np.diag([1.0, -1.0, -1.0])  # pointing down
    pose[:3, 3] = [0.45, -0.15, 0.40]
    region = pose.copy()
    region[:3, 3] = [0.40, 0.10, 0.35]
    tsr = TSR(T0_w=region, Bw=np.array([[-0.02, 0.02], [-0.02, 0.02], [0, 0], [0, 0], [0, 0],
                                         [-np.pi, np.pi]]))  # fmt: skip
    return [
        PlanProblem(goal=goals[0], seed=1),
        PlanProblem(goal=goals[1], seed=2),
        PlanProblem(poses=pose, seed=3),
        PlanProblem(tsrs=[tsr], seed=4),
    ]


def _plan(workers):
    backend = ProcessPoolBackend(workers)
    try:
        return plan_batch(PlanWorld(BUILDER, PAIR, seed=0), _problems(), backend)
    finally:
        backend.close()


def test_one_and_two_workers_plan_identical_paths():
    one, two = _plan(1), _plan(2)
    assert len({o.worker for o in one}) == 1 and len({o.worker for o in two}) == 2
    for a, b in zip(one, two, strict=True):
        assert a.success and b.success, (a.message, b.message)
        assert a.verified and b.verified
        np.testing.assert_array_equal(a.path, b.path)
        assert a.goal_index == b.goal_index

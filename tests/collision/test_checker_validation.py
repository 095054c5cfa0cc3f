"""CollisionChecker entry points reject NaN, inf, complex and misshapen configurations."""

import numpy as np
import pytest

from mj_manipulator.collision.checker import CollisionChecker

BAD_Q = [
    (np.full(7, np.nan), ValueError, "q contains NaN or inf"),
    (np.array([0, 0, 0, np.inf, 0, 0, 0]), ValueError, "q contains NaN or inf"),
    (np.zeros(7, dtype=complex), TypeError, "q must be real"),
    (np.zeros(6), ValueError, r"q must have shape \(7,\)"),
    ("zeros", TypeError, "q must be a numeric array"),
    (None, TypeError, "q must be a numeric array"),
]


@pytest.fixture
def checker(franka_can_scene):
    _, arm = franka_can_scene
    return CollisionChecker.for_arm(arm, None), arm


@pytest.mark.parametrize(("q", "error", "match"), BAD_Q)
def test_single_configuration_queries_reject_bad_input(checker, q, error, match):
    checker, _ = checker
    with pytest.raises(error, match=match):
        checker.is_valid(q)
    with pytest.raises(error, match=match):
        checker.clearance(q)
    if q is not None:  # get_contacts(None) and forward(None) mean the current state
        with pytest.raises(error, match=match):
            checker.get_contacts(q)
        with pytest.raises(error, match=match):
            checker.forward(q)


def test_batches_and_distances_are_checked(checker):
    checker, arm = checker
    qs = np.tile(arm.get_joint_positions(), (4, 1))
    assert checker.is_valid_batch(qs).shape == (4,)
    qs[2, 3] = np.nan
    with pytest.raises(ValueError, match="qs contains NaN or inf"):
        checker.is_valid_batch(qs)
    with pytest.raises(ValueError, match=r"qs must have shape \(N, 7\)"):
        checker.is_valid_batch(np.zeros((4, 6)))
    with pytest.raises(TypeError, match="qs must be real"):
        checker.is_valid_batch(qs.astype(complex))
    q = arm.get_joint_positions()
    for bad in (np.nan, np.inf, -1.0, 0.0):
        with pytest.raises(ValueError, match="max_distance"):
            checker.clearance(q, max_distance=bad)
    with pytest.raises(TypeError, match="max_distance"):
        checker.clearance(q, max_distance="far")


def test_the_unchecked_path_gives_the_same_answers(checker):
    checker, arm = checker
    rng = np.random.default_rng(0)
    lower, upper = arm.get_joint_limits()
    for q in rng.uniform(lower, upper, (50, 7)):
        assert checker.is_valid_unchecked(q) == checker.is_valid(q)

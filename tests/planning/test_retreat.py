"""Retreat: lines out of narrow spaces (approach axis, towards the base, up), in that order."""

from __future__ import annotations

import numpy as np
import pytest

from mj_manipulator.planning.joint_space import JointSpace
from mj_manipulator.planning.retreat import Retreat

# A point "arm": q is the hand position; the hand points down (approach axis -z of world).
_R_DOWN = np.diag([1.0, -1.0, -1.0])


def _fk(q: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = _R_DOWN
    T[:3, 3] = q
    return T


def _jacobian(q: np.ndarray) -> np.ndarray:
    return np.vstack([np.eye(3), np.zeros((3, 3))])


def _retreat(upper_z: float = 2.0, origin=None) -> Retreat:
    space = JointSpace([-2.0, -2.0, 0.0], [2.0, 2.0, upper_z])
    return Retreat(space, _fk, _jacobian, distance=0.3, step=0.02, origin=origin)


def _free(a: np.ndarray, b: np.ndarray) -> bool:
    return True


def test_free_approach_axis_is_followed_for_the_whole_distance():
    q = np.array([0.5, 0.0, 0.5])
    paths = _retreat().paths(q, _free)
    assert len(paths) == 1  # the first line got all the way out
    end = paths[0][-1]
    assert np.allclose(end, [0.5, 0.0, 0.8], atol=1e-9)  # backed out along -approach = +z
    assert Retreat.path(_retreat(), q, _free)[-1] == pytest.approx(end)


def test_blocked_approach_axis_falls_back_to_the_base_then_up():
    q = np.array([1.0, 0.0, 0.5])

    def no_going_up(a: np.ndarray, b: np.ndarray) -> bool:
        return b[2] <= q[2] + 1e-9  # a table top just above the hand

    paths = _retreat(origin=np.zeros(3)).paths(q, no_going_up)
    assert len(paths) == 1  # approach axis blocked at once (no path), then the level line
    end = paths[0][-1]
    assert np.allclose(end, [0.7, 0.0, 0.5], atol=1e-9)  # 0.3 m level towards the base


def test_lines_that_get_less_than_half_way_try_the_next_direction():
    q = np.array([1.0, 0.0, 0.5])

    def short_steps(a: np.ndarray, b: np.ndarray) -> bool:
        return float(np.linalg.norm(b - q)) <= 0.05 + 1e-9  # every line stops after 5 cm

    paths = _retreat(origin=np.zeros(3)).paths(q, short_steps)
    assert len(paths) == 2  # approach axis (already straight up), level towards the base
    assert all(len(p) == 2 for p in paths)
    hand_level = _retreat(origin=np.zeros(3))
    T = _fk(q)
    T[:3, :3] = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])  # approach +x
    directions = hand_level.directions(T)
    assert len(directions) == 3 and np.allclose(directions[-1], [0.0, 0.0, 1.0])


def test_joint_limits_stop_the_line():
    q = np.array([0.0, 0.0, 0.5])
    path = _retreat(upper_z=0.6).path(q, _free)
    assert all(p[2] <= 0.6 + 1e-12 for p in path)  # clipped to the limit
    assert len(path) < 15  # and abandoned once the hand is held off the line


def test_invalid_distance_or_step_is_refused():
    space = JointSpace([-1.0], [1.0])
    with pytest.raises(ValueError):
        Retreat(space, _fk, _jacobian, distance=0.0)
    with pytest.raises(ValueError):
        Retreat(space, _fk, _jacobian, distance=0.1, step=-1.0)


def test_admit_stops_a_line_at_the_first_step_it_refuses():
    q = np.array([0.5, 0.0, 0.5])
    space = JointSpace([-2.0, -2.0, 0.0], [2.0, 2.0, 2.0])
    below = Retreat(space, _fk, _jacobian, distance=0.3, step=0.02, admit=lambda q: q[2] < 0.59)
    path = below.path(q, _free)
    assert path and all(p[2] < 0.59 for p in path) and len(path) == 4


class _WallValidator:
    """Segments are free unless they cross the wall x = 0 below z = 1 (a shelf board)."""

    def segment_valid(self, a: np.ndarray, b: np.ndarray, max_displacement: float) -> bool:
        for s in np.linspace(0.0, 1.0, 21):
            p = a + s * (b - a)
            if abs(p[0]) < 0.05 and p[2] < 1.0:
                return False
        return True


def test_retreat_tips_connect_out_of_one_space_into_the_other():
    import time

    from mj_manipulator.planning.search import BiTreeSearch, SearchSettings
    from mj_manipulator.planning.tree import Tree

    space = JointSpace([-2.0, -2.0, 0.0], [2.0, 2.0, 2.0])
    retreat = Retreat(space, _fk, _jacobian, distance=0.6, step=0.05)
    settings = SearchSettings(0.1, 0.1, 100, 0.01, 0.05, 4)
    search = BiTreeSearch(
        space, _WallValidator(), settings, np.random.default_rng(0), time.perf_counter() + 10.0,
        retreat=retreat,
    )  # fmt: skip
    trees = (Tree(space), Tree(space))
    start, goal = np.array([-0.5, 0.0, 0.5]), np.array([0.5, 0.0, 0.5])
    trees[0].add_root(start, 0)
    trees[1].add_root(goal, 0)
    assert search.try_direct(trees) is None  # the wall is in the way
    tips = (search.grow_retreat(trees[0], 0), search.grow_retreat(trees[1], 0))
    assert len(tips[0]) == 1 and len(tips[1]) == 1  # both hands backed 0.6 m straight up
    assert np.allclose(trees[0].node(tips[0][0]), [-0.5, 0.0, 1.1], atol=1e-9)
    found = search.connect_tips(trees, tips, ([0], [0]))
    assert found == (tips[0][0], tips[1][0])  # tip to tip, over the wall

"""Ownership registry: idle < trajectory < teleop < gripper, preemption and thread races."""

import threading

import pytest

from mj_manipulator.execution.ownership import OwnerLevel, OwnershipRegistry


def test_higher_level_preempts_lower():
    reg = OwnershipRegistry(["arm"])
    preempted = []
    traj, teleop = object(), object()
    assert reg.acquire("arm", OwnerLevel.TRAJECTORY, traj, on_preempt=lambda: preempted.append(1))
    assert reg.acquire("arm", OwnerLevel.TELEOP, teleop)
    assert preempted == [1]
    assert reg.level("arm") is OwnerLevel.TELEOP
    assert not reg.acquire("arm", OwnerLevel.TRAJECTORY, traj)
    reg.release("arm", traj)  # not the owner: no effect
    assert reg.owner("arm").token is teleop
    reg.release("arm", teleop)
    assert reg.level("arm") is OwnerLevel.IDLE


def test_same_level_is_refused_but_same_token_reacquires():
    reg = OwnershipRegistry(["arm"])
    a, b = object(), object()
    assert reg.acquire("arm", OwnerLevel.TRAJECTORY, a)
    assert not reg.acquire("arm", OwnerLevel.TRAJECTORY, b)
    assert reg.acquire("arm", OwnerLevel.TRAJECTORY, a)


def test_unknown_name():
    with pytest.raises(ValueError, match="unknown arm 'left'"):
        OwnershipRegistry(["right"]).acquire("left", OwnerLevel.TELEOP, object())


def test_concurrent_acquire_has_one_winner():
    reg = OwnershipRegistry(["arm"])
    winners = []
    barrier = threading.Barrier(16)

    def contend():
        token = object()
        barrier.wait()
        if reg.acquire("arm", OwnerLevel.TELEOP, token):
            winners.append(token)

    threads = [threading.Thread(target=contend) for _ in range(16)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(winners) == 1
    assert reg.owner("arm").token is winners[0]

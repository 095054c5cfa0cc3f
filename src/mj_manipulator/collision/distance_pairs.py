"""The geom pairs whose distances bound an arm's clearance (``CollisionChecker.distance_pairs``).

A pair is listed when MuJoCo would collide it (contype/conaffinity, weld and parent
filters, ``<exclude>``, or an explicit ``<pair>``), its contact would count as a collision,
and the arm joints can change its relative pose (the two geoms lie in different segments,
:mod:`~mj_manipulator.collision.geom_groups`).

A body and its direct parent are left out even when the parent is welded to the world
(MuJoCo's parent filter keeps that pair, e.g. Panda ``link1`` ↔ ``link0``, 1 mm apart at
every ``joint1`` angle).
"""

from __future__ import annotations

import mujoco
import numpy as np

from mj_manipulator.collision.contact_kinds import ENVIRONMENT


def collidable_moving_pairs(
    model: mujoco.MjModel,
    active: np.ndarray,
    group: np.ndarray,
    segment: np.ndarray,
    threshold: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read-only arrays (geom1, geom2, allowance) of the pairs described in the module doc.

    ``active`` marks geoms with contype or conaffinity set, ``group`` and ``segment`` are
    per geom, ``threshold`` is the (4, 4) table of :func:`~mj_manipulator.collision.
    contact_kinds.threshold_table`; ``allowance`` is the penetration a pair may have.
    """
    m = model
    body = m.geom_bodyid
    weld = m.body_weldid
    parent = m.body_parentid
    weld_parent = weld[m.body_parentid[weld]]
    filter_parent = not (m.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_FILTERPARENT))
    excluded = {int(s) for s in m.exclude_signature}
    moving = np.flatnonzero(active & (group != ENVIRONMENT))
    others = np.flatnonzero(active)
    g1s, g2s, tols = [], [], []
    seen = set()
    for g1 in moving:
        for g2 in others:
            if g1 == g2 or (min(g1, g2), max(g1, g2)) in seen:
                continue
            a, b = group[g1], group[g2]
            thr = threshold[a, b]
            if thr == -np.inf or segment[g1] == segment[g2]:
                continue
            if not (
                (m.geom_contype[g1] & m.geom_conaffinity[g2])
                or (m.geom_contype[g2] & m.geom_conaffinity[g1])
            ):
                continue
            b1, b2 = int(body[g1]), int(body[g2])
            w1, w2 = int(weld[b1]), int(weld[b2])
            if w1 == w2:
                continue
            if filter_parent and (
                (w1 != 0 and w2 != 0 and (w1 == weld_parent[b2] or w2 == weld_parent[b1]))
                or (b1 != 0 and parent[b2] == b1)
                or (b2 != 0 and parent[b1] == b2)
            ):
                continue
            lo, hi = min(b1, b2), max(b1, b2)
            if ((lo << 16) + hi) in excluded:
                continue
            seen.add((min(g1, g2), max(g1, g2)))
            g1s.append(g1)
            g2s.append(g2)
            tols.append(-thr)
    for p in range(m.npair):  # explicit pairs bypass the filters above
        g1, g2 = int(m.pair_geom1[p]), int(m.pair_geom2[p])
        key = (min(g1, g2), max(g1, g2))
        thr = threshold[group[g1], group[g2]]
        if key in seen or thr == -np.inf or segment[g1] == segment[g2]:
            continue
        seen.add(key)
        g1s.append(g1)
        g2s.append(g2)
        tols.append(-thr)
    geom1 = np.array(g1s, dtype=np.intp)
    geom2 = np.array(g2s, dtype=np.intp)
    allowance = np.array(tols, dtype=float)
    for arr in (geom1, geom2, allowance):
        arr.setflags(write=False)
    return geom1, geom2, allowance

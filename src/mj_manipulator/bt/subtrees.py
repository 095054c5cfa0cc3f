"""Subtree builders: pickup and place as flat Sequences of leaf nodes, without recovery.

Recovery (retry other grasps, back off, carry the object home, go home) lives in
:mod:`mj_manipulator.skills.primitives`; wrap these sequences in selectors to add your own
(see ``docs/behavior-trees.md``).
"""

from __future__ import annotations

import py_trees

from mj_manipulator.bt.blackboard import validate_namespace
from mj_manipulator.bt.generation import GenerateGrasps, GeneratePlaceTSRs
from mj_manipulator.bt.gripper import Grasp, Release
from mj_manipulator.bt.motion import CartesianMove, Execute, PlanToTSRs, Retime, SafeRetract


def pickup(
    ns: str,
    name: str | None = None,
    *,
    pregrasp_distance: float | str = "pregrasp_distance",
    lift_height: float | str = "lift_height",
    verify_approach: bool = True,
) -> py_trees.composites.Sequence:
    """Sequence that picks ``{ns}/target`` and lifts it; fails at the first failing step.

    GenerateGrasps -> PlanToTSRs(pregrasp) -> Retime -> Execute -> CartesianMove(approach
    along hand z) -> Grasp -> CartesianMove(lift along world z, partial allowed).
    ``verify_approach`` is passed to :class:`GenerateGrasps`.
    """
    ns = validate_namespace(ns)
    return py_trees.composites.Sequence(
        name or f"pickup {ns}",
        memory=True,
        children=[
            GenerateGrasps(
                ns, pregrasp_distance=pregrasp_distance, verify_approach=verify_approach
            ),
            PlanToTSRs(ns, "pregrasp_tsrs", "PlanToPregrasp"),
            Retime(ns),
            Execute(ns),
            CartesianMove(
                ns, "Approach", direction=[0.0, 0.0, 1.0], distance=pregrasp_distance, frame="hand"
            ),
            Grasp(ns),
            CartesianMove(
                ns,
                "Lift",
                direction=[0.0, 0.0, 1.0],
                distance=lift_height,
                allow_partial=True,
                min_fraction=0.25,
            ),
        ],
    )


def place(
    ns: str,
    name: str | None = None,
    *,
    retreat_height: float | str = "retreat_height",
) -> py_trees.composites.Sequence:
    """Sequence that carries the held object to ``{ns}/destination`` and lets go.

    GeneratePlaceTSRs -> PlanToTSRs(place) -> Retime -> Execute -> Release -> SafeRetract.
    Success means every step ran; check the world (``env.object_in_container``) to know
    where the object came to rest.
    """
    ns = validate_namespace(ns)
    return py_trees.composites.Sequence(
        name or f"place {ns}",
        memory=True,
        children=[
            GeneratePlaceTSRs(ns),
            PlanToTSRs(ns, "place_tsrs", "PlanToPlace"),
            Retime(ns),
            Execute(ns),
            Release(ns),
            SafeRetract(ns, distance=retreat_height),
        ],
    )


__all__ = ["pickup", "place"]

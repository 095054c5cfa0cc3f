"""Grasp sources: grasp and placement TSRs for objects and destinations."""

from mj_manipulator.skills.grasp_sources.catalog import (
    CatalogGraspSource,
    GraspCandidate,
    GraspSourceConfig,
    PlacementCandidate,
    Surface,
)

__all__ = [
    "CatalogGraspSource",
    "GraspCandidate",
    "GraspSourceConfig",
    "PlacementCandidate",
    "Surface",
]

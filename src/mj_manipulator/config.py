"""Configuration dataclasses (re-exported from :mod:`mj_manipulator.core.config`)."""

from mj_manipulator.core.config import ArmConfig, EntityConfig, KinematicLimits, PlanningDefaults

__all__ = ["ArmConfig", "EntityConfig", "KinematicLimits", "PlanningDefaults"]

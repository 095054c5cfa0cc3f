"""Compatibility module: ``from mj_environment import Environment`` as in earlier examples."""

from mj_manipulator.world.environment import Environment, EnvironmentState

__all__ = ["Environment", "EnvironmentState"]

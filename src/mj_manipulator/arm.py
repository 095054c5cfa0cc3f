"""The generic Arm (re-exported from :mod:`mj_manipulator.model.arm`)."""

from mj_manipulator.model.arm import Arm, add_subtree_gravcomp

__all__ = ["Arm", "add_subtree_gravcomp"]

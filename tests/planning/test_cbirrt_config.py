"""CBiRRTConfig and PlanningDefaults agree: one source for every planning default."""

from __future__ import annotations

from dataclasses import asdict, fields

import pytest

from mj_manipulator.core.config import PlanningDefaults
from mj_manipulator.planning import CBiRRTConfig

#: Every number ``Arm.plan_*`` plans with under the default ``planning_defaults``.
ARM_PLANNING_NUMBERS = {
    "timeout": 5.0,
    "max_iterations": 20000,
    "step_size": 0.5,
    "goal_bias": 0.1,
    "shortcut_iterations": 200,
    "smoothing": True,
    "ik_samples": 16,
    "max_displacement": 0.005,
    "search_displacement": 0.04,
    "certify": True,
    "certify_max_distance": 0.2,
    "constraint_tolerance": 1e-3,
    "constrained_step_size": 0.05,
    "projection_max_iterations": 60,
    "direct_connect_goals": 4,
    "start_limit_tolerance": 1e-3,
    "max_repair_depth": 2,
    "shortcut_certify_budget": 0,
    "shortcut_patience": 2,
    "greedy_certify": True,
    "balance_trees": True,
    "retreat_distance": 0.3,
    "retreat_step": 0.02,
}


def test_every_arm_knob_but_the_seed_is_a_planner_field():
    arm_fields = {f.name for f in fields(PlanningDefaults)}
    assert arm_fields - CBiRRTConfig.field_names() == {"seed"}


def test_planner_defaults_equal_the_arm_defaults():
    arm, planner = PlanningDefaults(), CBiRRTConfig()
    shared = {f.name for f in fields(PlanningDefaults)} & CBiRRTConfig.field_names()
    for name in shared:
        assert getattr(planner, name) == getattr(arm, name), name
    assert CBiRRTConfig.from_planning_defaults(arm) == planner


def test_arm_planning_numbers_are_unchanged():
    config = CBiRRTConfig.from_planning_defaults(PlanningDefaults())
    assert asdict(config) == ARM_PLANNING_NUMBERS


@pytest.mark.parametrize("preset", [PlanningDefaults.fast, PlanningDefaults.thorough])
def test_presets_reach_the_planner(preset):
    defaults = preset()
    config = CBiRRTConfig.from_planning_defaults(defaults)
    for name in ("timeout", "max_iterations", "shortcut_iterations", "ik_samples"):
        assert getattr(config, name) == getattr(defaults, name)


def test_overrides_win_and_unknown_options_are_refused():
    config = CBiRRTConfig.from_planning_defaults(PlanningDefaults(), shortcut_iterations=7)
    assert config.shortcut_iterations == 7
    with pytest.raises(TypeError, match="unknown planner options"):
        CBiRRTConfig.from_planning_defaults(PlanningDefaults(), shortcut_iters=7)

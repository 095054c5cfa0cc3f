"""Choosing between the Menagerie and the built-in models: auto, forced sources, entry points."""

from __future__ import annotations

import logging

import pytest

from mj_manipulator.world import menagerie
from mj_manipulator.world.menagerie import MenagerieNotFoundError
from mj_manipulator.world.model_source import (
    MODEL_CHOICES,
    model_spec,
    reset_model_source_log,
    resolve_model_source,
)

LOGGER = "mj_manipulator.world.model_source"


@pytest.fixture
def offline(monkeypatch, tmp_path):
    """No MENAGERIE_ROOT, an empty package cache, an unreachable download host."""
    monkeypatch.delenv("MENAGERIE_ROOT", raising=False)
    monkeypatch.setenv("MENAGERIE_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("MENAGERIE_BASE_URL", "http://127.0.0.1:9/assets")
    monkeypatch.setattr(menagerie, "_probed", {})
    reset_model_source_log()
    yield
    reset_model_source_log()


@pytest.fixture
def fake_root(monkeypatch, tmp_path):
    """A MENAGERIE_ROOT holding (empty) folders of the iiwa and the 2F-85 only."""
    for name in ("kuka_iiwa_14", "robotiq_2f85"):
        (tmp_path / name).mkdir()
    monkeypatch.setenv("MENAGERIE_ROOT", str(tmp_path))
    reset_model_source_log()
    yield tmp_path
    reset_model_source_log()


def _lines(caplog) -> list[tuple[int, str]]:
    return [(r.levelno, r.getMessage()) for r in caplog.records if r.name == LOGGER]


def test_auto_falls_back_to_builtin_with_one_warning(offline, caplog):
    caplog.set_level(logging.INFO, logger=LOGGER)
    group = ("kuka_iiwa_14", "robotiq_2f85")
    assert resolve_model_source(group) == "builtin"
    assert resolve_model_source(group, "auto") == "builtin"
    assert resolve_model_source(group, "builtin") == "builtin"
    ((level, message),) = _lines(caplog)  # logged once, and not for the forced choice
    assert level == logging.WARNING
    assert message.startswith("robot models: built-in (kuka_iiwa_14, robotiq_2f85); ")
    assert "127.0.0.1 is unreachable" in message and "MENAGERIE_ROOT" in message


def test_auto_uses_the_menagerie_only_when_every_model_is_there(fake_root, caplog):
    caplog.set_level(logging.INFO, logger=LOGGER)
    assert resolve_model_source(("kuka_iiwa_14", "robotiq_2f85")) == "menagerie"
    assert resolve_model_source("universal_robots_ur5e") == "builtin"
    assert resolve_model_source(["universal_robots_ur5e", "robotiq_2f85"]) == "builtin"
    lines = _lines(caplog)
    assert lines[0] == (
        logging.INFO,
        "robot models: MuJoCo Menagerie (kuka_iiwa_14, robotiq_2f85, from MENAGERIE_ROOT)",
    )
    assert len(lines) == 3 and all(level == logging.WARNING for level, _ in lines[1:])
    assert "MENAGERIE_ROOT has no folder 'universal_robots_ur5e'" in lines[1][1]
    assert str(fake_root) not in " ".join(m for _, m in lines)


def test_forced_menagerie_raises_when_unavailable(offline):
    with pytest.raises(MenagerieNotFoundError, match="model='builtin'"):
        resolve_model_source("franka_emika_panda", "menagerie")
    with pytest.raises(MenagerieNotFoundError):
        model_spec("franka_emika_panda", "menagerie")


def test_models_without_a_builtin_need_the_menagerie(offline):
    with pytest.raises(ValueError, match="no built-in model for"):
        resolve_model_source("kinova_gen3", "builtin")
    with pytest.raises(MenagerieNotFoundError):
        resolve_model_source("kinova_gen3")  # auto: nothing to fall back to


@pytest.mark.parametrize(
    "names,model,error",
    [
        ("franka_emika_panda", "meshes", "model must be one of"),
        ((), "auto", "names must be"),
        (["franka_emika_panda", ""], "auto", "names must be"),
    ],
)
def test_bad_arguments(names, model, error):
    with pytest.raises(ValueError, match=error):
        resolve_model_source(names, model)


def test_choices():
    assert MODEL_CHOICES == ("auto", "menagerie", "builtin")


def test_builtin_entry_points_are_named_like_the_menageries():
    scene = model_spec("franka_emika_panda", "builtin")
    assert scene.geom("floor") is not None
    bare = model_spec("franka_emika_panda", "builtin", entry="panda")
    assert bare.geom("floor") is None and bare.body("link7") is not None
    hand = model_spec("franka_emika_panda", "builtin", entry="hand").compile()
    assert hand.body(1).name == "hand" and hand.nu == 1 and hand.actuator(0).name == "actuator8"
    gripper = model_spec("robotiq_2f85", "builtin", entry="2f85")
    assert gripper.site("grasp_site") is not None
    with pytest.raises(ValueError, match=r"no entry point 'arm'.*scene, iiwa14"):
        model_spec("kuka_iiwa_14", "builtin", entry="arm")


@pytest.mark.menagerie()
@pytest.mark.parametrize(
    "name,entry",
    [
        ("franka_emika_panda", None),
        ("franka_emika_panda", "panda"),
        ("franka_emika_panda", "hand"),
        ("kuka_iiwa_14", "iiwa14"),
        ("universal_robots_ur5e", "ur5e"),
        ("robotiq_2f85", "2f85"),
    ],
)
def test_both_sources_name_bodies_joints_and_actuators_alike(name, entry):
    """The built-in entry point has the Menagerie one's joints, actuators and (most) bodies."""
    ref = model_spec(name, "menagerie", entry=entry).compile()
    own = model_spec(name, "builtin", entry=entry).compile()

    def names(model, kind, count):
        return {getattr(model, kind)(i).name for i in range(count)}

    assert names(own, "actuator", own.nu) == names(ref, "actuator", ref.nu)
    ref_joints = names(ref, "joint", ref.njnt)
    assert names(own, "joint", own.njnt) <= ref_joints | {"left_pad_joint", "right_pad_joint"}
    assert names(own, "body", own.nbody) <= names(ref, "body", ref.nbody) | {
        "left_pad",
        "right_pad",
    }

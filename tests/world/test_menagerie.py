"""Menagerie lookup through MENAGERIE_ROOT and the mujoco-menagerie package."""

import pytest

from mj_manipulator.world.menagerie import (
    MenagerieNotFoundError,
    menagerie_file,
    menagerie_model_dir,
    menagerie_root,
    menagerie_scene,
)


def test_scene_resolves(panda_dir):
    assert menagerie_scene("franka_emika_panda").name == "scene.xml"
    assert menagerie_file("franka_emika_panda", "panda.xml").parent == panda_dir


def test_missing_file_lists_options(panda_dir):
    with pytest.raises(MenagerieNotFoundError, match=r"panda\.xml"):
        menagerie_file("franka_emika_panda", "nope.xml")


def test_unknown_model_and_bad_name():
    with pytest.raises(MenagerieNotFoundError, match="unknown Menagerie model"):
        menagerie_model_dir("no_such_robot_anywhere")
    with pytest.raises(ValueError, match="name must be"):
        menagerie_model_dir("")


def test_root_env_var(monkeypatch, tmp_path):
    monkeypatch.setenv("MENAGERIE_ROOT", str(tmp_path))
    assert menagerie_root() == tmp_path
    monkeypatch.setenv("MENAGERIE_ROOT", str(tmp_path / "missing"))
    assert menagerie_root() is None

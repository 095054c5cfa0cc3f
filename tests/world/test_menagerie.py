"""Menagerie lookup: MENAGERIE_ROOT, the mujoco-menagerie cache, a download bounded by a probe."""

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


# ------------------------------------------------------------------ without a local copy
@pytest.fixture
def offline(monkeypatch, tmp_path):
    """No MENAGERIE_ROOT, an empty package cache, and a fresh probe memory."""
    from mj_manipulator.world import menagerie

    monkeypatch.delenv("MENAGERIE_ROOT", raising=False)
    monkeypatch.setenv("MENAGERIE_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(menagerie, "_probed", {})
    return menagerie


@pytest.mark.parametrize("url", ["http://127.0.0.1:9/assets", "https://no-such-host.invalid/a"])
def test_download_gives_up_within_the_probe_timeout(offline, monkeypatch, url):
    import time

    monkeypatch.setenv("MENAGERIE_BASE_URL", url)
    monkeypatch.setattr(offline, "DOWNLOAD_PROBE_TIMEOUT", 0.3)
    t0 = time.perf_counter()
    with pytest.raises(MenagerieNotFoundError, match="unreachable") as info:
        menagerie_model_dir("franka_emika_panda")
    assert time.perf_counter() - t0 < 1.5
    assert "Set MENAGERIE_ROOT to a local MuJoCo Menagerie checkout" in str(info.value)
    assert "shared" not in str(info.value)


def test_a_hanging_connection_is_abandoned_at_the_timeout(offline, monkeypatch):
    """A silently dropped connection (or a DNS lookup that hangs) counts as unreachable."""
    import time

    def hang(*args, **kwargs):
        time.sleep(3)
        raise OSError("timed out")

    monkeypatch.setattr(offline.socket, "create_connection", hang)
    t0 = time.perf_counter()
    assert not offline._connects("example.org", 443, 0.2)
    assert time.perf_counter() - t0 < 0.5


def test_an_unreachable_host_is_probed_once(offline, monkeypatch):
    monkeypatch.setenv("MENAGERIE_BASE_URL", "http://127.0.0.1:9/assets")
    calls = []
    monkeypatch.setattr(offline, "_connects", lambda *a: calls.append(a) or False)
    for name in ("franka_emika_panda", "kuka_iiwa_14", "robotiq_2f85"):
        assert not offline.menagerie_available(name)
    assert calls == [("127.0.0.1", 9, offline.DOWNLOAD_PROBE_TIMEOUT)]
    assert not offline.menagerie_available("kuka_iiwa_14", download=False)
    assert len(calls) == 1  # no probe when downloads are not allowed


def test_a_model_in_the_package_cache_is_used_without_network(offline, monkeypatch, tmp_path):
    import mujoco_menagerie

    monkeypatch.setattr(offline, "_connects", lambda *a: pytest.fail("probed the network"))
    robot = mujoco_menagerie.get("robotiq_2f85")
    folder = mujoco_menagerie.Cache().model_path(robot)
    folder.mkdir(parents=True)
    (folder / ".complete").write_text("{}")
    found = offline.locate_menagerie_model("robotiq_2f85")
    assert (found.path, found.origin) == (folder, "cache")


def test_menagerie_root_without_the_model_names_no_path(monkeypatch, tmp_path):
    from mj_manipulator.world.menagerie import locate_menagerie_model

    (tmp_path / "kuka_iiwa_14").mkdir()
    monkeypatch.setenv("MENAGERIE_ROOT", str(tmp_path))
    assert locate_menagerie_model("kuka_iiwa_14").origin == "MENAGERIE_ROOT"
    with pytest.raises(MenagerieNotFoundError, match="MENAGERIE_ROOT has no folder") as info:
        locate_menagerie_model("franka_emika_panda")
    assert str(tmp_path) not in str(info.value)
    assert info.value.reason == "MENAGERIE_ROOT has no folder 'franka_emika_panda'"

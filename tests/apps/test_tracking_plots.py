"""The tracking-study figure (scripts/trajectory_tracking_study.py): titles, labels, legends."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

to_rgba = pytest.importorskip("matplotlib.colors").to_rgba

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "trajectory_tracking_study.py"
JOINTS = ["joint1", "joint2", "joint3"]


@pytest.fixture(scope="module")
def study():
    """The study script, imported as a module."""
    spec = importlib.util.spec_from_file_location("trajectory_tracking_study", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up by name
    spec.loader.exec_module(module)
    return module


@pytest.fixture
def log(study):
    """A short synthetic log: the measurement follows the command one tick late."""
    t = np.arange(0.0, 1.0, 0.01)
    q_cmd = np.column_stack([np.sin(t * (j + 1)) for j in range(len(JOINTS))])
    q_act = np.vstack([q_cmd[:1], q_cmd[:-1]])
    return study.TrackingLog(
        t=t,
        q_cmd=q_cmd,
        qd_cmd=np.gradient(q_cmd, t, axis=0),
        q_act=q_act,
        saturated=np.zeros_like(q_cmd, dtype=bool),
        motion_end=0.8,
        control_dt=0.01,
        trajectory_time=0.8,
    )


def _legend_texts(ax) -> list[str]:
    legend = ax.get_legend()
    assert legend is not None, f"panel {ax.get_title()!r} has no legend"
    return [text.get_text() for text in legend.get_texts()]


def test_every_panel_has_a_title_units_and_a_legend(study, log):
    figure = study.plot_tracking(log, JOINTS, "franka")
    axes = figure.get_axes()
    assert len(axes) == len(JOINTS) + 1
    assert "franka" in figure.get_suptitle()
    for ax in axes:
        assert ax.get_title()
        assert ax.get_xlabel() == "time (s)"
        assert "(" in ax.get_ylabel() and ax.get_ylabel().endswith(")")
    for ax, joint in zip(axes[:-1], JOINTS, strict=True):
        assert ax.get_title() == joint
        assert ax.get_ylabel() == "position (rad)"
        assert {"commanded", "measured"} <= set(_legend_texts(ax))
    error = axes[-1]
    assert error.get_ylabel() == "error (deg)"
    assert set(JOINTS) <= set(_legend_texts(error))


def test_commanded_and_measured_differ_in_colour_and_style(study, log):
    figure = study.plot_tracking(log, JOINTS)
    for ax in figure.get_axes()[:-1]:
        lines = {line.get_label(): line for line in ax.get_lines()}
        cmd, act = lines["commanded"], lines["measured"]
        assert to_rgba(cmd.get_color()) != to_rgba(act.get_color())
        assert cmd.get_linestyle() != act.get_linestyle()
        np.testing.assert_allclose(cmd.get_ydata(), log.q_cmd[:, JOINTS.index(ax.get_title())])


def test_error_curves_are_in_degrees_and_distinguishable(study, log):
    error = study.plot_tracking(log, JOINTS).get_axes()[-1]
    curves = [line for line in error.get_lines() if line.get_label() in JOINTS]
    assert len(curves) == len(JOINTS)
    styles = {(to_rgba(c.get_color()), c.get_linestyle()) for c in curves}
    assert len(styles) == len(JOINTS)
    np.testing.assert_allclose(curves[0].get_ydata(), np.degrees(log.q_cmd - log.q_act)[:, 0])


def test_write_plot_saves_a_png(study, log, tmp_path):
    path = tmp_path / "plots" / "tracking.png"
    study.write_plot(path, log, JOINTS, "franka")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_joint_names_must_match_the_log(study, log):
    with pytest.raises(ValueError, match="joint_names"):
        study.plot_tracking(log, JOINTS[:2])

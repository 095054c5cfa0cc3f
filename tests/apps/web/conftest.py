"""Fixtures of the web UI tests: a Chromium to drive, skipping only where none can be had."""

from __future__ import annotations

import pytest

from mj_manipulator.apps.web.headless import find_chromium


@pytest.fixture(scope="session")
def chromium() -> str:
    """Path of the system Chromium (``.ci/run`` installs Debian's ``chromium``)."""
    pytest.importorskip("playwright.sync_api", reason="playwright is not installed (dev extra)")
    path = find_chromium()
    if path is None:
        pytest.skip("no Chromium executable (apt-get install chromium, or set MJ_CHROMIUM)")
    return path

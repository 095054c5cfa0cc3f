"""Fixtures of the batch tests (helpers live in ``batch_support``, tasks in ``batch_tasks``)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

# Appended, not prepended: ``from conftest import ...`` elsewhere must find tests/conftest.py.
sys.path.append(str(Path(__file__).parent))

from batch_support import pair_specs

from mj_manipulator.batch import DatasetSettings, SerialBackend, run_batch


@pytest.fixture(scope="session")
def serial_reference(tmp_path_factory):
    """The pair runs of SEEDS in this process (one robot reused), with a LeRobot dataset."""
    out = tmp_path_factory.mktemp("serial")
    dataset = DatasetSettings(out / "dataset", "lerobot")
    return run_batch(pair_specs(), SerialBackend(), out, dataset=dataset, progress=False)

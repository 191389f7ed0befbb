# Copyright 2026 spa_gripper contributors
# SPDX-License-Identifier: Apache-2.0
"""Shared fixtures: repository paths and the loaded presets."""

import os
from pathlib import Path
import tempfile

import pytest

from spa_gripper.core.model.presets import DESIGN_NAMES, load_design, load_pump

# The gain cache of this run lives in a folder of its own (the processes the integration tests
# start inherit it): tests never read or write the user's cache.
os.environ['SPA_GRIPPER_CACHE_DIR'] = tempfile.mkdtemp(prefix='spa_gripper_cache_')

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope='session')
def repo() -> Path:
    """Root of the source checkout."""
    return REPO


@pytest.fixture(scope='session')
def designs():
    """The four Table II presets, by name."""
    return {name: load_design(name) for name in DESIGN_NAMES}


@pytest.fixture(scope='session')
def pump():
    """The shipped syringe pump preset."""
    return load_pump()

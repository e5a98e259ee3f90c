"""Shared fixtures: the shipped DBC paths and leak-checked virtual buses."""

from __future__ import annotations

import itertools
import os

import pytest

from vecu import dbc

_channel_ids = itertools.count()


@pytest.fixture
def dbc_paths():
    return {
        "inputs": dbc.path(dbc.INPUTS),
        "outputs": dbc.path(dbc.OUTPUTS),
        "truth": dbc.path(dbc.TRUTH),
    }


@pytest.fixture
def virtual_channel():
    """A virtual-bus channel name unique to this test (no cross-talk between tests)."""
    return f"vecu-test-{os.getpid()}-{next(_channel_ids)}"

"""Shared fixtures: the shipped DBC paths and leak-checked virtual buses."""

from __future__ import annotations

import itertools
import os

import pytest

import dbc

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


def pytest_collection_modifyitems(config, items):
    """The campaign tests run last: they start a dask client, scheduler and cluster in this
    process, and what distributed leaves behind after closing them (measured: a 4 KB block
    traced during the next test) would show in the allocation tests of ecu/ and plant/."""

    def last(item) -> bool:
        return "/tests/campaign/" in str(item.path)

    items[:] = [it for it in items if not last(it)] + [it for it in items if last(it)]

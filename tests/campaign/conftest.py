"""A real dask LocalCluster of 2 worker processes, shared by the module's tests."""

from __future__ import annotations

import contextlib
import sys

import pytest


@pytest.fixture(scope="package")
def client():
    from vecu.tools.campaign.engine import close_client, open_client
    from vecu.tools.rig.embedded import EmbeddedRun

    # fill the numba cache here first: two workers compiling at once would only be slower
    EmbeddedRun(model="twotrack", duration=0.05, bus="lockstep").run()
    c = open_client(workers=2)
    try:
        c.wait_for_workers(2, timeout=60)
        yield c
    finally:
        close_client(c)


def write_spec(path, body: str):
    path.write_text(body, encoding="utf-8")
    return path


@contextlib.contextmanager
def by_value(module_name: str):
    """The functions of test module ``module_name`` travel to the workers whole (cloudpickle):
    a worker cannot import a test module by the name pytest gave it."""
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[module_name])
    try:
        yield
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[module_name])

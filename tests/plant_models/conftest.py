"""Shared recorded runs of the plant (each simulated once per test session)."""

from __future__ import annotations

import functools

import pytest

from vecu.plant.simulator import Simulation


@functools.cache
def recorded(scenario: str, model: str) -> tuple[dict, Simulation]:
    """The scenario run to its end on ``model``, truth recorded at every plant step."""
    sim = Simulation(scenario, model)
    return sim.run(None), sim


@pytest.fixture(scope="session")
def record():
    return recorded

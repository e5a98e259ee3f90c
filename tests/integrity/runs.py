"""Helpers of the integrity tests: a sensor fault as a function of the samples, a per-cycle log.

(Most faults come from the plant's catalogue, ``plant.sensors.faults``; ``faulty`` is for the
ones a test shapes itself, e.g. a step of every wheel.)
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from vecu.plant.scenarios import LateralProgram, LongitudinalSegment, Scenario
from vecu.tools.rig.embedded import EmbeddedRun


def faulty(run: EmbeddedRun, fn: Callable[[float, np.ndarray], None]) -> None:
    """Let ``fn(t_s, meas)`` alter every sensor sample before it is encoded."""
    sample = run.suite.sample

    def faulty_sample(t_ns: int):
        meas = sample(t_ns)
        fn(t_ns * 1e-9, meas)
        return meas

    run.suite.sample = faulty_sample


def record(run: EmbeddedRun, what: Callable[[EmbeddedRun], object]) -> list:
    """``what(run)`` after every ECU cycle, as (t [s], value) pairs (t rounded to 10 us)."""
    rows: list = []
    inner = run.cycle

    def cycle(k: int, t_ns: int) -> None:
        inner(k, t_ns)
        rows.append((round(t_ns * 1e-9, 5), what(run)))

    run.cycle = cycle
    return rows


def straight_pedal(
    v0: float, t_go: float, duration: float, *, brake: float = 0.0, throttle: float = 0.0
) -> Scenario:
    """Straight at v0 (speed held) on vehicle 2, then a constant pedal from ``t_go`` (brake
    force [N], throttle [-])."""
    return Scenario(
        name="straight_pedal",
        description="straight, speed held, then a constant pedal",
        duration=duration,
        initial_speed=v0,
        vehicle=2,
        longitudinal=(
            LongitudinalSegment(t=0.0, mode="speed", speed=v0),
            LongitudinalSegment(t=t_go, mode="pedal", throttle=throttle, brake_force=brake),
        ),
        lateral=LateralProgram(mode="swa", points=((0.0, 0.0),)),
    )


def held_speed(
    name: str, description: str, v: float, duration: float, lateral: LateralProgram
) -> Scenario:
    """Vehicle 2 at speed ``v`` held throughout, steered by ``lateral``."""
    return Scenario(
        name=name,
        description=description,
        duration=duration,
        initial_speed=v,
        vehicle=2,
        longitudinal=(LongitudinalSegment(t=0.0, mode="speed", speed=v),),
        lateral=lateral,
    )

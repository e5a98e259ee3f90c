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


def run_with_quality(run: EmbeddedRun, counters: tuple[int, ...] = ()) -> tuple:
    """Run ``run``, recording after every ECU cycle the per-estimate quality codes (EST_QUALITY,
    ``valid_metrics.KEYS`` order), SENSOR_FAULT and the counters ``c[i]`` for i in
    ``counters``. Returns (the run's result, t [s], quality (n, keys), SENSOR_FAULT (n,),
    counters (n, len(counters)) as integers)."""
    from vecu.ecu.runtime.iomap import O_Q, O_SENSOR_FAULT
    from vecu.tools.bench.valid_metrics import KEYS

    def what(r: EmbeddedRun) -> list[float]:
        v, io = r.ecu.outputs.values, r.ecu.io
        return (
            [v[io[O_Q + i]] for i in range(len(KEYS))]
            + [v[io[O_SENSOR_FAULT]]]
            + [float(r.ecu.c[i]) for i in counters]
        )

    rows = record(run, what)
    res = run.run()
    n = res.t.size
    a = np.array([r for _, r in rows])[:n]
    t = np.array([t for t, _ in rows])[:n]
    k = len(KEYS)
    return res, t, a[:, :k], a[:, k], a[:, k + 1 :].astype(int)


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

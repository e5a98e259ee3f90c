"""One plant run, several ECUs: every observer mode scored on the very same frames.

``run_modes(scenario, vehicle, sensors, seed, modes)`` simulates the plant once
(``tools.rig.embedded.EmbeddedRun`` with the first mode) and feeds every frame the plant puts on
the bus to a shadow ECU per further mode, each on a queue bus of its own (it receives exactly
what the main ECU receives, in the same cycles; what it sends is dropped). Each ECU is recorded
and scored by ``tools.rig.embedded.EstimateRecorder``, so the figures of a mode here equal those of
``vecu run --mode M`` on the same scenario, vehicle, sensors and seed (a test checks it).
"""

from __future__ import annotations

import dataclasses

from vecu.ecu.observer import MODE_NAMES
from vecu.ecu.runtime.ecu import ObserverEcu
from vecu.plant.scenarios import Scenario
from vecu.tools.buses.queue import QueueBus
from vecu.tools.cli.plantopts import load_scenario
from vecu.tools.rig.embedded import EmbeddedRun, EstimateRecorder, observer_params_for


def scenario_for(name: str, vehicle: int | None) -> Scenario:
    """A shipped scenario (or file) on the CommonRoad vehicle ``vehicle`` (None: its own)."""
    sc = load_scenario(name)
    return sc if vehicle is None else dataclasses.replace(sc, vehicle=int(vehicle))


def run_modes(
    scenario: str,
    vehicle: int | None,
    sensors,
    seed: int,
    modes: tuple[str, ...],
    params: str | None = None,
) -> dict[str, dict]:
    """{mode: {"metrics": ..., "counters": ...}} for one plant run seen by one ECU per mode."""
    sc = scenario_for(scenario, vehicle)
    params = params or observer_params_for(sc.vehicle)
    first, *rest = modes
    run = EmbeddedRun(
        sc, seed=seed, sensors=sensors, params=params, mode=MODE_NAMES.index(first), truth=False
    )
    cfg = run.suite.cfg
    shadows = []
    for name in rest:
        bus = QueueBus()
        ecu = ObserverEcu(
            bus,
            params=params,
            mode=MODE_NAMES.index(name),
            imu_gravity=bool(cfg.imu.enabled and cfg.imu.gravity),
            publish_timing=False,
        )
        shadows.append((name, bus, ecu, EstimateRecorder(ecu, run.recorder.t.size)))
    run.broadcaster.listeners.append(lambda msg: [s[1].feed(msg) for s in shadows])
    inner = run.cycle

    def cycle(k: int, t_ns: int) -> None:
        inner(k, t_ns)
        for _name, _bus, ecu, rec in shadows:
            ecu.step(t_ns)
            rec.record(k, t_ns, run.sim.truth)

    run.cycle = cycle
    try:
        res = run.run()
    finally:
        for _name, bus, _ecu, _rec in shadows:
            bus.shutdown()
    out = {first: {"metrics": res.metrics, "counters": res.counters}}
    for name, _bus, ecu, rec in shadows:
        metrics = rec.result(run.cycles_done)[4]
        out[name] = {"metrics": metrics, "counters": ecu.counters()}
    return out

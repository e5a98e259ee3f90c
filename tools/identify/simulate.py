"""Source (a) of the identification data: a scenario simulated on the multi-body plant.

``simulate(scenario, vehicle)`` runs ``tools.rig.embedded.EmbeddedRun`` (plant, sensor models, the
bus and an ECU in lockstep) with the scenario's vehicle replaced by CommonRoad set ``vehicle``
and records, per 10 ms cycle, the input frames as the ECU decodes them (through the same
``CycleDecoder`` as a log) and the plant's exact truth vector of that instant. No truth frames
go on the bus (the truth is taken unquantized from the plant); the ECU runs the paper mode
(its estimates are not used: the run is the car, the ECU is only the bus's other end).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vecu.tools.cli.plantopts import load_scenario, sensor_config
from vecu.tools.identify.table import CycleDecoder, RunTable
from vecu.tools.rig.embedded import EmbeddedRun


class _Recorder(EmbeddedRun):
    """An embedded run that keeps one table row per cycle."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.decoder = CycleDecoder()
        self.broadcaster.listeners.append(self.decoder.take)
        self.meas_rows: list[np.ndarray] = []
        self.truth_rows: list[np.ndarray] = []
        self.times: list[float] = []

    def cycle(self, k: int, t_ns: int) -> None:
        super().cycle(k, t_ns)
        meas, _ = self.decoder.row()
        self.meas_rows.append(meas)
        self.truth_rows.append(self.sim.truth.copy())
        self.times.append(t_ns * 1e-9)


def simulate(
    scenario: str,
    vehicle: int,
    *,
    params: str | Path,
    duration: float | None = None,
    seed: int = 0,
    sensors: str = "realistic",
) -> RunTable:
    """The table of ``scenario`` (a shipped name or a file) driven by CommonRoad ``vehicle``.

    ``params``: the ECU's parameter file (only its decoding matters here); ``duration`` [s]
    cuts the run; ``seed`` and ``sensors`` as in ``vecu run``.
    """
    sc = load_scenario(scenario)
    rec = _Recorder(
        sc,
        model="mb",
        seed=seed,
        sensors=sensor_config(sensors),
        params=str(params),
        mode=0,
        truth=False,
        duration=duration,
        vehicle=vehicle,
    )
    rec.run()
    return RunTable(
        name=sc.name,
        t=np.array(rec.times),
        meas=np.array(rec.meas_rows).reshape(-1, 8),
        truth=np.array(rec.truth_rows),
        source=f"simulated: {sc.name}, vehicle {vehicle}, {sensors} sensors, seed {seed}",
    )

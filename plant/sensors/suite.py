"""The sensor suite: every sensor model of the car behind two calls.

``on_plant_step(truth, t_ns)`` is the plant's step listener (``Simulation.add_step_listener``):
it keeps the latest truth vector (``plant.truth``) and turns the toothed wheels.
``sample(t_ns)`` is called at each 100 Hz frame instant and writes the measurement vector
``meas`` (``plant.sensors.slots``) that the broadcaster encodes. A sample uses the truth of
the last plant step at or before t_ns (zero-order hold, no interpolation).

Seeding: one seed for the suite; ``numpy.random.SeedSequence(seed).spawn(3)`` gives the ABS,
IMU and SAS their own Generator, so the same seed gives bit-identical samples and switching
one sensor's effects does not change another sensor's random stream.

Faults (``cfg.faults``, ``plant.sensors.faults``) are applied last, to the finished sample;
without faults that step is skipped, and the samples are bit-identical to a suite that has none.
"""

from __future__ import annotations

import numpy as np

from plant import truth as T
from plant.sensors import slots as S
from plant.sensors.abs_wheel import ToothedWheels
from plant.sensors.config import SensorConfig, validate
from plant.sensors.faults import FaultInjector
from plant.sensors.imu import Imu
from plant.sensors.sas import SteeringAngleSensor


class SensorSuite:
    """ABS (4 wheels), IMU and steering-angle sensor with one configuration and one seed."""

    def __init__(self, cfg: SensorConfig | None = None, seed: int = 0) -> None:
        self.cfg = cfg if cfg is not None else SensorConfig.realistic()
        validate(self.cfg)
        self.seed = seed
        s_abs, s_imu, s_sas = np.random.SeedSequence(seed).spawn(3)
        self.abs = ToothedWheels(self.cfg.abs, np.random.default_rng(s_abs))
        self.imu = Imu(self.cfg.imu, np.random.default_rng(s_imu))
        self.sas = SteeringAngleSensor(self.cfg.sas, np.random.default_rng(s_sas))
        self._edge_timing = self.cfg.abs.enabled
        # None without faults: the fault-free sample takes no extra step
        self.faults = FaultInjector(self.cfg.faults) if self.cfg.faults else None
        self.truth = T.new_truth()  # latest plant truth
        self.t_step_ns = -1  # [ns] time of the latest plant step (-1: none yet)
        self.meas = S.new_measurement()
        self.samples = 0  # samples taken

    def attach(self, sim) -> None:
        """Listen to a ``plant.simulator.Simulation``: take its current state as the first
        step (so a sample at t = 0 sees the initial truth) and every later plant step."""
        self.on_plant_step(sim.truth, int(sim.t_ns))
        sim.add_step_listener(self.on_plant_step)

    def on_plant_step(self, truth: np.ndarray, t_ns: int) -> None:
        """Plant step listener: remember ``truth`` at ``t_ns`` and latch the ABS edges."""
        np.copyto(self.truth, truth)
        self.t_step_ns = t_ns
        if self._edge_timing:
            self.abs.advance(self.truth[T.OMEGA : T.OMEGA + 4], t_ns)

    def sample(self, t_ns: int) -> np.ndarray:
        """Take one sample of every sensor at ``t_ns``; returns ``meas`` (updated in place)."""
        m = self.meas
        ws = m[S.WS : S.WS + 4]
        wq = m[S.WS_QUALITY : S.WS_QUALITY + 4]
        if self._edge_timing:
            self.abs.measure(t_ns, ws, wq)
        elif self.t_step_ns >= 0:
            np.abs(self.truth[T.OMEGA : T.OMEGA + 4], out=ws)
            wq[:] = S.Q_OK
        self.imu.sample(self.truth, m)
        self.sas.sample(self.truth, m)
        if self.faults is not None:
            self.faults.apply(t_ns, m)
        self.samples += 1
        return m

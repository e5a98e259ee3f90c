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

Compiled: the step hook is one kernel (``suite_step``: the truth copy and the ABS edges), which
``plant.fused`` also calls inside its compiled plant steps (``step_hook`` gives it the
arrays); a sample is the sensors' random draws (numpy's generators, as before) and one kernel
(``suite_sample``: ABS period measurement, IMU, SAS), then the faults in Python.
"""

from __future__ import annotations

import numpy as np

from vecu.common.jit import kernel
from vecu.plant import truth as T
from vecu.plant.sensors import slots as S
from vecu.plant.sensors.abs_wheel import ToothedWheels, abs_measure, abs_step
from vecu.plant.sensors.config import SensorConfig, validate
from vecu.plant.sensors.faults import FaultInjector
from vecu.plant.sensors.imu import Imu, imu_sample
from vecu.plant.sensors.sas import SteeringAngleSensor, sas_sample


@kernel
def suite_step(truth, t_ns, s_truth, t_step, edge, phi, omega_prev, j_next, ring, head, count,
               bounds, t_abs, res_ns) -> None:  # fmt: skip
    """The step hook: ``s_truth`` = ``truth``, ``t_step[0]`` = ``t_ns``, and with ``edge``
    the toothed wheels turned to ``t_ns`` (``abs_step``)."""
    s_truth[:] = truth
    t_step[0] = t_ns
    if edge:
        omega = s_truth[T.OMEGA : T.OMEGA + 4]
        abs_step(phi, omega_prev, j_next, ring, head, count, bounds, omega, t_abs, t_ns, res_ns)


@kernel
def suite_sample(t_ns, truth, t_step, edge, ring, head, count, pitch, window_ns, degraded_ns,
                 timeout_ns, res_ns, bias, sigma, n_imu, noisy, gravity, s_sigma, s_res,
                 n_sas, m) -> None:  # fmt: skip
    """One sample of every sensor into ``m`` (the random draws already in ``n_imu``,
    ``n_sas``): ABS wheel speeds (edge timing, or |omega| of the truth once a step was seen),
    IMU, SAS."""
    ws = m[S.WS : S.WS + 4]
    wq = m[S.WS_QUALITY : S.WS_QUALITY + 4]
    if edge:
        abs_measure(ring, head, count, t_ns, pitch, window_ns, degraded_ns, timeout_ns, res_ns,
                    ws, wq)  # fmt: skip
    elif t_step[0] >= 0:
        for w in range(4):
            ws[w] = abs(truth[T.OMEGA + w])
            wq[w] = S.Q_OK
    imu_sample(truth, bias, sigma, n_imu, noisy, gravity, m)
    sas_sample(truth, s_sigma, s_res, n_sas, m)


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
        self.t_step = np.full(1, -1, dtype=np.int64)  # [ns] latest plant step (-1: none yet)
        self.meas = S.new_measurement()
        self.samples = 0  # samples taken
        a, c = self.abs, self.cfg.abs  # the kernels' arguments, built once
        self._hook = (self.truth, self.t_step, self._edge_timing, *a.step_arrays(), a.t_last,
                      c.timer_res_ns)  # fmt: skip
        self._sample_args = (self.truth, self.t_step, self._edge_timing, a.ring, a.head, a.count,
                             a.pitch, c.window_ns, c.degraded_age_ns, c.timeout_ns,
                             c.timer_res_ns, *self.imu.kernel_args(), *self.sas.kernel_args(),
                             self.meas)  # fmt: skip

    @property
    def t_step_ns(self) -> int:
        """[ns] time of the latest plant step (-1: none yet)."""
        return int(self.t_step[0])

    def step_hook(self) -> tuple:
        """The arguments of ``suite_step`` after ``t_ns`` (for ``plant.fused``)."""
        return self._hook

    def attach(self, sim) -> None:
        """Listen to a ``plant.simulator.Simulation``: take its current state as the first
        step (so a sample at t = 0 sees the initial truth) and every later plant step."""
        self.on_plant_step(sim.truth, int(sim.t_ns))
        sim.add_step_listener(self.on_plant_step)

    def on_plant_step(self, truth: np.ndarray, t_ns: int) -> None:
        """Plant step listener: remember ``truth`` at ``t_ns`` and latch the ABS edges."""
        suite_step(truth, t_ns, *self._hook)

    def sample(self, t_ns: int) -> np.ndarray:
        """Take one sample of every sensor at ``t_ns``; returns ``meas`` (updated in place)."""
        m = self.meas
        self.imu.draw()
        self.sas.draw()
        suite_sample(t_ns, *self._sample_args)
        if self.faults is not None:
            self.faults.apply(t_ns, m)
        self.samples += 1
        return m

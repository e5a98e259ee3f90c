"""The embedded default: plant and ECU in one process on python-can's ``virtual`` bus.

One cycle of simulated time t (10 ms apart), in this order:
    plant.advance_to(t)        plant steps (1 ms) up to t; sensors see every step
    broadcaster.send_due(t)    input (and truth) frames due at t go on the bus
    (frames of senders with a phase: each at its own instant te up to the ECU's deadline
    t + o, the plant advanced to te; the ECU receives them then while it learns)
    ecu.step(t + o)            the ECU drains them, validates, observes, sends its frames
    recorder                   truth (of t) and sent estimates of this cycle are kept; the
                               log writer gets every frame stamped with LOG_EPOCH_S + the
                               instant it was sent
o: the ECU's deadline after the senders' bursts (``ObserverEcu.cycle_phase_ns``, learnt over
the first frames; 0 while learning, and 0 when every frame comes at t, the default: then
the cycle is exactly the one above). With the IMU 2 ms and the steering 7 ms after the wheel
speeds o is about 7.7 ms, and cycle k takes the three of instant t_k; a cycle at t would
take the IMU and the steering of t_(k-1).
Lockstep (default) runs as fast as possible and is deterministic: the same seed gives
the same frames bit for bit and the same candump log. ``realtime=True`` paces the
cycles with ``ecu.runtime.clock.RateKeeper``.

Alignment for scoring: the ECU's cycle at t integrates the observer over the 10 ms
after t with the inputs sampled at t held (zero-order hold, SPEC section 2), so what
it sends at t is its estimate for t + 10 ms; it is scored against the truth at t + 10 ms
(``ALIGN_CYCLES = 1``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import can
import numpy as np

from vecu import dbc
from vecu.common.errors import ConfigError
from vecu.ecu.runtime import iomap as io
from vecu.ecu.runtime import slots as rs
from vecu.ecu.runtime.clock import ECU_CYCLE_NS, NS_PER_MS, RateKeeper
from vecu.ecu.runtime.ecu import ObserverEcu
from vecu.plant import scenarios
from vecu.plant import truth as T
from vecu.plant.broadcaster import Broadcaster
from vecu.plant.scenarios import Scenario
from vecu.plant.sensors.config import PRESETS, SensorConfig
from vecu.plant.sensors.suite import SensorSuite
from vecu.plant.simulator import Simulation
from vecu.plant.variation import Variation
from vecu.tools.buses.lockstep import lockstep_pair
from vecu.tools.rig import rtsetup
from vecu.tools.rig.run_recorder import (
    ALIGN_CYCLES,
    DIAG_NAMES,
    ESTIMATES,
    SCORED_TRUTH,
    EstimateRecorder,
)

BUSES = ("virtual", "lockstep")  # python-can's virtual bus (vecu run), tools.buses.lockstep
LOG_CHANNEL = "vcan0"
# [s] the log's time of t = 0: fixed (the log stays deterministic) and not 0, which
# can-utils' log2asc takes for "no time yet" (it repeats its header for every such frame)
LOG_EPOCH_S = 1_000_000_000.0
_channels = itertools.count()


def observer_params_for(vehicle: int) -> str:
    """The shipped observer parameter set that matches a CommonRoad vehicle number."""
    return f"cr_vehicle{vehicle}"


@dataclass
class RunResult:
    t: np.ndarray  # [s] time of each ECU cycle
    truth: dict[str, np.ndarray]  # aligned with the estimates (ALIGN_CYCLES later)
    est: dict[str, np.ndarray]  # sent estimates (NaN = sent invalid)
    valid: np.ndarray  # 1 where the dependent estimates were sent valid
    step_ns: np.ndarray  # execution time of each ECU cycle [ns]
    counters: dict
    metrics: dict[str, float]
    frames: int
    wall_s: float
    sim_s: float
    log_path: Path | None = None
    realtime: dict = field(default_factory=dict)
    mode_name: str = ""  # the observer mode that ran (ecu.observer.MODE_NAMES)
    # aligned like ``est``: the quality code sent for each estimate (ecu.runtime.quality:
    # 0 VALID, 1 DEGRADED, 2 INVALID), columns in ecu.runtime.iomap.QUALITY_ORDER
    quality: np.ndarray = field(default_factory=lambda: np.zeros((0, io.N_QUALITY), np.int8))
    sensor_fault: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int8))  # 0/1
    diag: np.ndarray = field(  # ECU_DIAG's reasons as sent, columns DIAG_NAMES
        default_factory=lambda: np.zeros((0, len(DIAG_NAMES)), np.int8)
    )
    # aligned like ``est``: the ECU's decoded inputs (tools.replay.consistency.INPUTS)
    inputs: np.ndarray = field(default_factory=lambda: np.zeros((0, 7)))
    # aligned like ``est``: the ekf's stated 1-sigma per estimate (run_recorder.SIGMAS; NaN in
    # the other modes)
    sigma: dict[str, np.ndarray] = field(default_factory=dict)


class EmbeddedRun:
    """Plant + ECU on one in-process virtual bus.

    ``vehicle`` (a CommonRoad parameter set, ``plant.scenarios.VEHICLES``) replaces the
    scenario's own vehicle: the same manoeuvre on another car (identification, accuracy
    bench); the ECU's default parameters follow it (``observer_params_for``).
    ``bus``: ``"virtual"`` (python-can's, the default of ``vecu run``) or ``"lockstep"``
    (``tools.buses.lockstep``, no copies; the same frames, so the same estimates bit for bit).
    ``variation``: the plant's car of a Monte Carlo draw (``plant.variation``); the ECU keeps
    its calibration. ``align`` False: the ECU's deadline stays at t (it does not learn the
    senders' phases; frames after t wait for the next cycle), to show what alignment gives.
    """

    def __init__(
        self,
        scenario: str | Scenario = "paper_braking_in_turn",
        model: str = "mb",
        seed: int = 0,
        sensors: str | SensorConfig = "realistic",
        params: str | None = None,
        mode: int = 0,
        truth: bool = True,
        log_path: str | Path | None = None,
        duration: float | None = None,
        bus_wrapper: Callable | None = None,
        vehicle: int | None = None,
        bus: str = "virtual",
        variation: Variation | None = None,
        align: bool = True,
    ) -> None:
        if vehicle is not None:
            if vehicle not in scenarios.VEHICLES:
                known = ", ".join(map(str, scenarios.VEHICLES))
                raise ConfigError(f"vehicle {vehicle} is not a CommonRoad set; use one of {known}")
            if isinstance(scenario, str):
                scenario = scenarios.load(scenario)
            scenario = dataclasses.replace(scenario, vehicle=vehicle)
        self.sim = Simulation(scenario, model=model, seed=seed, variation=variation)
        if duration is not None:
            self.sim.duration_ns = min(self.sim.duration_ns, round(duration * 1e9))
        cfg = sensors if isinstance(sensors, SensorConfig) else PRESETS[sensors]()
        self.suite = SensorSuite(cfg, seed=seed)
        self.sim.add_step_listener(self.suite.on_plant_step)
        channel = f"vecu-embedded-{os.getpid()}-{next(_channels)}"
        if bus == "lockstep":  # copy-free (tools.buses.lockstep); what campaigns use
            self.plant_bus, ecu_bus = lockstep_pair(channel)
        elif bus == "virtual":
            # the frames keep the plant's send time (simulated) as their timestamp
            self.plant_bus = can.Bus(interface="virtual", channel=channel, preserve_timestamps=True)
            ecu_bus = can.Bus(interface="virtual", channel=channel)
        else:
            raise ConfigError(f"unknown embedded bus {bus!r}; use one of {', '.join(BUSES)}")
        self._buses = [self.plant_bus, ecu_bus]
        self.ecu_bus = bus_wrapper(ecu_bus) if bus_wrapper else ecu_bus
        self.broadcaster = Broadcaster(
            self.plant_bus,
            self.suite,
            dbc.path(dbc.INPUTS),
            dbc.path(dbc.TRUTH) if truth else None,
        )
        # the plant's IMU reads the gravity of roll and pitch unless it is ideal (or set so):
        # the ECU is told, as a calibration would, so that it compensates only what is there
        self.ecu = ObserverEcu(
            self.ecu_bus,
            params=params or observer_params_for(self.sim.scenario.vehicle),
            mode=mode,
            imu_gravity=bool(cfg.imu.enabled and cfg.imu.gravity),
            rx_align=align,
        )
        # The log sees every frame put on the bus, from the senders' side: the plant's
        # frames before any fault injection between the bus and the ECU, the ECU's frames
        # once sent. (Receiving its own frames on the plant's bus instead would cost one
        # more deep copy per frame in python-can's virtual bus.)
        self.broadcaster.listeners.append(self._on_frame)
        self.ecu.frame_listeners.append(self._on_frame)
        self._t_now = 0.0
        self.log_path = Path(log_path) if log_path else None
        self._writer = None
        n = self.sim.duration_ns // ECU_CYCLE_NS + 1
        self._n = n
        self.recorder = EstimateRecorder(self.ecu, n)
        self._step = np.zeros(n, dtype=np.int64)
        self._truth_t = np.zeros(T.N_TRUTH)  # the truth at the cycle's instant t
        self.cycle_truth = self.sim.truth  # what the last cycle was scored on (truth of its t)
        self.frames = 0
        self.cycles_done = 0

    # --- one cycle ------------------------------------------------------------------------
    def cycle(self, k: int, t_ns: int) -> None:
        ecu = self.ecu
        deadline = t_ns + (ecu.cycle_phase_ns or 0)  # the ECU's, after the senders' bursts
        self._deliver(t_ns, deadline)
        truth = self.sim.truth
        if deadline > t_ns:
            np.copyto(self._truth_t, truth)
            truth = self._truth_t
            self._deliver(deadline, deadline)
        self._t_now = deadline * 1e-9
        ecu.step(deadline)
        self._log_traffic(t_ns)
        self.cycle_truth = truth  # the truth of t (the plant may be past t: the deadline)
        self.recorder.record(k, t_ns, truth)
        self._step[k] = ecu.last_step_ns
        self.cycles_done = k + 1

    def _deliver(self, until_ns: int, deadline_ns: int) -> None:
        """The plant advanced to ``until_ns`` and every frame due up to it sent at its own
        instant; while the ECU learns the senders' phases it receives each instant's frames
        then (their arrival stamps), except at its deadline, where its step drains them."""
        sim, bc, ecu = self.sim, self.broadcaster, self.ecu
        while (te := bc.next_due_ns()) <= until_ns:
            sim.advance_to(te)
            self._t_now = te * 1e-9
            bc.send_due(te, sim.truth)
            if te < deadline_ns and ecu.rx_phase.learning:
                ecu.receive(te)
        sim.advance_to(until_ns)

    def _on_frame(self, msg: can.Message) -> None:
        """Every frame put on the bus (plant and ECU), stamped with the cycle's sim time."""
        self.frames += 1
        if self._writer is not None:
            msg.timestamp = LOG_EPOCH_S + self._t_now
            self._writer.on_message_received(msg)

    def _log_traffic(self, t_ns: int) -> None:
        """Discard the ECU's frames that reached the plant's bus (it has no receiver)."""
        bus = self.plant_bus
        for _ in range(10_000):
            if bus.recv(0.0) is None:
                break

    def run(
        self,
        realtime: bool = False,
        progress: Callable[[float], None] | None = None,
        should_stop: Callable[[], bool] | None = None,
    ) -> RunResult:
        if self.log_path is not None:
            self.log_path.parent.mkdir(parents=True, exist_ok=True)
            self._writer = can.CanutilsLogWriter(str(self.log_path), channel=LOG_CHANNEL)
        keeper = RateKeeper(ECU_CYCLE_NS) if realtime else None
        self.ecu.publish_timing = realtime
        # real time: the process set-up of real-time loops (tools.rig.rtsetup); lockstep: none
        setup = rtsetup.realtime() if realtime else contextlib.nullcontext()
        wall0 = time.perf_counter()
        stopped = False
        try:
            with setup as done:
                for k in range(self._n):
                    if should_stop is not None and should_stop():
                        stopped = True
                        break
                    if keeper is not None and k and keeper.wait():
                        self.ecu.c[rs.C_DEADLINE_MISSES] += 1
                    self.cycle(k, k * ECU_CYCLE_NS)
                    if progress is not None and k % 50 == 0:
                        progress(k / (self._n - 1))
        finally:
            self.close()
        wall = time.perf_counter() - wall0
        if progress is not None and not stopped:  # a run cut short is not at 100 %
            progress(1.0)
        return self._result(wall, keeper, done)

    def close(self) -> None:
        # the listeners are bound methods of this run: drop them so that the run, its
        # ECU and its broadcaster are freed by reference counting, not by a later GC pass
        self.broadcaster.listeners.clear()
        self.ecu.frame_listeners.clear()
        if self._writer is not None:
            self._writer.stop()
            self._writer = None
        for b in self._buses:
            b.shutdown()
        self._buses = []

    def _result(self, wall: float, keeper: RateKeeper | None, setup=None) -> RunResult:
        n = self.cycles_done
        tt, truth, est, valid, metrics = self.recorder.result(n)
        quality, sensor_fault, diag = self.recorder.codes(n)
        steps = self._step[1:n]
        metrics["ecu_cycle_median_us"] = float(np.median(steps)) / 1e3 if steps.size else 0.0
        metrics["ecu_cycle_p99_us"] = float(np.percentile(steps, 99)) / 1e3 if steps.size else 0.0
        return RunResult(
            t=tt,
            truth=truth,
            est=est,
            valid=valid,
            step_ns=self._step[:n],
            counters=self.ecu.counters(),
            metrics=metrics,
            frames=self.frames,
            wall_s=wall,
            sim_s=n * ECU_CYCLE_NS / 1e9,
            log_path=self.log_path,
            realtime=keeper.summary() | {"setup": setup} if keeper else {},
            quality=quality,
            sensor_fault=sensor_fault,
            diag=diag,
            inputs=self.recorder.inputs[: tt.size],
            sigma=self.recorder.sigmas(n),
        )


__all__ = [
    "ALIGN_CYCLES",
    "DIAG_NAMES",
    "ESTIMATES",
    "NS_PER_MS",
    "SCORED_TRUTH",
    "EmbeddedRun",
    "EstimateRecorder",
    "RunResult",
]

"""The test bench of ``vecu hil-check``: the plant drives an ECU under test on a bus, in real time.

One session, period k (10 ms, the DBC cycle of the inputs), simulated time t_k = k * 10 ms:
    wait for the k-th deadline (absolute, ``time.monotonic_ns``), receiving meanwhile: every
        frame with an output ID of vecu_outputs.dbc is kept with its arrival time [ns]
    sim.advance_to(t_k); truth[k] = sim.truth      the plant and its ground truth
    broadcaster.send_due(t_k)                        sensor frames (DBC + E2E) through the gate
The gate (``Gate``) sits between the broadcaster and the bus and applies the timeline:
    gap      wheel-speed frames are not sent (their E2E counters still advance, as on a
             wire that loses them) for ``gap_s`` from ``gap_at_s``: the timeout test
    probes   after the gap, every ``PROBE_SPACING`` periods the IMU frame is encoded with
             IMU_QUALITY = 2 (fault: the rig's sensor suite reports it, the plant's encoder
             writes it and its E2E header), held back and sent ``offset`` ms into the
             period; offsets sweep 0.5 .. 9.5 ms so that over the sweep one probe lands
             just before the ECU's cycle starts (its response then is the processing time).
             The next period's IMU frame carries the fault too: an ECU cycle that is late
             and drains the probe together with the following frame still sees a fault.
Every stimulus goes through the plant's encoder (``plant.contract``); the ECU's answers are
read by the contract alone (``tools.hil.contract``): the bench shares no code with our ECU.
The recording keeps the send time of the last input frame of each period (``last_input_ns``),
the probe send times, and the last / first wheel-speed frame around the gap.
Arrival times: the bus's own receive stamps where it has them (``Recording.arrival_ns``),
else the monotonic time at which ``bus.recv`` returned in this one thread.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import can
import numpy as np

from vecu import dbc
from vecu.plant.broadcaster import Broadcaster
from vecu.plant.contract.encoder import Encoder
from vecu.plant.sensors import SensorSuite
from vecu.plant.sensors import slots as S
from vecu.tools.cli.plantopts import load_scenario, make_simulation, sensor_config
from vecu.tools.hil.contract import OutputContract
from vecu.tools.rig import rtsetup

log = logging.getLogger(__name__)

PERIOD_NS = 10_000_000  # [ns] input period (DBC cycle time of every input message)
WS_MESSAGES = ("WHEEL_SPEED_FRONT", "WHEEL_SPEED_REAR")
IMU_MESSAGE = "IMU_ACCEL_YAW"
STATUS_MESSAGE = "ECU_STATUS"
N_PROBES = 10
PROBE_SPACING = 5  # [periods] between probes (the IMU bit returns the next cycle)
PROBE_LEAD = 30  # [periods] after the gap before the first probe (recovery is checked there)


@dataclass
class Timeline:
    """When the session does what, in periods of 10 ms."""

    periods: int
    gap_start: int  # first period without wheel-speed frames
    gap_end: int  # first period with them again
    probe_periods: list[int]
    probe_offsets_ns: list[int]

    @classmethod
    def build(cls, duration_s: float, gap_at_s: float, gap_s: float) -> Timeline:
        n = round(duration_s * 1e9 / PERIOD_NS)
        g0 = round(gap_at_s * 1e9 / PERIOD_NS)
        g1 = g0 + max(round(gap_s * 1e9 / PERIOD_NS), 1)
        first = g1 + PROBE_LEAD
        probes = [first + j * PROBE_SPACING for j in range(N_PROBES)]
        probes = [p for p in probes if p < n - 2]
        offsets = [(j * 1_000_000 + 500_000) % PERIOD_NS for j in range(len(probes))]
        return cls(n, g0, g1, probes, offsets)

    def as_dict(self) -> dict:
        return {
            "periods": self.periods,
            "period_ms": PERIOD_NS / 1e6,
            "gap_s": [self.gap_start * PERIOD_NS / 1e9, self.gap_end * PERIOD_NS / 1e9],
            "probe_s": [p * PERIOD_NS / 1e9 for p in self.probe_periods],
            "probe_offsets_ms": [o / 1e6 for o in self.probe_offsets_ns],
        }


@dataclass
class Recording:
    """What the bench sent and received (times: ``time.monotonic_ns``)."""

    timeline: Timeline
    start_ns: int  # deadline of period 0
    end_ns: int = 0
    rx_t: list[int] = field(default_factory=list)  # monotonic when recv returned
    rx_bus_ts: list[float] = field(default_factory=list)  # the bus's own time stamp [s]
    rx_id: list[int] = field(default_factory=list)
    rx_data: list[bytes] = field(default_factory=list)
    last_input_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    truth: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    probe_ns: list[int] = field(default_factory=list)
    ws_last_before_gap_ns: int = -1
    ws_first_after_gap_ns: int = -1
    late_periods: int = 0  # periods that started more than 1 ms after their deadline
    skipped_periods: int = 0  # periods not played because the bench was a period behind
    send_errors: int = 0
    ecu_seen: bool = False
    bus_timestamps: bool = False  # arrival times from the bus's stamps (see arrival_ns)
    _arrival: np.ndarray | None = field(default=None, repr=False)

    def arrival_ns(self) -> np.ndarray:
        """Arrival time of every received frame on the monotonic clock [ns].

        Where the bus stamps frames itself (SocketCAN and udp_multicast: the kernel's
        receive time; hardware adapters: their own clock) that stamp is used, moved onto
        the monotonic clock by the smallest observed (monotonic - bus stamp) offset: it is
        free of the bench's own scheduling delay between arrival and ``recv`` returning.
        Otherwise (virtual bus, no or inconsistent stamps) the time ``recv`` returned.
        """
        if self._arrival is not None:
            return self._arrival
        mono = np.asarray(self.rx_t, dtype=np.int64)
        bus = np.asarray(self.rx_bus_ts, dtype=np.float64) * 1e9
        self._arrival = mono
        if mono.size > 10 and np.all(np.isfinite(bus)) and np.ptp(bus) > 0:
            offset = np.min(mono - bus)
            fixed = bus + offset
            delay = mono - fixed
            # consistent stamps: most frames seen within 5 ms of their stamp
            if np.median(delay) < 5e6 and np.all(np.diff(fixed) > -1e6):
                self._arrival = np.minimum(fixed, mono).astype(np.int64)
                self.bus_timestamps = True
        return self._arrival

    def frames(self, frame_id: int) -> tuple[np.ndarray, list[bytes]]:
        """Arrival times [ns] and payloads of one output message within the session."""
        t = self.arrival_ns()
        ids = np.asarray(self.rx_id, dtype=np.int64)
        keep = (ids == frame_id) & (t >= self.start_ns) & (t <= self.end_ns)
        idx = np.flatnonzero(keep)
        return t[idx], [self.rx_data[i] for i in idx]


class ImuFault:
    """The rig's sensor suite: the real one, with IMU_QUALITY set to fault while ``on``."""

    def __init__(self, suite: SensorSuite) -> None:
        self.suite = suite
        self.on = False

    def sample(self, t_ns: int) -> np.ndarray:
        meas = self.suite.sample(t_ns)
        if self.on:
            meas[S.IMU_QUALITY] = S.Q_FAULT
        return meas


class Gate:
    """Between the broadcaster and the bus: drops wheel speeds in the gap, holds probes."""

    def __init__(self, bus: can.BusABC, inputs: Encoder, clock=time.monotonic_ns) -> None:
        self.bus = bus
        self.clock = clock
        self.ws_ids = {int(inputs.frame_id[inputs.message_index(m)]) for m in WS_MESSAGES}
        self.imu_id = int(inputs.frame_id[inputs.message_index(IMU_MESSAGE)])
        self.dropping = False
        self.hold_imu = False  # keep the IMU frame back as a probe (sent by the rig)
        self.probe = can.Message(arbitration_id=self.imu_id, is_extended_id=False, dlc=8)
        self.probe_ready = False
        self.last_send_ns = 0
        self.last_ws_ns = -1
        self.first_ws_ns = -1  # first wheel-speed frame after ``dropping`` was cleared
        self._watch_first = False

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        fid = msg.arbitration_id
        if fid in self.ws_ids and self.dropping:
            return
        if fid == self.imu_id and self.hold_imu:
            self.probe.data = bytearray(msg.data)  # the encoder reuses its buffer
            self.probe_ready = True
            return
        self.bus.send(msg, timeout)
        now = self.clock()
        self.last_send_ns = now
        if fid in self.ws_ids:
            self.last_ws_ns = now
            if self._watch_first and self.first_ws_ns < 0:
                self.first_ws_ns = now

    def resume_wheel_speeds(self) -> None:
        self.dropping = False
        self._watch_first = True

    def send_probe(self) -> int:
        self.bus.send(self.probe)
        self.probe_ready = False
        return self.clock()


class _NullBus:
    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        return None


class HilRig:
    """The plant as the test bench against an ECU under test on ``bus``."""

    def __init__(
        self,
        bus: can.BusABC,
        scenario: str = "paper_braking_in_turn",
        model: str = "twotrack",
        seed: int = 0,
        sensors: str = "realistic",
        duration_s: float | None = None,
        gap_at_s: float | None = None,
        gap_s: float = 0.5,
    ) -> None:
        self.bus = bus
        self.scenario = load_scenario(scenario)
        self.sim = make_simulation(self.scenario, model, seed)
        self.suite = SensorSuite(sensor_config(sensors), seed=seed)
        self.suite.attach(self.sim)
        self.imu_fault = ImuFault(self.suite)
        self.outputs = OutputContract.from_dbc(dbc.path(dbc.OUTPUTS))
        self.inputs = Encoder.from_dbc(dbc.path(dbc.INPUTS))
        self.gate = Gate(bus, self.inputs)
        self.broadcaster = Broadcaster(self.gate, self.imu_fault, self.inputs, None)
        full = self.sim.duration_ns * 1e-9
        self.duration_s = full if duration_s is None else min(duration_s, full)
        if gap_at_s is None:  # late enough to score the scenario's main event before it
            gap_at_s = max(1.5, self.duration_s - 3.0)
        self.timeline = Timeline.build(self.duration_s, gap_at_s, gap_s)
        self.output_ids = frozenset(int(f) for f in self.outputs.frame_id)
        self.status_id = int(self.outputs.frame_id[self.outputs.message_index(STATUS_MESSAGE)])
        self.rec = Recording(self.timeline, start_ns=0)
        self._warm_up(scenario, model, seed, sensors)

    def _warm_up(self, scenario, model: str, seed: int, sensors: str) -> None:
        """Run a throw-away copy of the plant for a few periods on a bus that sends nothing.

        The first plant steps, sensor samples and encodes compile or load numba's cache
        (up to seconds); that must not happen inside the real-time session.
        """
        sim = make_simulation(load_scenario(scenario), model, seed)
        suite = SensorSuite(sensor_config(sensors), seed=seed)
        suite.attach(sim)
        bc = Broadcaster(_NullBus(), suite, Encoder.from_dbc(dbc.path(dbc.INPUTS)), None)
        for k in range(3):
            sim.advance_to(k * PERIOD_NS)
            bc.send_due(k * PERIOD_NS, sim.truth)

    # --- receiving --------------------------------------------------------------------
    def _pump(self, until_ns: int) -> None:
        """Receive and keep output frames until ``until_ns`` (monotonic)."""
        rec, bus, ids, clock = self.rec, self.bus, self.output_ids, time.monotonic_ns
        while True:
            now = clock()
            if now >= until_ns:
                return
            try:
                msg = bus.recv((until_ns - now) * 1e-9)
            except can.CanError as exc:  # a bus error on the bench side: note it, go on
                log.warning("receive failed: %s", exc)
                continue
            if msg is None:
                continue
            t = clock()
            if msg.arbitration_id in ids and not msg.is_error_frame:
                rec.rx_t.append(t)
                rec.rx_bus_ts.append(msg.timestamp)
                rec.rx_id.append(msg.arbitration_id)
                rec.rx_data.append(bytes(msg.data))
                if msg.arbitration_id == self.status_id:
                    rec.ecu_seen = True

    def wait_for_ecu(self, timeout_s: float) -> bool:
        """Listen until the ECU's status frame is seen (True) or ``timeout_s`` passes."""
        end = time.monotonic_ns() + round(timeout_s * 1e9)
        while not self.rec.ecu_seen and time.monotonic_ns() < end:
            self._pump(min(end, time.monotonic_ns() + 50_000_000))
        return self.rec.ecu_seen

    # --- the session ------------------------------------------------------------------
    def run(self, should_stop=lambda: False) -> Recording:
        """Play the session in real time (with the process set-up of ``tools.rig.rtsetup``)."""
        with rtsetup.realtime():
            return self._play(should_stop)

    def _play(self, should_stop) -> Recording:
        tl, rec, gate, sim = self.timeline, self.rec, self.gate, self.sim
        n = tl.periods
        rec.last_input_ns = np.full(n, -1, dtype=np.int64)
        rec.truth = np.full((n, sim.truth.size), np.nan)
        probes = dict(zip(tl.probe_periods, tl.probe_offsets_ns, strict=True))
        start = time.monotonic_ns() + 20_000_000
        rec.start_ns = start
        k = 0
        while k < n and not should_stop():
            due = start + k * PERIOD_NS
            self._pump(due)
            late = time.monotonic_ns() - due
            if late > 1_000_000:
                rec.late_periods += 1
            if late >= PERIOD_NS:  # more than a period behind: skip, never send a burst
                rec.skipped_periods += late // PERIOD_NS
                k += late // PERIOD_NS
                if k >= n:
                    break
                due = start + k * PERIOD_NS
            in_gap = tl.gap_start <= k < tl.gap_end
            if in_gap and not gate.dropping:
                gate.dropping = True
                rec.ws_last_before_gap_ns = gate.last_ws_ns
            elif not in_gap and gate.dropping:
                gate.resume_wheel_speeds()
            gate.hold_imu = k in probes
            self.imu_fault.on = k in probes or k - 1 in probes  # two in a row: see the docstring
            t_sim = k * PERIOD_NS
            sim.advance_to(t_sim)
            rec.truth[k] = sim.truth
            self.broadcaster.send_due(t_sim, sim.truth)
            rec.last_input_ns[k] = gate.last_send_ns
            if gate.hold_imu and gate.probe_ready:
                self._pump(due + probes[k])
                rec.probe_ns.append(gate.send_probe())
            gate.hold_imu = False
            k += 1
        self._pump(time.monotonic_ns() + 3 * PERIOD_NS)  # the answers to the last period
        rec.end_ns = time.monotonic_ns()
        # skipped periods sent nothing: carry the previous send time (keeps the array sorted)
        np.maximum.accumulate(rec.last_input_ns, out=rec.last_input_ns)
        rec.ws_first_after_gap_ns = gate.first_ws_ns
        rec.send_errors = self.broadcaster.send_errors
        return rec

"""The live ECU's cycle deadline after the senders' bursts (``ecu.runtime.clock.BurstPhase``).

Guards: frames that other senders put on the bus 1-9 ms after the wheel speeds (their own
phase, with jitter) meet the wheel speeds of their instant in one ECU cycle, in lockstep
(``tools.rig.embedded``: the same decoded inputs and nearly the same estimates as the run with
every frame at once, where a cycle at the wheel frames took them a cycle late and the yaw
angle went off) and in real time (``loop.run_realtime`` on a simulated clock: the rate
keeper's grid moves after the burst, a stream whose frames wrap past the 10 ms included);
with every frame at one instant the deadline stays at that instant (the default run is the
same, bit for bit).
"""

from __future__ import annotations

import dataclasses

import can
import numpy as np
import pytest

from vecu.ecu.com import e2e
from vecu.ecu.observer.slots import MODE_EKF
from vecu.ecu.runtime import slots as s
from vecu.ecu.runtime.clock import BurstPhase, burst_deadline, circular_phase
from vecu.ecu.runtime.ecu import ObserverEcu
from vecu.ecu.runtime.iomap import I_MSG
from vecu.ecu.runtime.loop import run_realtime
from vecu.plant.broadcast_schedule import Schedule, SendTiming
from vecu.plant.sensors.config import SensorConfig
from vecu.tools.rig.embedded import EmbeddedRun
from vecu.tools.rig.inputframes import InputFrames

MS = 1_000_000  # [ns]
P = 10 * MS
WSF, WSR, IMU, SAS = s.IN_WSF, s.IN_WSR, s.IN_IMU, s.IN_SAS


def test_the_deadline_goes_after_the_last_frame_that_follows_the_wheel_speeds():
    at_once = {WSF: (0, 0), WSR: (0, 0), IMU: (0, 0), SAS: (0, 0)}
    assert burst_deadline(at_once, (WSF, WSR), P) == 0  # the default: the wheels' instant
    assert burst_deadline(at_once, (WSF, WSR), P, guard_ns=MS // 4) == MS // 4
    late = {WSF: (0, 0), WSR: (0, 0), IMU: (2 * MS, MS // 2), SAS: (7 * MS, MS // 2)}
    # the largest gap (2 .. 7 ms) would split the burst: the steering is of the wheels' instant
    assert burst_deadline(late, (WSF, WSR), P) == 7.5 * MS
    # the wheels at 3 ms, the steering 7 ms after them (at 0 modulo 10): deadline after it
    wrap = {WSF: (3 * MS, 0), WSR: (3 * MS, 0), IMU: (5 * MS, 0), SAS: (0, MS // 2)}
    assert burst_deadline(wrap, (WSF, WSR), P, guard_ns=MS // 4) == 0.75 * MS
    assert burst_deadline(wrap, (WSF, WSR), P, guard_ns=2 * MS) == 1.75 * MS  # the gap's middle
    # the rear wheels a little before the front: the rear opens the burst
    rear_first = {WSF: (9.9 * MS, 0), WSR: (9.8 * MS, 0), IMU: (1 * MS, 0)}
    assert burst_deadline(rear_first, (WSF, WSR), P) == 1 * MS
    # the IMU within its jitter before the wheels: of the same instant
    mixed = {WSF: (0, MS // 10), IMU: (9.8 * MS, MS // 2)}
    assert burst_deadline(mixed, (WSF, WSR), P) == 0.3 * MS
    # a burst that fills the cycle is not placed, nor one without wheel speeds
    assert burst_deadline({WSF: (0, 0), IMU: (5 * MS, 5.5 * MS)}, (WSF, WSR), P) is None
    assert burst_deadline({IMU: (0, 0)}, (WSF, WSR), P) is None


def test_the_jitter_bound_covers_the_draws_seen_and_three_sigma():
    rng = np.random.default_rng(0)
    t = (7 * MS + rng.uniform(-0.5, 0.5, 16) * MS).astype(np.int64)
    phase, steady, bound = circular_phase(t, P)
    assert abs(phase - 7 * MS) < 0.2 * MS and steady > 0.95
    assert 0.5 * MS < bound < 1.2 * MS
    assert circular_phase(np.full(16, 3 * MS, np.int64), P) == (3 * MS, 1.0, 0)


def _learn(arrivals_ms: dict[int, float], jitter_ms: float = 0.0) -> BurstPhase:
    ids = {WSF: 0x0A0, WSR: 0x0A1, IMU: 0x0B0, SAS: 0x0C0}
    id2stream = np.full(2048, -1, dtype=np.int64)
    for m, fid in ids.items():
        id2stream[fid] = m
    bp = BurstPhase(id2stream, 4, (WSF, WSR))
    rng = np.random.default_rng(1)
    for k in range(100):
        st_ids = np.array([ids[m] for m in arrivals_ms] + [0x600], dtype=np.int64)
        st_t = np.array([k * P + round((a + rng.uniform(-jitter_ms, jitter_ms)) * MS)
                         for a in arrivals_ms.values()] + [k * P], dtype=np.int64)  # fmt: skip
        if bp.note(st_ids, st_t, st_ids.size):
            break
    return bp


def test_the_ecu_learns_the_phases_from_its_receive_stamps():
    once = _learn({WSF: 0, WSR: 0, IMU: 0, SAS: 0})
    assert not once.learning and once.deadline_ns == 0
    late = _learn({WSF: 0, WSR: 0, IMU: 2.0, SAS: 7.0}, jitter_ms=0.5)
    assert not late.learning and 7.5 * MS < late.deadline_ns < 10 * MS
    assert abs(late.phases[SAS][0] - 7 * MS) < 0.3 * MS
    half = _learn({WSF: 4.0, WSR: 4.0})  # no IMU or steering frames: placed on the wheels
    assert not half.learning and half.deadline_ns == 4 * MS and half.cycles == 50
    # wheel frames at any instant (a sender starting up): nothing placed, learning goes on
    noisy = _learn({WSF: 5.0, WSR: 5.0, IMU: 5.0, SAS: 5.0}, jitter_ms=5.0)
    assert noisy.learning and noisy.deadline_ns is None and noisy.attempts >= 1


# --- real time, on a simulated clock -----------------------------------------------------
class _Clock:
    """Simulated monotonic time: 1 us per reading, a sleep moves it on."""

    def __init__(self) -> None:
        self.t = 0

    def __call__(self) -> int:
        self.t += 1000
        return self.t

    def sleep(self, s: float) -> None:
        self.t += round(s * 1e9)


class _Senders(can.BusABC):
    """Each instant k: the wheel speeds at WS0 + k P, the IMU 2 ms and the steering 7 ms after
    (past the 10 ms: at 1.5 ms of the next; the ECU's first deadlines are at 0)."""

    WS0 = 4.5 * MS

    def __init__(self, clock: _Clock) -> None:
        self.clock, self.frames, self.k, self.queue = clock, InputFrames(), 0, []
        super().__init__(channel="senders")

    def _recv_internal(self, timeout):
        now = self.clock.t
        while self.WS0 + self.k * P <= now:  # every frame of instant k, each at its instant
            ws_f, ws_r, imu, sas = self.frames.cycle()
            t0 = self.WS0 + self.k * P
            self.queue += [(t0, ws_f), (t0, ws_r), (t0 + 2 * MS, imu), (t0 + 7 * MS, sas)]
            self.k += 1
        if self.queue and min(self.queue, key=lambda q: q[0])[0] <= now:
            self.queue.sort(key=lambda q: q[0])
            return self.queue.pop(0)[1], False
        return None, False

    def send(self, msg, timeout=None) -> None:
        pass


def _realtime(align: bool) -> tuple[ObserverEcu, list[list[int]], int]:
    clock = _Clock()
    bus = _Senders(clock)
    ecu = ObserverEcu(bus, publish_timing=False, rx_align=align)
    counters: list[list[int]] = []
    rows = [int(ecu.io[I_MSG + m]) for m in range(4)]

    def on_cycle(e: ObserverEcu) -> None:  # the E2E counter each input last delivered
        counters.append([int(e.inputs.rx[mi, e2e.RX_LAST_COUNTER]) for mi in rows])

    keeper = run_realtime(ecu, lambda: False, max_cycles=60, clock=clock, on_cycle=on_cycle,
                          sleep=clock.sleep)  # fmt: skip
    bus.shutdown()
    return ecu, counters, int((keeper.deadline_ns - _Senders.WS0) % P)


def test_the_real_time_loop_moves_its_deadline_after_the_burst():
    ecu, counters, after_ws = _realtime(True)
    assert ecu.cycle_phase_ns is not None and not ecu.rx_phase.learning
    assert 7 * MS < after_ws < 9 * MS  # after the steering (+7 ms), before the next wheels
    tail = counters[-20:]
    assert all(len(set(c)) == 1 for c in tail), tail  # every cycle: the frames of one instant
    _, late, _ = _realtime(False)
    assert all(c[2] != c[0] or c[3] != c[0] for c in late[-20:])  # without: not all of one


# --- lockstep, the multi-body plant ----------------------------------------------------------
SHIFTED = Schedule(imu=SendTiming(2.0, 0.5), sas=SendTiming(7.0, 0.5, "gaussian"))


@pytest.fixture(scope="module")
def runs():
    out = {}
    shifted = dataclasses.replace(SensorConfig.realistic(), schedule=SHIFTED)
    cases = {"at once": (SensorConfig.realistic(), True), "aligned": (shifted, True),
             "late": (shifted, False)}  # fmt: skip
    for name, (sensors, align) in cases.items():
        run = EmbeddedRun("sine_with_dwell", "mb", sensors=sensors, mode=MODE_EKF, vehicle=2,
                          bus="lockstep", align=align)  # fmt: skip
        out[name] = (run.run(), run.ecu.cycle_phase_ns)
    return out


def test_imu_and_steering_a_few_ms_late_meet_the_wheel_speeds_of_their_instant(runs):
    (ref, d0), (al, d1), (late, d2) = runs["at once"], runs["aligned"], runs["late"]
    assert d0 == 0 and 7.5 * MS < d1 < 10 * MS and d2 is None
    # from the 4th cycle on (learnt over the first 3 frames) the ECU decodes the same inputs
    assert np.array_equal(al.inputs[4:], ref.inputs[4:], equal_nan=True)
    assert not np.array_equal(late.inputs[4:], ref.inputs[4:], equal_nan=True)
    m0, m1, m2 = ref.metrics, al.metrics, late.metrics
    for key in ("yaw_max_abs_err_deg", "vy_max_abs_err", "fy_rel_rms_err", "torque_rms_err"):
        assert m1[key] <= 1.15 * m0[key] + 1e-3, key
    # a cycle at the wheel frames took the IMU and the steering 10 ms late
    assert m2["yaw_max_abs_err_deg"] > 3.0 * m0["yaw_max_abs_err_deg"]
    assert m2["fy_rel_rms_err"] > 1.2 * m0["fy_rel_rms_err"]

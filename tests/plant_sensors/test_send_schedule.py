"""The plant's senders at their own phase and jitter (``plant.broadcast_schedule``).

Guards: a sensor file's ``[schedule.*]`` keys (checked, one sentence per mistake); a frame
with a phase carries the bytes of its slot (the values of the run without a schedule, bit for
bit) and leaves ``phase + jitter`` after it, the jitter within its bound, seeded from the
run's seed; without a schedule nothing is held (the same frames at the same instants); a
held frame leaves as a copy of its own, so a by-reference bus whose receiver drains after
the next slot's encoding still delivers the bytes sent.
"""

from __future__ import annotations

import dataclasses
from collections import defaultdict

import can
import numpy as np
import pytest

from vecu import dbc
from vecu.common.errors import ConfigError
from vecu.plant.broadcast_schedule import BLOCK, Schedule, SendTiming
from vecu.plant.broadcaster import Broadcaster
from vecu.plant.sensors.config import SensorConfig, load_toml
from vecu.plant.sensors.suite import SensorSuite
from vecu.plant.simulator import Simulation
from vecu.tools.buses.lockstep import lockstep_pair

MS = 1_000_000  # [ns]
WS_F, WS_R, IMU, SAS = 0x0A0, 0x0A1, 0x0B0, 0x0C0


class _Tap(can.BusABC):
    """Keeps (send time [ns], ID, bytes) of every frame sent."""

    def __init__(self) -> None:
        self.frames: list[tuple[int, int, bytes]] = []
        super().__init__(channel="tap")

    def send(self, msg, timeout=None) -> None:
        self.frames.append((round(msg.timestamp * 1e9), msg.arbitration_id, bytes(msg.data)))

    def _recv_internal(self, timeout):
        return None, False


def _run(schedule: Schedule, seed: int = 1, end_ns: int = 300 * MS, truth: bool = True):
    sim = Simulation("sine_with_dwell", "twotrack", seed=seed)
    cfg = dataclasses.replace(SensorConfig.realistic(), schedule=schedule)
    suite = SensorSuite(cfg, seed=seed)
    suite.attach(sim)
    tap = _Tap()
    bc = Broadcaster(tap, suite, dbc.path(dbc.INPUTS), dbc.path(dbc.TRUTH) if truth else None)
    while (t := bc.next_due_ns()) < end_ns:
        sim.advance_to(t)
        bc.send_due(t, sim.truth)
    tap.shutdown()
    by_id = defaultdict(list)
    for t, fid, data in tap.frames:
        by_id[fid].append((t, data))
    return by_id, bc


def _file(tmp_path, text: str):
    p = tmp_path / "sensors.toml"
    p.write_text(text)
    return p


def test_the_sensor_file_sets_each_senders_phase_and_jitter(tmp_path):
    cfg = load_toml(_file(tmp_path, '[schedule.imu]\nphase_ms = 2\njitter_ms = 0.5\n'
                          '[schedule.sas]\nphase_ms = 7.0\njitter = "gaussian"\n'))  # fmt: skip
    assert cfg.schedule.imu == SendTiming(2.0, 0.5, "uniform")
    assert cfg.schedule.sas == SendTiming(7.0, 0.0, "gaussian")
    assert cfg.schedule.abs == SendTiming() and cfg.imu == SensorConfig().imu
    assert load_toml(_file(tmp_path, 'base = "ideal"\n')).schedule.is_default
    bad = {
        "[schedule.gps]\nphase_ms = 1\n": "unknown sender 'gps'",
        "[schedule.imu]\ndelay = 1\n": "unknown key 'delay'",
        "[schedule.imu]\nphase_ms = -1\n": "phase_ms must be a number of ms",
        "[schedule.imu]\nphase_ms = 1\njitter_ms = 2\n": "must not exceed phase_ms",
        '[schedule.imu]\nphase_ms = 1\njitter = "pink"\n': "jitter must be one of",
        "schedule = 3\n": "schedule must be a table",
    }
    for text, words in bad.items():
        with pytest.raises(ConfigError, match=words):
            load_toml(_file(tmp_path, text))
    with pytest.raises(ConfigError, match="must stay below its cycle of 10 ms"):
        _run(Schedule(sas=SendTiming(9.8, 0.5)), end_ns=0)


def test_a_senders_frames_leave_at_their_phase_with_the_bytes_of_their_slot():
    plain, bc0 = _run(Schedule())
    assert not bc0.holds
    for fid, frames in plain.items():  # the old schedule: every frame at its 10 ms slot
        assert [t for t, _ in frames] == [k * 10 * MS for k in range(len(frames))], hex(fid)
    sched = Schedule(imu=SendTiming(2.0, 0.5), sas=SendTiming(7.0, 0.5, "gaussian"))
    held, bc = _run(sched)
    assert sorted(held) == sorted(plain) and bc.holds
    for fid, frames in held.items():
        assert [d for _, d in frames] == [d for _, d in plain[fid]], hex(fid)  # same bytes
        late = np.array([t for t, _ in frames]) - np.array([t for t, _ in plain[fid]])
        want = {IMU: 2.0, SAS: 7.0}.get(fid, 0.0) * MS
        assert np.all(np.abs(late - want) <= 0.5 * MS), hex(fid)
        if fid in (IMU, SAS):  # really jittered, about the phase
            assert late.std() > 0.05 * MS and abs(late.mean() - want) < 0.15 * MS
    assert int(bc.sent.sum()) == sum(len(f) for f in held.values())
    again, _ = _run(sched)  # seeded from the run's seed: the same instants
    assert again == held
    other, _ = _run(sched, seed=2)
    assert [t for t, _ in other[IMU]] != [t for t, _ in held[IMU]]


def test_the_jitter_draws_are_refilled_in_place_within_their_bound():
    _, bc = _run(Schedule(imu=SendTiming(3.0, 1.0, "gaussian")), end_ns=0, truth=False)
    pool = bc.hold.pool
    e = bc.names.index("IMU_ACCEL_YAW")
    first = pool.draws[e].copy()
    assert np.abs(first).max() <= 1.0 * MS and first.std() > 0.2 * MS  # sigma = bound / 3
    pool.pos[e] = BLOCK
    buf = pool.draws
    pool.refill()
    assert pool.draws is buf and pool.pos[e] == 0 and not np.array_equal(buf[e], first)
    assert np.abs(buf[e]).max() <= 1.0 * MS


def test_a_held_frame_on_a_by_reference_bus_keeps_the_bytes_it_was_sent_with():
    """The receiver drains only at the next slot, after the plant encoded the next frame
    into the encoder's own message: what it reads is still what was sent."""
    sim = Simulation("sine_with_dwell", "twotrack", seed=0)
    cfg = dataclasses.replace(SensorConfig.realistic(), schedule=Schedule(imu=SendTiming(2.0)))
    suite = SensorSuite(cfg, seed=0)
    suite.attach(sim)
    tx, rx = lockstep_pair("schedule-test")
    bc = Broadcaster(tx, suite, dbc.path(dbc.INPUTS), None)
    sent: list[bytes] = []
    bc.listeners.append(lambda m: sent.append(bytes(m.data)) if m.arbitration_id == IMU else None)
    got: list[bytes] = []
    try:
        for k in range(20):
            t_k = k * 10 * MS
            while (t := bc.next_due_ns()) <= t_k:
                sim.advance_to(t)
                bc.send_due(t, sim.truth)
            while (m := rx.recv(0.0)) is not None:  # a receiver late by one slot
                if m.arbitration_id == IMU:
                    got.append(bytes(m.data))
    finally:
        tx.shutdown()
        rx.shutdown()
    assert len(got) == 19 and got == sent[:19]

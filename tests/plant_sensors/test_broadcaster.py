"""Broadcaster on python-can's virtual bus, with cantools as the decoding oracle."""

from __future__ import annotations

import math
from collections import defaultdict

import can
import cantools
import numpy as np
import pytest

from vecu import dbc
from vecu.common.errors import ConfigError
from vecu.plant import truth as T
from vecu.plant.broadcaster import INPUT_SIGNALS, TRUTH_SIGNALS, Broadcaster, wrap_yaw
from vecu.plant.contract.encoder import Encoder
from vecu.plant.sensors import SensorConfig, SensorSuite
from vecu.plant.sensors import slots as S

STEP_NS = 1_000_000
INPUT_IDS = {0xA0, 0xA1, 0xB0, 0xC0}
TRUTH_IDS = set(range(0x600, 0x609))


def crc8_profile11(data_id: int, data: bytes) -> int:
    """Reference CRC (poly 0x1D, init 0, no final XOR) over DataID lo, hi and data[1:]."""
    crc = 0
    for byte in bytes([data_id & 0xFF, data_id >> 8]) + bytes(data[1:]):
        crc ^= byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc


def test_reference_crc_matches_the_spec_vectors():
    assert crc8_profile11(0x123, bytes(8)) == 0xCC
    assert crc8_profile11(0x123, bytes([0, 1, 0, 0, 0, 0, 0, 0])) == 0x91


def _codecs():
    return Encoder.from_dbc(dbc.path(dbc.INPUTS)), Encoder.from_dbc(dbc.path(dbc.TRUTH))


def _oracle():
    db = cantools.database.Database()
    for name in (dbc.INPUTS, dbc.TRUTH):
        db.add_dbc_file(str(dbc.path(name)))
    return db


def _invalid_raw(sig) -> int | None:
    attrs = sig.dbc.attributes if sig.dbc else {}
    return attrs["InvalidRaw"].value if "InvalidRaw" in attrs else None


def _fill(t: float, tr: np.ndarray) -> None:
    """A slowly widening left turn while braking: every truth slot moves."""
    tr[T.VX] = 25.0 - 2.0 * t
    tr[T.VY] = 0.3 * math.sin(t)
    tr[T.YAW_RATE] = 0.2 + 0.1 * t
    tr[T.YAW] = 5.0 * t - 4.0  # crosses several turns, both signs
    tr[T.SIDESLIP] = math.atan2(tr[T.VY], tr[T.VX])
    tr[T.AX], tr[T.AY] = -2.0, 5.0 + t
    tr[T.ROLL], tr[T.PITCH] = 0.02, 0.01
    tr[T.SWA] = 0.4 + 0.3 * t
    tr[T.OMEGA : T.OMEGA + 4] = tr[T.VX] / 0.3 + np.array([0.5, -0.5, 0.2, -0.2])
    tr[T.FX : T.FX + 4] = (-1500.0, -1400.0, -900.0, -800.0)
    tr[T.FY : T.FY + 4] = 1000.0 * t + np.array([10.0, 20.0, 30.0, 40.0])
    tr[T.FZ : T.FZ + 4] = (4500.0, 3500.0, 4000.0, 3000.0)
    tr[T.TORQUE : T.TORQUE + 4] = (-450.0, -420.0, -270.0, -241.0)


def _run(bcast: Broadcaster, suite: SensorSuite, t_end_ns: int, fill=_fill):
    """Plant at 1 ms steps, send_due at every step; returns {t_ns: truth copy}."""
    tr = T.new_truth()
    truths = {}
    for k in range(t_end_ns // STEP_NS):
        t = k * STEP_NS
        fill(t * 1e-9, tr)
        suite.on_plant_step(tr, t)
        truths[t] = tr.copy()
        bcast.send_due(t, tr)
    return truths


def _record_samples(suite: SensorSuite) -> dict[int, np.ndarray]:
    rec: dict[int, np.ndarray] = {}
    orig = suite.sample

    def sample(t_ns: int) -> np.ndarray:
        m = orig(t_ns)
        rec[t_ns] = m.copy()
        return m

    suite.sample = sample  # type: ignore[method-assign]
    return rec


def test_schedule_e2e_and_values_against_cantools(virtual_pair, drain_bus):
    tx, rx, _ = virtual_pair
    inputs, truth = _codecs()
    suite = SensorSuite(SensorConfig.realistic(), seed=3)
    sampled = _record_samples(suite)
    bcast = Broadcaster(tx, suite, inputs, truth)
    truths = _run(bcast, suite, 2_000_000_000)
    frames = drain_bus(rx)
    by_id: dict[int, list[can.Message]] = defaultdict(list)
    for f in frames:
        by_id[f.arbitration_id].append(f)
    assert set(by_id) == INPUT_IDS | TRUTH_IDS
    db = _oracle()
    in_map = {(m, s): slot for m, s, slot in INPUT_SIGNALS}
    tr_map = {(m, s): slot for m, s, slot in TRUTH_SIGNALS}
    checked = 0
    for fid, msgs in by_id.items():
        # exactly the schedule: 200 frames over 2 s, every 10 ms of simulated time
        assert len(msgs) == 200
        t_ns = np.array([round(m.timestamp * 1e9) for m in msgs])
        np.testing.assert_array_equal(t_ns, np.arange(200) * 10_000_000)
        spec = db.get_message_by_frame_id(fid)
        data_id = spec.dbc.attributes["E2E_DataID"].value
        for j, m in enumerate(msgs):
            assert not m.is_extended_id and m.dlc == 8
            raw = spec.decode(m.data, scaling=False, decode_choices=False)
            phys = spec.decode(m.data, decode_choices=False)
            assert raw["COUNTER"] == j % 15  # 0..14, wraps to 0
            assert raw["CRC"] == crc8_profile11(data_id, m.data)
            t = int(t_ns[j])
            for sig in spec.signals:
                if sig.name in ("CRC", "COUNTER"):
                    continue
                if fid in INPUT_IDS:
                    want = sampled[t][in_map[(spec.name, sig.name)]]
                elif sig.name in ("YAW_ANGLE", "YAW_TURNS"):
                    want = wrap_yaw(truths[t][T.YAW])[sig.name == "YAW_TURNS"]
                else:
                    want = truths[t][tr_map[(spec.name, sig.name)]]
                if math.isnan(want):
                    assert raw[sig.name] == _invalid_raw(sig), (spec.name, sig.name, j)
                else:
                    assert abs(phys[sig.name] - want) <= sig.scale / 2 + 1e-9, (sig.name, j)
                checked += 1
    assert checked > 5000
    assert sorted(sampled) == list(range(0, 2_000_000_000, 10_000_000))  # one sample per frame
    assert bcast.send_errors == 0 and bcast.skipped == 0
    assert np.all(bcast.sent == 200)
    # the first frame of the ABS has no edges yet: not available, sent as the invalid raw
    first = db.get_message_by_frame_id(0xA0).decode(
        by_id[0xA0][0].data, scaling=False, decode_choices=False
    )
    assert first["WS_FL"] == 65535 and first["WS_FL_QUALITY"] == S.Q_NOT_AVAILABLE


@pytest.mark.parametrize(
    ("message", "signal", "slot", "lsb", "rate"),
    [
        ("STEERING_ANGLE", "SWA", T.SWA, 0.001, 0.000237),
        ("IMU_ACCEL_YAW", "AX", T.AX, 0.01, 0.00237),
        ("IMU_ACCEL_YAW", "YAW_RATE", T.YAW_RATE, 0.0002, 0.0000437),
        ("WHEEL_SPEED_FRONT", "WS_FL", T.OMEGA, 0.01, 0.00237),
    ],
)
def test_quantization_step_is_the_dbc_lsb(
    virtual_pair, drain_bus, message, signal, slot, lsb, rate
):
    """Ideal sensors and a slow ramp: the decoded value is the truth rounded to the LSB."""
    tx, rx, _ = virtual_pair
    inputs, _ = _codecs()
    suite = SensorSuite(SensorConfig.ideal())
    bcast = Broadcaster(tx, suite, inputs, None)

    def fill(t, tr):
        tr[slot] = 1.0 + rate * t * 100.0  # `rate` per 10 ms frame, << LSB

    truths = _run(bcast, suite, 1_000_000_000, fill)
    spec = _oracle().get_message_by_name(message)
    got = np.array(
        [
            spec.decode(f.data, decode_choices=False)[signal]
            for f in drain_bus(rx)
            if f.arbitration_id == spec.frame_id
        ]
    )
    want = np.array([truths[t][slot] for t in range(0, 1_000_000_000, 10_000_000)])
    assert got.size == 100
    np.testing.assert_allclose(got, np.round(want / lsb) * lsb, rtol=0, atol=1e-9)
    steps = np.diff(np.unique(got))
    np.testing.assert_allclose(steps, lsb, rtol=1e-6)


def test_send_errors_are_counted_not_raised(virtual_pair, drain_bus):
    tx, rx, _ = virtual_pair
    inputs, truth = _codecs()
    suite = SensorSuite(SensorConfig.ideal())
    bcast = Broadcaster(tx, suite, inputs, truth)
    real_send = tx.send
    calls = []

    def flaky_send(msg, timeout=None):
        calls.append(id(msg))
        if len(calls) % 3 == 0:
            raise can.CanOperationError("TX buffer full")
        real_send(msg, timeout)

    tx.send = flaky_send  # type: ignore[method-assign]
    _run(bcast, suite, 100_000_000)
    n_msg = len(INPUT_IDS | TRUTH_IDS)
    assert len(calls) == 10 * n_msg  # every message x 10 cycles, the schedule does not care
    assert bcast.send_errors == 10 * n_msg // 3
    assert int(bcast.sent.sum()) == 10 * n_msg - 10 * n_msg // 3 == len(drain_bus(rx))
    # the same preallocated Message object per message, cycle after cycle
    assert len(set(calls)) == n_msg


def test_late_call_skips_missed_slots_and_stays_on_the_grid(virtual_pair, drain_bus):
    tx, rx, _ = virtual_pair
    inputs, _ = _codecs()
    suite = SensorSuite(SensorConfig.ideal())
    bcast = Broadcaster(tx, suite, inputs, None)
    tr = T.new_truth()
    assert bcast.send_due(0, tr) == 4
    assert bcast.send_due(9_999_999, tr) == 0
    assert bcast.send_due(35_000_000, tr) == 4  # one frame each, no burst
    assert bcast.skipped == 4 * 2  # the 10 ms and 20 ms slots were missed
    assert bcast.next_due_ns() == 40_000_000
    assert len(drain_bus(rx)) == 8


def test_phase_offsets_and_truth_switch(virtual_pair, drain_bus):
    tx, rx, _ = virtual_pair
    inputs, _ = _codecs()
    suite = SensorSuite(SensorConfig.ideal())
    bcast = Broadcaster(tx, suite, inputs, None, phase_ns={"IMU_ACCEL_YAW": 5_000_000})
    assert bcast.tick_ns == 5_000_000
    tr = T.new_truth()
    t = 0
    while t < 100_000_000:
        bcast.send_due(t, tr)
        t = bcast.next_due_ns()
    frames = drain_bus(rx)
    assert {f.arbitration_id for f in frames} == INPUT_IDS  # truth off: inputs only
    imu = [round(f.timestamp * 1e9) for f in frames if f.arbitration_id == 0xB0]
    assert imu == [5_000_000 + 10_000_000 * k for k in range(10)]
    with pytest.raises(ConfigError, match="phase"):
        Broadcaster(tx, suite, inputs, None, phase_ns={"IMU_ACCEL_YAW": 10_000_000})
    with pytest.raises(ConfigError, match="unknown message"):
        Broadcaster(tx, suite, inputs, None, phase_ns={"NOPE": 0})


def test_wrap_yaw():
    for yaw in (0.0, 3.0, 3.2, -3.2, 7.0, -4.0, 100.0, -math.pi, math.pi):
        angle, turns = wrap_yaw(yaw)
        assert -math.pi <= angle < math.pi
        assert angle + 2 * math.pi * turns == pytest.approx(yaw, abs=1e-12)
    assert all(math.isnan(v) for v in wrap_yaw(math.nan))


def test_unmapped_signal_is_a_config_error(tmp_path, virtual_pair):
    text = dbc.path(dbc.INPUTS).read_text()
    extra = ' SG_ SPARE : 48|8@1+ (1,0) [0|255] "" VECU\n'
    text = text.replace("BO_ 161 WHEEL_SPEED_REAR", extra + "\nBO_ 161 WHEEL_SPEED_REAR", 1)
    p = tmp_path / "inputs_extra.dbc"
    p.write_text(text)
    with pytest.raises(ConfigError, match="SPARE"):
        Broadcaster(virtual_pair[0], SensorSuite(), p, None)

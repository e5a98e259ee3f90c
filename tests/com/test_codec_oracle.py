"""The fast codec against cantools (the oracle), for every message of every shipped DBC."""

from __future__ import annotations

import math

import cantools
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vecu import dbc
from vecu.ecu.com import e2e, kernels
from vecu.ecu.com.codec import Codec

DB = cantools.database.can.Database()
for _p in dbc.all_paths():
    DB.add_dbc_file(str(_p))
MESSAGES = [m for m in DB.messages]
HEADER = ("CRC", "COUNTER")


def _data_signals(m):
    return [s for s in m.signals if s.name not in HEADER]


def _phys(draw, s):
    lo, hi = float(s.minimum), float(s.maximum)
    return draw(st.floats(lo, hi, allow_nan=False, allow_infinity=False))


@pytest.fixture(scope="module")
def codec():
    return Codec(DB)


@pytest.mark.parametrize("m", MESSAGES, ids=lambda m: m.name)
@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.data())
def test_our_encode_cantools_decode(codec, m, data):
    mi = codec.message_index(m.name)
    sent = {}
    for s in _data_signals(m):
        v = _phys(data.draw, s)
        sent[s.name] = v
        codec.values[codec.signal_slot(m.name, s.name)] = v
    frame = bytes(codec.encode(mi))
    decoded = DB.decode_message(m.frame_id, frame, decode_choices=False)
    for s in _data_signals(m):
        assert abs(decoded[s.name] - sent[s.name]) <= s.scale / 2 + 1e-9 * max(1, abs(s.scale)), (
            s.name
        )
    assert e2e.check_bytes(frame, int(codec.data_id[mi])) == e2e.OK


@pytest.mark.parametrize("m", MESSAGES, ids=lambda m: m.name)
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_cantools_encode_our_decode(m, data):
    codec = Codec(DB)  # fresh receiver state: every frame is a first frame
    mi = codec.message_index(m.name)
    phys = {s.name: _phys(data.draw, s) for s in _data_signals(m)}
    counter = data.draw(st.integers(0, 14))
    raw = DB.encode_message(m.frame_id, {**phys, "CRC": 0, "COUNTER": counter}, strict=True)
    frame = e2e.protect_bytes(raw, int(codec.data_id[mi]), counter)
    expect = DB.decode_message(m.frame_id, frame, decode_choices=False)
    assert codec.decode(mi, bytearray(frame)) == e2e.OK
    got = codec.message_values(mi)
    for name, v in expect.items():
        assert math.isclose(got[name], v, rel_tol=1e-12, abs_tol=1e-12), name


def test_out_of_range_saturates_and_is_counted(codec):
    mi = codec.message_index("EST_WHEEL_TORQUE")
    slot = codec.signal_slot("EST_WHEEL_TORQUE", "T_FL")
    low = codec.signal_slot("EST_WHEEL_TORQUE", "T_RR")
    before = codec.saturations.copy()
    codec.values[codec.message_slots(mi)] = 0.0
    codec.values[slot] = 1e6
    codec.values[low] = -math.inf
    frame = bytes(codec.encode(mi))
    out = DB.decode_message(0x300, frame, decode_choices=False)
    assert out["T_FL"] == 4094 and out["T_RR"] == -4094  # the DBC range, not a wrap
    assert codec.saturations[slot] == before[slot] + 1
    assert codec.saturations[low] == before[low] + 1


def test_nan_sends_the_invalid_raw_and_decodes_as_nan(codec):
    mi = codec.message_index("EST_TIRE_FZ")
    slot = codec.signal_slot("EST_TIRE_FZ", "FZ_RL")
    codec.values[codec.message_slots(mi)] = 4000.0
    codec.values[slot] = math.nan
    frame = bytearray(codec.encode(mi))
    raw = DB.decode_message(0x303, bytes(frame), decode_choices=False, scaling=False)
    assert raw["FZ_RL"] == 4095
    rx = Codec(DB)
    assert rx.decode(mi, frame) == e2e.OK
    assert math.isnan(rx.values[slot]) and rx.values[slot - 1] == 4000.0
    assert rx.rx[mi, e2e.RX_N_INVALID_VALUE] == 1


def test_rounding_is_to_nearest(codec):
    mi = codec.message_index("EST_WHEEL_TORQUE")
    slot = codec.signal_slot("EST_WHEEL_TORQUE", "T_FL")
    for phys, raw in [(2.9, 1), (3.1, 2), (-2.9, -1), (-3.1, -2), (0.99, 0), (1.01, 1)]:
        codec.values[slot] = phys
        frame = bytes(codec.encode(mi))
        got = DB.decode_message(0x300, frame, decode_choices=False, scaling=False)["T_FL"]
        assert got == raw, (phys, got)


def test_rejected_frame_changes_nothing():
    c = Codec(DB)
    mi = c.message_index("IMU_ACCEL_YAW")
    c.set_values(mi, {"AX": 1.0, "AY": -2.0, "YAW_RATE": 0.1})
    good = bytearray(c.encode(mi))
    rx = Codec(DB)
    assert rx.decode(mi, good, t_ns=5) == e2e.OK
    snapshot, rx_snapshot = rx.values.copy(), rx.rx[mi].copy()
    c.set_values(mi, {"AX": 9.0})
    bad = bytearray(c.encode(mi))
    bad[3] ^= 0x10
    assert rx.decode(mi, bad, t_ns=6) == e2e.ERROR
    assert np.array_equal(rx.values, snapshot)
    assert rx.rx[mi, e2e.RX_LAST_OK_NS] == rx_snapshot[e2e.RX_LAST_OK_NS]
    assert rx.rx[mi, e2e.RX_LAST_COUNTER] == rx_snapshot[e2e.RX_LAST_COUNTER]
    assert rx.rx[mi, e2e.RX_N_ERROR] == 1


def test_wrong_length_is_rejected_and_counted():
    rx = Codec(DB)
    mi = rx.message_index("STEERING_ANGLE")
    before = rx.values.copy()
    assert rx.decode(mi, bytearray(7)) == kernels.REJECT_LENGTH
    assert rx.decode(mi, bytearray(12)) == kernels.REJECT_LENGTH
    assert rx.rx[mi, e2e.RX_N_BAD_LENGTH] == 2
    assert np.array_equal(rx.values, before)


def test_out_of_range_raw_is_rejected(tmp_path):
    # The shipped DBCs use every raw of each field (range + invalid raw), so check the
    # range gate with a DBC whose field is wider than its range.
    p = tmp_path / "narrow.dbc"
    p.write_text(
        'VERSION ""\nNS_ :\nBS_:\nBU_: A\nBO_ 256 M: 8 A\n'
        ' SG_ CRC : 0|8@1+ (1,0) [0|255] "" A\n SG_ COUNTER : 8|4@1+ (1,0) [0|14] "" A\n'
        ' SG_ PCT : 16|8@1+ (0.5,0) [0|50] "%" A\n'
        'BA_DEF_ BO_ "GenMsgCycleTime" INT 0 65535;\nBA_ "GenMsgCycleTime" BO_ 256 10;\n'
    )
    rx = Codec.from_dbc(p)
    frame = bytearray(8)
    frame[2] = 100  # 50 %: the top of the range
    assert rx.decode(0, bytearray(e2e.protect_bytes(frame, 256, 0))) == e2e.OK
    assert rx.values[2] == 50.0
    frame[2] = 101  # 50.5 %: outside [0|50]
    assert rx.decode(0, bytearray(e2e.protect_bytes(frame, 256, 1))) == kernels.REJECT_RANGE
    assert rx.values[2] == 50.0 and rx.rx[0, e2e.RX_N_OUT_OF_RANGE] == 1
    # the counter was accepted (the frame was genuine), so the next one is in sequence
    frame[2] = 20
    assert rx.decode(0, bytearray(e2e.protect_bytes(frame, 256, 2))) == e2e.OK


def test_counter_sequence_through_decode():
    tx, rx = Codec(DB), Codec(DB)
    mi = tx.message_index("WHEEL_SPEED_REAR")
    verdicts = []
    for i in range(40):
        frame = bytearray(tx.encode(mi))
        if i in (10, 11):  # lose two frames
            continue
        verdicts.append(rx.decode(mi, frame))
        if i == 20:
            verdicts.append(rx.decode(mi, frame))  # a repeat
    assert verdicts.count(e2e.OKSOMELOST) == 1
    assert verdicts.count(e2e.REPEATED) == 1
    assert verdicts.count(e2e.OK) == len(verdicts) - 2
    assert rx.rx[mi, e2e.RX_SM_STATE] == e2e.VALID


def test_batch_decode_matches_single_decode():
    import can

    from vecu.ecu.com.rxstage import RxStage

    tx = Codec(DB)
    names = ["WHEEL_SPEED_FRONT", "IMU_ACCEL_YAW", "STEERING_ANGLE"]
    stage = RxStage(16)
    single = Codec(DB)
    batch = Codec(DB)
    for i, name in enumerate(names * 3):
        mi = tx.message_index(name)
        for k in tx.message_slots(mi):
            tx.values[k] = 0.5 * i
        frame = bytearray(tx.encode(mi))
        single.decode(mi, frame, t_ns=i)
        stage.put(
            can.Message(arbitration_id=int(tx.frame_id[mi]), data=frame, is_extended_id=False), i
        )
    stage.put(can.Message(arbitration_id=0x7FF, data=bytes(8), is_extended_id=False), 99)
    stage.put(can.Message(arbitration_id=0xA0, data=bytes(8), is_extended_id=True), 99)
    taken = batch.decode_staged(stage)
    assert taken == 9
    assert list(stage.results[9:11]) == [kernels.REJECT_UNKNOWN_ID] * 2
    assert np.array_equal(batch.values, single.values, equal_nan=True)
    assert np.array_equal(batch.rx, single.rx)


def test_wrong_sequence_resynchronises_without_taking_data():
    tx, rx = Codec(DB), Codec(DB)
    mi = tx.message_index("IMU_ACCEL_YAW")
    tx.set_values(mi, {"AX": 1.0})
    assert rx.decode(mi, bytearray(tx.encode(mi))) == e2e.OK
    for _ in range(6):  # six frames lost: a jump beyond MAX_DELTA_COUNTER
        tx.encode(mi)
    tx.set_values(mi, {"AX": 2.0})
    assert rx.decode(mi, bytearray(tx.encode(mi))) == e2e.WRONGSEQUENCE
    assert rx.message_values(mi)["AX"] == 1.0  # not taken
    tx.set_values(mi, {"AX": 3.0})
    assert rx.decode(mi, bytearray(tx.encode(mi))) == e2e.OK
    assert rx.message_values(mi)["AX"] == 3.0

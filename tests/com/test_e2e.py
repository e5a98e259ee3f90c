"""E2E: the published CRC vectors against both implementations (the ECU's ``ecu.com`` and the
plant's ``plant.contract.e2e``), bit-flip detection, counter classification, state machine."""

from __future__ import annotations

import numpy as np
import pytest

from vecu.ecu.com import e2e
from vecu.ecu.com.crc import crc8
from vecu.plant.contract import e2e as plant_e2e


def gf2_crc(data: bytes, init: int = 0x00, xorout: int = 0x00) -> int:
    """The SPEC's CRC-8 (x^8+x^4+x^3+x^2+1) as (message * x^8) mod P over GF(2), a third
    formulation next to the two shift registers; init is XOR-ed into the first byte."""
    d = bytearray(data)
    d[0] ^= init
    rem = int.from_bytes(d, "big") << 8
    while rem.bit_length() > 8:
        rem ^= 0x11D << (rem.bit_length() - 9)
    return rem ^ xorout


def ecu_header(data_id: int, frame: bytes) -> int:
    return e2e.protect_bytes(frame, data_id, frame[1] & 0x0F)[0]


def plant_header(data_id: int, frame: bytes) -> int:
    h = plant_e2e.Header(data_id)
    assert h.crc(frame) == plant_e2e.header_crc(data_id, frame)
    return h.crc(frame)


IMPLEMENTATIONS = [pytest.param(ecu_header, id="ecu"), pytest.param(plant_header, id="plant")]
COUNTER_1 = bytes([0, 1, 0, 0, 0, 0, 0, 0])
PATTERN = bytes([0, 0x5A, 1, 2, 3, 4, 5, 6])
# (Data ID, frame, byte 0): worked out from the definition with gf2_crc (and checked with
# the crccheck package) once, then written down. Data IDs above 0xFF exercise the high byte:
# a CRC that skips it gives other values for every one of them.
VECTORS = [
    (0x0123, bytes(8), 0xCC),  # SPEC section 2
    (0x0123, COUNTER_1, 0x91),  # SPEC section 2
    (0x0123, PATTERN, 0xC2),
    (0x0100, bytes(8), 0x5F),
    (0x0100, COUNTER_1, 0x02),
    (0x1234, bytes(8), 0x8C),
    (0x1234, PATTERN, 0x82),
    (0xFF00, bytes(8), 0x16),
    (0xFF00, COUNTER_1, 0x4B),
    (0x0600, PATTERN, 0xD1),  # TRUTH_VEHICLE_SPEED's Data ID
    (0x0320, COUNTER_1, 0x80),  # ECU_STATUS's Data ID
    (0x0023, bytes(8), 0x93),  # same low byte as 0x0123: only the high byte differs
]


def test_reference_crc_is_the_spec_crc():
    assert gf2_crc(b"123456789", 0xFF, 0xFF) == 0x4B
    for data_id, frame, want in VECTORS:
        assert gf2_crc(bytes([data_id & 0xFF, data_id >> 8]) + frame[1:]) == want


def test_crc8_j1850_check_value():
    assert crc8(b"123456789", 0xFF, 0xFF) == 0x4B
    assert plant_e2e.crc8(b"123456789") == 0x4B
    assert plant_e2e.crc8_update(0xFF, b"123456789") ^ 0xFF == 0x4B  # the bitwise definition


def test_plant_table_is_the_bitwise_definition():
    for b in range(256):
        assert plant_e2e.TABLE[b] == plant_e2e.crc8_update(0, (b,)) == gf2_crc(bytes([b]))


@pytest.mark.parametrize("header", IMPLEMENTATIONS)
@pytest.mark.parametrize(("data_id", "frame", "want"), VECTORS)
def test_profile11_reference_vectors(header, data_id, frame, want):
    assert header(data_id, frame) == want


@pytest.mark.parametrize("data_id", [0x0100, 0x0600, 0x0320, 0xABCD, 0xFFFF])
def test_ecu_and_plant_agree_on_frames_with_data_ids_above_0xff(data_id):
    rng = np.random.default_rng(data_id)
    for _ in range(50):
        body = bytearray(rng.integers(0, 256, 8, dtype=np.uint8).tobytes())
        body[1] &= 0xF0
        body[1] |= int(rng.integers(0, 15))
        body[0] = plant_e2e.header_crc(data_id, body)
        assert plant_e2e.crc_holds(data_id, body)
        assert e2e.check_bytes(body, data_id) == e2e.OK
        assert not plant_e2e.crc_holds(data_id ^ 0x0100, body)  # high byte flipped
        assert e2e.check_bytes(body, data_id ^ 0x0100) == e2e.ERROR


@pytest.mark.parametrize("data_id", [0x0A0, 0x0A1, 0x0B0, 0x0C0])
def test_every_single_bit_flip_is_detected(data_id):
    rng = np.random.default_rng(data_id)
    for _ in range(20):
        frame = bytearray(
            e2e.protect_bytes(
                rng.integers(0, 256, 8, dtype=np.uint8).tobytes(), data_id, int(rng.integers(0, 15))
            )
        )
        assert e2e.check_bytes(frame, data_id) == e2e.OK
        for bit in range(64):
            bad = bytearray(frame)
            bad[bit // 8] ^= 1 << (bit % 8)
            assert e2e.check_bytes(bad, data_id) == e2e.ERROR, f"bit {bit} not detected"


def test_wrong_data_id_is_an_error():
    frame = e2e.protect_bytes(bytes(8), 0x0A0, 3)
    assert e2e.check_bytes(frame, 0x0A1) == e2e.ERROR


def _frame(counter, data_id=0x0B0):
    return e2e.protect_bytes(bytes([0, 0, 1, 2, 3, 4, 5, 6]), data_id, counter)


@pytest.mark.parametrize(
    ("last", "counter", "verdict"),
    [
        (-1, 7, e2e.OK),  # first frame: nothing to compare with
        (13, 14, e2e.OK),
        (14, 0, e2e.OK),  # wrap 14 -> 0
        (0, 0, e2e.REPEATED),
        (14, 14, e2e.REPEATED),
        (14, 1, e2e.OKSOMELOST),  # one lost across the wrap
        (5, 8, e2e.OKSOMELOST),  # MAX_DELTA_COUNTER = 3
        (5, 9, e2e.WRONGSEQUENCE),
        (5, 4, e2e.WRONGSEQUENCE),  # going back is a jump of 14
    ],
)
def test_counter_classification(last, counter, verdict):
    assert e2e.check_bytes(_frame(counter), 0x0B0, last) == verdict


def test_counter_15_is_illegal():
    raw = bytearray(_frame(0))
    raw[1] |= 0x0F
    fixed = e2e.protect_bytes(raw, 0x0B0, 15)
    assert e2e.check_bytes(fixed, 0x0B0, 14) == e2e.ERROR


def _feed(row, verdicts):
    return [int(e2e.sm_update(row, v)) for v in verdicts]


def test_state_machine_lifecycle():
    row = e2e.new_rx_state(1)[0]
    assert row[e2e.RX_SM_STATE] == e2e.NODATA
    states = _feed(row, [e2e.OK, e2e.OK])
    assert states == [e2e.INIT, e2e.VALID]
    # one error is tolerated, two within the window are not
    assert _feed(row, [e2e.ERROR]) == [e2e.VALID]
    assert _feed(row, [e2e.WRONGSEQUENCE]) == [e2e.INVALID]
    # recovery needs MIN_OK_INVALID oks with no error left in the window
    states = _feed(row, [e2e.OK] * e2e.WINDOW)
    first_valid = states.index(e2e.VALID)
    assert first_valid == e2e.WINDOW - 1  # the errors must first leave the window
    # REPEATED is neither ok nor error
    assert _feed(row, [e2e.REPEATED] * 3) == [e2e.VALID] * 3


def test_state_machine_stays_nodata_on_errors():
    row = e2e.new_rx_state(1)[0]
    assert _feed(row, [e2e.ERROR, e2e.ERROR]) == [e2e.NODATA, e2e.NODATA]


# --- the state machine as AUTOSAR E2E_SMCheck (see ecu/com/e2e.py for the two departures) ---
OK, ERR, REP, WSEQ = e2e.OK, e2e.ERROR, e2e.REPEATED, e2e.WRONGSEQUENCE
NODATA, INIT, VALID, INVALID = e2e.NODATA, e2e.INIT, e2e.VALID, e2e.INVALID


def _states(verdicts):
    return _feed(e2e.new_rx_state(1)[0], verdicts)


@pytest.mark.parametrize(
    ("verdicts", "states"),
    [
        # errors before the first good frame never count: valid two good frames later
        ([ERR, ERR, OK, OK], [NODATA, NODATA, INIT, VALID]),
        ([ERR] * 10 + [OK, OK], [NODATA] * 10 + [INIT, VALID]),
        # NODATA -> INIT on the first frame that is not an error; it is not counted
        ([OK], [INIT]),
        ([REP, OK], [INIT, VALID]),  # (cannot come first on a bus; not an error)
        ([WSEQ, OK], [NODATA, INIT]),  # departure: WRONGSEQUENCE is an error
        # INIT -> VALID: ok >= MIN_OK_INIT (1) and err <= MAX_ERR_INIT (1)
        ([OK, ERR, OK], [INIT, INIT, VALID]),
        ([OK, REP, REP, OK], [INIT, INIT, INIT, VALID]),  # REPEATED is no ok
        # INIT -> INVALID: err > MAX_ERR_INIT
        ([OK, ERR, ERR], [INIT, INIT, INVALID]),
        ([OK, ERR, WSEQ], [INIT, INIT, INVALID]),
        # VALID stays with one error in the window, leaves with two (MAX_ERR_VALID = 1)
        ([OK, OK, ERR, OK, OK, OK, OK, OK, ERR], [INIT, VALID] + [VALID] * 7),
        ([OK, OK, ERR, OK, ERR], [INIT, VALID, VALID, VALID, INVALID]),
        # VALID -> INVALID when no ok is left in the window (MIN_OK_VALID = 1)
        ([OK, OK] + [REP] * 6, [INIT, VALID] + [VALID] * 5 + [INVALID]),
        # departure: two counter jumps within the window invalidate (AUTOSAR: still VALID)
        ([OK, OK, WSEQ, OK, WSEQ], [INIT, VALID, VALID, VALID, INVALID]),
        # INVALID -> VALID: MIN_OK_INVALID (3) oks and no error in the window
        ([OK, ERR, ERR] + [OK] * 6, [INIT, INIT] + [INVALID] * 6 + [VALID]),  # errors leave
        ([OK, ERR, ERR] + [REP] * 4 + [OK] * 3, [INIT, INIT] + [INVALID] * 7 + [VALID]),
    ],
)
def test_state_machine_transitions(verdicts, states):
    assert _states(verdicts) == states


def test_window_of_init_starts_empty():
    row = e2e.new_rx_state(1)[0]
    _feed(row, [ERR, ERR, ERR])
    assert row[e2e.RX_ERR_HIST] == 0 and row[e2e.RX_HIST_LEN] == 0  # nothing counted in NODATA
    _feed(row, [OK])
    assert row[e2e.RX_SM_STATE] == INIT
    assert row[e2e.RX_OK_HIST] == 0 and row[e2e.RX_ERR_HIST] == 0 and row[e2e.RX_HIST_LEN] == 0


def _narrow_codec(tmp_path):
    """A message whose field is wider than its DBC range (the shipped DBCs use every raw)."""
    from vecu.ecu.com.codec import Codec

    p = tmp_path / "narrow.dbc"
    p.write_text(
        'VERSION ""\nNS_ :\nBS_:\nBU_: A\nBO_ 256 M: 8 A\n'
        ' SG_ CRC : 0|8@1+ (1,0) [0|255] "" A\n SG_ COUNTER : 8|4@1+ (1,0) [0|14] "" A\n'
        ' SG_ PCT : 16|8@1+ (0.5,0) [0|50] "%" A\n'
        'BA_DEF_ BO_ "GenMsgCycleTime" INT 0 65535;\nBA_ "GenMsgCycleTime" BO_ 256 10;\n'
    )
    return Codec.from_dbc(p)


def _pct_frame(raw: int, counter: int) -> bytearray:
    frame = bytearray(8)
    frame[2] = raw
    return bytearray(e2e.protect_bytes(frame, 256, counter))


def test_out_of_range_frames_count_as_errors_in_the_state_machine(tmp_path):
    from vecu.ecu.com import kernels

    rx = _narrow_codec(tmp_path)
    results = [rx.decode(0, _pct_frame(20, c)) for c in range(2)]
    assert results == [OK, OK] and rx.rx[0, e2e.RX_SM_STATE] == VALID
    # an E2E-genuine frame with 50.5 % (outside [0|50]): rejected, and an error to the SM
    assert rx.decode(0, _pct_frame(101, 2)) == kernels.REJECT_RANGE
    assert rx.rx[0, e2e.RX_SM_STATE] == VALID  # one error is tolerated
    assert rx.decode(0, _pct_frame(101, 3)) == kernels.REJECT_RANGE
    assert rx.rx[0, e2e.RX_SM_STATE] == INVALID  # two are not (as two CRC errors)
    assert rx.rx[0, e2e.RX_N_OUT_OF_RANGE] == 2


def test_out_of_range_first_frame_keeps_nodata(tmp_path):
    from vecu.ecu.com import kernels

    rx = _narrow_codec(tmp_path)
    assert rx.decode(0, _pct_frame(101, 0)) == kernels.REJECT_RANGE
    assert rx.rx[0, e2e.RX_SM_STATE] == NODATA
    assert [rx.decode(0, _pct_frame(20, c)) for c in (1, 2)] == [OK, OK]
    assert rx.rx[0, e2e.RX_SM_STATE] == VALID

"""E2E: the published CRC vectors, bit-flip detection, counter classification, state machine."""

from __future__ import annotations

import numpy as np
import pytest

from ecu.com import e2e
from ecu.com.crc import crc8


def test_crc8_j1850_check_value():
    assert crc8(b"123456789", 0xFF, 0xFF) == 0x4B


def test_profile11_reference_vectors():
    assert e2e.protect_bytes(bytes(8), 0x123, 0)[0] == 0xCC
    assert e2e.protect_bytes(bytes(8), 0x123, 1)[0] == 0x91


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

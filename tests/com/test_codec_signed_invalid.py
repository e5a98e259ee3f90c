"""The invalid raw of a signed signal, -2^(n-1), both ways, against cantools (the oracle).

Every signed signal of the shipped DBCs whose ``InvalidRaw`` is the most negative raw: a frame
that carries it (built by cantools) is taken and decodes that signal as NaN, the frame's other
signals as cantools decodes them; our NaN encodes as that raw. Read as +2^(n-1) it would be
out of range and the whole frame rejected.
"""

from __future__ import annotations

import math

import cantools
import pytest

from vecu import dbc
from vecu.ecu.com import e2e
from vecu.ecu.com.codec import Codec

DB = cantools.database.can.Database()
for _p in dbc.all_paths():
    DB.add_dbc_file(str(_p))
HEADER = ("CRC", "COUNTER")


def _invalid_raw(s) -> int | None:
    attrs = getattr(getattr(s, "dbc", None), "attributes", None) or {}
    return int(attrs["InvalidRaw"].value) if "InvalidRaw" in attrs else None


CASES = [
    (m, s)
    for m in DB.messages
    for s in m.signals
    if s.is_signed and _invalid_raw(s) == -(1 << (s.length - 1))
]


def test_the_shipped_dbcs_have_such_signals():
    names = {s.name for _m, s in CASES}
    assert {"AX", "AY", "YAW_RATE", "SWA", "VX"} <= names


@pytest.mark.parametrize(("m", "s"), CASES, ids=[f"{m.name}.{s.name}" for m, s in CASES])
def test_the_most_negative_raw_decodes_as_nan_and_the_frame_is_taken(m, s):
    rx = Codec(DB)
    mi = rx.message_index(m.name)
    raws = {x.name: 0 for x in m.signals}
    others = [x for x in m.signals if x.name not in HEADER and x.name != s.name]
    for x in others:  # raw 1 for the rest of the frame where it is in range, else 0
        raws[x.name] = 1 if x.maximum is None or x.scale + x.offset <= x.maximum else 0
    raws[s.name] = -(1 << (s.length - 1))
    raws["COUNTER"] = 3
    frame = DB.encode_message(m.frame_id, raws, scaling=False, strict=False)
    frame = e2e.protect_bytes(frame, int(rx.data_id[mi]), 3)
    raw_back = DB.decode_message(m.frame_id, frame, decode_choices=False, scaling=False)
    assert raw_back[s.name] == raws[s.name]
    verdict = rx.decode(mi, bytearray(frame))
    assert verdict == e2e.OK, f"frame carrying the invalid raw of {s.name} refused ({verdict})"
    got = rx.message_values(mi)
    assert math.isnan(got[s.name])
    assert rx.rx[mi, e2e.RX_N_INVALID_VALUE] == 1
    expect = DB.decode_message(m.frame_id, frame, decode_choices=False)
    for x in others:
        assert math.isclose(got[x.name], expect[x.name], rel_tol=1e-12, abs_tol=1e-12), x.name


@pytest.mark.parametrize(("m", "s"), CASES, ids=[f"{m.name}.{s.name}" for m, s in CASES])
def test_nan_encodes_as_the_most_negative_raw(m, s):
    tx = Codec(DB)
    mi = tx.message_index(m.name)
    tx.values[tx.message_slots(mi)] = 0.0
    tx.values[tx.signal_slot(m.name, s.name)] = math.nan
    frame = bytes(tx.encode(mi))
    raw = DB.decode_message(m.frame_id, frame, decode_choices=False, scaling=False)
    assert raw[s.name] == -(1 << (s.length - 1))

"""The vectorised decoder against cantools (the oracle), the block candump writer against
python-can's, and the counters carried over segments."""

from __future__ import annotations

import io

import can
import cantools
import numpy as np
import pytest

from vecu.tools.mapping.decode import SignalField, words
from vecu.tools.replay import counters as cnt
from vecu.tools.replay.candump import CandumpWriter


def _layouts(rng, n: int):
    """Random signals that fit in 8 bytes: both byte orders, signed, float, any length."""
    out = []
    while len(out) < n:
        big = bool(rng.integers(2))
        kind = rng.integers(6)
        length = 32 if kind == 0 else 64 if kind == 1 else int(rng.integers(1, 65))
        if big:
            msb = int(rng.integers(0, 64))
            start = msb  # DBC numbering: bit b of byte B is 8 B + b
            pos = 8 * (7 - msb // 8) + msb % 8  # in the big-endian word
            if pos - length + 1 < 0:
                continue
        else:
            start = int(rng.integers(0, 65 - length))
        signed = bool(rng.integers(2))
        scale = float(rng.choice([1, 0.1, 0.01, 1.5, 2.0, 0.0155168902]))
        offset = float(rng.choice([0, -40, 3.5]))
        is_float = kind < 2
        out.append((start, length, "0" if big else "1", "-" if signed else "+", scale, offset,
                    is_float))  # fmt: skip
    return out


def _layout_db(layouts) -> cantools.database.Database:
    """A DBC of one message a layout (``M<i>``, ID i + 1), its one signal ``S<i>``."""
    text = ['VERSION ""', "BS_:", "BU_: X"]
    vt = []
    for i, (start, length, order, sgn, scale, offset, is_float) in enumerate(layouts):
        text.append(f"BO_ {i + 1} M{i}: 8 X")
        text.append(f' SG_ S{i} : {start}|{length}@{order}{sgn} ({scale},{offset}) [0|0] "" X')
        if is_float:
            vt.append(f"SIG_VALTYPE_ {i + 1} S{i} : {1 if length == 32 else 2};")
    db = cantools.database.load_string("\n".join(text + vt) + "\n", strict=False)
    return db


def test_decode_matches_cantools_on_random_layouts():
    rng = np.random.default_rng(42)
    layouts = _layouts(rng, 120)
    db = _layout_db(layouts)
    rows = rng.integers(0, 256, (300, 8), dtype=np.uint8)
    le, be = words(rows)
    checked = 0
    for m in db.messages:
        sig = m.signals[0]
        got = SignalField.from_cantools(sig).decode(le, be)
        want = np.array([m.decode(bytes(r), decode_choices=False)[sig.name] for r in rows],
                        dtype=np.float64)  # fmt: skip
        np.testing.assert_array_equal(got, want, err_msg=f"{sig.name} {sig.byte_order}")
        checked += 1
    assert checked == 120


def test_decode_needs_only_the_signal_bytes():
    db = cantools.database.load_string(
        'VERSION ""\nBS_:\nBU_: X\nBO_ 1 M: 8 X\n SG_ A : 7|12@0+ (1,0) [0|0] "" X\n'
        ' SG_ B : 16|8@1+ (1,0) [0|0] "" X\n'
    )
    a, b = (SignalField.from_cantools(s) for s in db.get_message_by_name("M").signals)
    assert (a.nbytes, b.nbytes) == (2, 3)


def test_block_writer_writes_python_cans_lines():
    rng = np.random.default_rng(3)
    stamps = np.array([1700000000.01, 1700000000.02, 1699999999.5, 1700000000.04])  # one older
    ids = [0x300, 0x301, 0x320]
    tx = rng.integers(0, 256, (4, 3, 8), dtype=np.uint8)
    ref = io.StringIO()
    w = can.CanutilsLogWriter(ref, channel="vcan0")
    for i, t in enumerate(stamps):
        for j, fid in enumerate(ids):
            w.on_message_received(can.Message(timestamp=float(t), arbitration_id=fid,
                                              is_extended_id=False, data=tx[i, j].tobytes(),
                                              channel="vcan0"))  # fmt: skip
    ours = CandumpWriter.__new__(CandumpWriter)
    ours._f = io.StringIO()  # the writer on a memory file
    ours._pc = can.CanutilsLogWriter(ours._f, channel="vcan0")
    ours.channel = "vcan0"
    ours.write_block(stamps[:2], ids, tx[:2])
    ours.write_block(stamps[2:], ids, tx[2:])
    assert ours._f.getvalue() == ref.getvalue()


def test_counters_over_segments_and_their_names():
    a = {"cycles": 10, "max_quant_err_ppm": 400000, "age_IMU": 3, "recovery_left": 0,
         "e2e": {"M": {0: 5, 1: 2, 6: 9, 14: 9}}}  # fmt: skip
    b = {"cycles": 5, "max_quant_err_ppm": 250000, "age_IMU": 1, "recovery_left": 7,
         "e2e": {"M": {0: 2, 1: 1, 6: 4, 14: 4}}}  # fmt: skip
    m = cnt.merge(cnt.merge(None, a), b)
    assert m["cycles"] == 15 and m["max_quant_err_ppm"] == 400000
    assert m["age_IMU"] == 1 and m["recovery_left"] == 7  # state: the last segment's
    assert m["e2e"]["M"] == {0: 2, 1: 1, 6: 13, 14: 13}  # verdict counts summed
    r = cnt.readable(m)
    assert r["max_quant_err_lsb"] == pytest.approx(0.4) and "max_quant_err_ppm" not in r
    assert r["e2e"]["M"] == {"last_counter": 2, "state": "INIT", "OK": 13, "ACCEPTED": 13}

"""The compiled decoder of mapped signals (``feed.decode_frames``, what the replay's cycle
kernel decodes with) against cantools, the oracle: the Subaru log through its mapping, every
signal of our own DBCs on a lockstep run's frames, random layouts of both byte orders."""

from __future__ import annotations

import gzip
from pathlib import Path

import cantools
import numpy as np
import pytest

from vecu import dbc
from vecu.ecu.com.codec import Codec
from vecu.tools.mapping.convert import ForeignConverter
from vecu.tools.mapping.decode import SignalField, field_table, words
from vecu.tools.mapping.file import load_mapping
from vecu.tools.replay import feed
from vecu.tools.replay.candumpblocks import CandumpBlocks
from vecu.tools.replay.frameblock import EXTENDED, FrameBlock

SUBARU = Path(__file__).resolve().parents[1] / "data" / "subaru-motec"
INSPECT = Path(__file__).resolve().parents[1] / "data" / "inspect" / "frames.log"


def _decode(block: FrameBlock, stream, src, sff, ft, ff) -> np.ndarray:
    out = np.zeros((block.n, src.shape[0]))
    scratch = np.zeros(1, np.uint64)
    feed.decode_frames(stream, block.length, block.data.reshape(-1), src, sff, ft, ff, out,
                       scratch, scratch.view(np.float64), scratch.view(np.float32),
                       np.zeros(feed.N_TALLY, np.int64))  # fmt: skip
    return out


def _oracle(db, block: FrameBlock, i: int, message: str, signals) -> float:
    msg = db.get_message_by_name(message)
    data = bytes(block.data[i, : block.length[i]])
    vals = msg.decode(data, decode_choices=False, scaling=True, allow_truncated=False)
    return float(sum(vals[s] for s in signals))


def _field_rows(fields):
    ft, ff = field_table(fields)
    n = len(fields)
    src = np.array([(0, f.nbytes, i, 1) for i, f in enumerate(fields)], np.int64).reshape(-1, 4)
    return src, np.tile([1.0, 0.0], (n, 1)), ft, ff


@pytest.fixture(scope="module")
def subaru(tmp_path_factory):
    log = tmp_path_factory.mktemp("subaru") / "can_sample.log"
    with gzip.open(SUBARU / "can_sample.log.gz", "rb") as f:
        log.write_bytes(f.read())
    block = FrameBlock.concat(list(CandumpBlocks(log)))
    db = cantools.database.load_file(str(SUBARU / "sample_can_spec.dbc"), strict=False)
    return block, db


def test_the_subaru_log_decodes_as_cantools_does(subaru):
    block, db = subaru
    mapping = load_mapping("subaru_motec", db)
    conv = ForeignConverter(mapping, db, Codec.from_dbc(dbc.path(dbc.INPUTS)))
    tb = conv.tables()
    stream = np.full(block.n, -1, np.int64)
    for (fid, ext), chans in conv._by_id.items():
        stream[(block.fid == fid) & (((block.flags & EXTENDED) != 0) == ext)] = chans[None]
    got = _decode(block, stream, tb.src, tb.sff, tb.ft, tb.ff)
    sources = [s for s, _si, _f, _nb in conv._sources]
    checked = 0
    for i in np.flatnonzero(stream >= 0)[::3].tolist():  # every 3rd mapped frame: ~6000
        for j, s in enumerate(sources):
            if tb.src[j, 0] != stream[i]:
                assert np.isnan(got[i, j])
                continue
            want = s.factor * _oracle(db, block, i, s.message, s.signals) + s.bias
            assert got[i, j] == want, (i, s.name)
            checked += 1
    assert checked > 10_000


def test_every_signal_of_our_dbcs_on_a_runs_frames():
    """All signals of the input, output and truth DBCs, on the frames of a recorded run."""
    block = FrameBlock.concat(list(CandumpBlocks(INSPECT)))
    checked = 0
    for name in (dbc.INPUTS, dbc.OUTPUTS, dbc.TRUTH):
        db = cantools.database.load_file(str(dbc.path(name)))
        rng = np.random.default_rng(7)
        for msg in db.messages:
            fields = [SignalField.from_cantools(s) for s in msg.signals]
            rows = block.take(np.flatnonzero(block.fid == msg.frame_id))
            rand = FrameBlock.empty(200)  # and random payloads of the message's length
            rand.data[:, : msg.length] = rng.integers(0, 256, (200, msg.length))
            rand.length[:] = msg.length
            frames = FrameBlock.concat([rows, rand])
            got = _decode(frames, np.zeros(frames.n, np.int64), *_field_rows(fields))
            for i in range(frames.n):
                data = bytes(frames.data[i, : msg.length])
                want = msg.decode(data, decode_choices=False)
                for j, s in enumerate(msg.signals):
                    assert got[i, j] == float(want[s.name]), (msg.name, s.name, i)
                    checked += 1
    assert checked > 20_000


def test_random_layouts_of_both_byte_orders_signs_and_floats():
    from tests.replay.test_decode import _layout_db, _layouts

    rng = np.random.default_rng(11)
    layouts = _layouts(rng, 150)
    db = _layout_db(layouts)
    frames = FrameBlock.empty(300)
    frames.data[:] = rng.integers(0, 256, (300, 8), dtype=np.uint8)
    frames.length[:] = 8
    fields = [SignalField.from_cantools(m.signals[0]) for m in db.messages]
    got = _decode(frames, np.zeros(300, np.int64), *_field_rows(fields))
    le, be = words(frames.data)
    exact = 0
    for j, m in enumerate(db.messages):
        sig, f = m.signals[0], fields[j]
        # the replay's decoding before it was compiled: the same numbers everywhere
        np.testing.assert_array_equal(got[:, j], f.decode(le, be), err_msg=sig.name)
        for i, r in enumerate(frames.data):
            # cantools computes an integer scale and offset in integers, rounding once: the
            # same double where the raw is exact as a double (|raw| <= 2^53)
            if sig.is_float or abs(m.decode(bytes(r), scaling=False)[sig.name]) <= 2**53:
                want = float(m.decode(bytes(r), decode_choices=False)[sig.name])
                assert got[i, j] == want or (np.isnan(want) and np.isnan(got[i, j])), sig.name
                exact += 1
    assert exact > 30_000


def test_a_frame_too_short_for_a_source_is_not_decoded():
    db = cantools.database.load_string(
        'VERSION ""\nBS_:\nBU_: X\nBO_ 1 M: 8 X\n SG_ A : 0|8@1+ (1,0) [0|0] "" X\n'
        ' SG_ B : 16|8@1+ (2,0) [0|0] "" X\n'
    )
    fields = [SignalField.from_cantools(s) for s in db.get_message_by_name("M").signals]
    frames = FrameBlock.empty(2)
    frames.data[:, :3] = [[5, 0, 7], [6, 0, 0]]
    frames.length[:] = [3, 2]  # the second lacks B's byte
    got = _decode(frames, np.zeros(2, np.int64), *_field_rows(fields))
    assert got[0].tolist() == [5.0, 14.0]
    assert got[1, 0] == 6.0 and np.isnan(got[1, 1])

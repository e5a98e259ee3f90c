"""``BlockTimeline`` (the timeline's rules on blocks, compiled) against ``Timeline.frames``
(frame by frame), the oracle: the same frames in the same order with the same times,
segments, counters and errors, on logs with gaps, jumps back, late frames, non-finite and
standing timestamps, in blocks of any size; the frames it holds are the window's."""

from __future__ import annotations

import numpy as np
import pytest

from vecu.tools.cli.errors import UserError
from vecu.tools.replay.blocktime import BlockTimeline
from vecu.tools.replay.frameblock import Channels, message_blocks
from vecu.tools.replay.timeline import Timeline


class _Msg:
    is_extended_id = is_error_frame = is_remote_frame = is_fd = False
    data = b"\x01"
    channel = "can0"

    def __init__(self, t: float, i: int) -> None:
        self.timestamp, self.arbitration_id, self.i = t, i % 7, i


def _old(ts, **kw):
    tl, out, err = Timeline(**kw), [], None
    try:
        for seg, t, m in tl.frames([_Msg(t, i) for i, t in enumerate(ts)]):
            out.append((seg, t, m.i))
    except UserError as e:
        err = str(e)
    return tl, out, err


def _new(ts, rows, **kw):
    tl, out, err = Timeline(**kw), [], None
    blocks = message_blocks([_Msg(t, i) for i, t in enumerate(ts)], Channels(), rows)
    try:
        for p in BlockTimeline(tl).pieces(blocks):
            out += [(p.seg, t, i) for t, i in zip(p.t_ns.tolist(), p.frames.file_index.tolist(),
                                                  strict=True)]  # fmt: skip
    except UserError as e:
        err = str(e)
    return tl, out, err


def _log(rng, n: int) -> np.ndarray:
    ts = np.round(1.6e9 + np.cumsum(rng.exponential(0.002, n)), 6)
    for _ in range(int(rng.integers(0, 6))):
        j, kind = int(rng.integers(0, n)), int(rng.integers(5))
        if kind == 0:
            ts[j:] += rng.choice([5.0, 100.0])  # a gap
        elif kind == 1:
            ts[j:] -= rng.choice([0.01, 2.0])  # a jump back
        elif kind == 2:
            ts[j] = rng.choice([np.nan, np.inf, -np.inf])
        elif kind == 3:
            ts[j] -= rng.uniform(0, 0.006)  # late, within the window or not
        else:
            ts[j : j + int(rng.integers(1, 300))] = ts[j]  # time standing still
    return ts


@pytest.mark.parametrize("seed", range(6))
def test_blocks_give_what_frame_by_frame_gives(seed):
    rng = np.random.default_rng(seed)
    for trial in range(60):
        ts = _log(rng, int(rng.integers(1, 2500)))
        if trial % 9 == 0:
            ts = ts[::-1].copy()  # reversed: refused after the first frames
        kw = {"label": "the log L"}
        if trial % 5 == 0:
            kw["strict"] = "the report needs one recording"
        a = _old(ts.tolist(), **kw)
        b = _new(ts.tolist(), int(rng.integers(1, 700)), **kw)
        assert b[2] == a[2], trial  # the same error (or none), after the same frames
        assert b[1] == a[1], trial
        assert b[0].doc() == a[0].doc(), trial
        assert [s.doc() for s in b[0].segments] == [s.doc() for s in a[0].segments], trial


def test_it_holds_only_the_frames_of_the_reordering_window():
    n, dt, window = 50_000, 0.0005, 0.005
    ts = 1.6e9 + dt * np.arange(n)
    bt = BlockTimeline(Timeline(reorder_s=window))
    held = []  # frames held back when the next block is read

    def blocks():
        for b in message_blocks([_Msg(t, i) for i, t in enumerate(ts)], Channels(), 4096):
            held.append(bt._pending.n if bt._pending is not None else 0)
            yield b

    assert sum(p.frames.n for p in bt.pieces(blocks())) == n
    assert len(held) > 10 and max(held) <= window / dt + 1  # 11 frames, whatever the length

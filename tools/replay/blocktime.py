"""``Timeline``'s segments and time order for blocks of frames, without a Python step a frame.

``BlockTimeline(timeline).pieces(blocks)`` takes a log's ``FrameBlock``s in file order and
streams ``Piece``s: the frames of one segment in time order with their times after the
segment's first frame [ns, whole microseconds as ``Timeline``], exactly the (segment, t_ns,
frame) that ``Timeline.frames`` yields, in the same order, with the same counters, segments
and errors on the ``Timeline`` it is given. The rules run compiled (``timescan.scan``); the
order is a stable sort by timestamp of the frames of a segment (what ``Timeline``'s
reordering window gives: a late frame is never earlier than one already let out). The frames
inside the window of the open segment wait for the next block (memory: the window, as
``Timeline``). An error comes after the pieces of the frames ``Timeline`` let out before it.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import numpy as np

from vecu.tools.cli.errors import UserError
from vecu.tools.replay import timescan as ts_
from vecu.tools.replay.frameblock import FrameBlock
from vecu.tools.replay.timeline import (
    MAX_BACKWARD_FRACTION,
    ORDER_CHECK_FRAMES,
    STILL_FRAMES,
    Segment,
    Timeline,
)


@dataclass
class Piece:
    """Frames of segment ``seg`` in time order, ``t_ns`` [ns] after its first frame."""

    seg: int
    t_ns: np.ndarray  # int64
    frames: FrameBlock


class BlockTimeline:
    """Runs ``timeline``'s rules on blocks (see the module docstring)."""

    def __init__(self, timeline: Timeline) -> None:
        self.tl = timeline
        self._st = ts_.new_state()
        self._pending: FrameBlock | None = None  # the open segment's frames in its window

    def pieces(self, blocks: Iterable[FrameBlock]) -> Iterator[Piece]:
        for block in blocks:
            yield from self._block(block)
        yield from self._flush_open()
        tl = self.tl
        tl._check_order(max(tl.frames_read, ORDER_CHECK_FRAMES), minimum=3)

    def _block(self, b: FrameBlock) -> Iterator[Piece]:
        tl, st = self.tl, self._st
        seg_of = np.full(b.n, -1, np.int64)
        events = np.zeros((b.n, 3))
        done, err, ne = ts_.scan(b.ts, b.file_index, st, seg_of, events, tl.max_gap_s,
                                 tl.reorder_s, STILL_FRAMES, ORDER_CHECK_FRAMES,
                                 MAX_BACKWARD_FRACTION, tl.strict is not None)  # fmt: skip
        self._counters()
        first_new = len(tl.segments)
        for i, reason, jump in events[:ne].tolist():
            i = int(i)
            tl.segments.append(Segment(len(tl.segments), ts_.REASONS[int(reason)],
                                       float(b.ts[i]), int(b.file_index[i]),
                                       jump_s=jump))  # fmt: skip
        yield from self._emit(b.take(slice(0, done)), seg_of[:done], first_new)
        if err != ts_.E_NONE:
            self._raise(err, b, done)

    def _counters(self) -> None:
        tl, st = self.tl, self._st
        tl.frames_read = int(st[ts_.S_READ])
        tl.nonfinite = int(st[ts_.S_NONFINITE])
        tl.reordered = int(st[ts_.S_REORDERED])
        tl.backward_jumps = int(st[ts_.S_BACKWARD])
        tl.gaps = int(st[ts_.S_GAPS])

    def _emit(self, b: FrameBlock, seg_of: np.ndarray, first_new: int) -> Iterator[Piece]:
        """Every segment before the last one whole, of the last the frames before its limit."""
        last = int(self._st[ts_.S_NSEG]) - 1
        if last < 0:
            return
        segs = np.unique(seg_of[seg_of >= 0]).tolist()
        if self._pending is not None and (not segs or segs[0] != first_new - 1):
            segs.insert(0, first_new - 1)  # the open segment, no new frame of it here
        for s in segs:
            mine = b.take(np.flatnonzero(seg_of == s))
            if s == first_new - 1 and self._pending is not None:
                mine = FrameBlock.concat([self._pending, mine])
                self._pending = None
            order = np.argsort(mine.ts, kind="stable")
            frames = mine.take(order)
            if s == last:
                cut = int(np.searchsorted(frames.ts, self._st[ts_.S_LIMIT], side="left"))
                self._pending = frames.take(slice(cut, frames.n)) if cut < frames.n else None
                frames = frames.take(slice(0, cut))
            if frames.n:
                yield self._piece(s, frames)

    def _flush_open(self) -> Iterator[Piece]:
        if self._pending is not None:
            frames, self._pending = self._pending, None
            yield self._piece(int(self._st[ts_.S_NSEG]) - 1, frames)

    def _piece(self, s: int, frames: FrameBlock) -> Piece:
        seg: Segment = self.tl.segments[s]
        if seg.frames == 0:  # the cycle grid starts at the segment's earliest frame
            seg.t0, seg.first_frame = float(frames.ts[0]), int(frames.file_index[0])
        seg.frames += frames.n
        seg.t_last = float(frames.ts[-1])
        t_ns = np.rint((frames.ts - seg.t0) * 1e6).astype(np.int64) * 1000
        return Piece(s, t_ns, frames)

    def _raise(self, err: int, b: FrameBlock, i: int) -> None:
        tl, st = self.tl, self._st
        ts, n = float(b.ts[i]), int(b.file_index[i])
        if err == ts_.E_STILL:
            still = int(st[ts_.S_STILL])
            raise UserError(
                f"{tl.label}: frames {n + 2 - still} to {n + 1} all have the "
                f"timestamp {ts:.6f} s: its time stands still (all zero?), there is "
                "no time to run cycles on; record it with timestamps"
            )
        if err == ts_.E_ORDER:
            tl._check_order(n + 1)
        if err == ts_.E_STRICT_NONFINITE:
            tl._refuse(f"frame {n + 1} has the timestamp {ts} (not a time)")
        reason = "non-finite" if st[ts_.S_BROKEN] else "gap" if ts > st[ts_.S_NEWEST] else "back"
        tl._refuse(tl._break(n, ts, float(st[ts_.S_NEWEST]), reason))

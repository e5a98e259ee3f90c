"""The offline replay loop on blocks of frames: numpy per block, the cycles compiled.

``BatchLoop(replayer, streams, channel_names).run(blocks)`` does what ``Replayer``'s loop over
single frames does (``runner``), on ``FrameBlock``s: the senders' phases from the log's
first ``phase.LOOKAHEAD`` frames, the timeline (``blocktime``: segments, time order), each
frame's cycle k (the cycle ending after it), the IDs seen, what each input stream saw, and
the cycles, run by ``feed`` into the replayer's block of output rows (flushed by the
replayer when full: the same rows in the same blocks). Our own log: the frames that are not
the ECU's outputs. Another car's: the frames of the mapped messages (the right channel,
neither error nor remote frames: ``ForeignConverter.accept``'s rules), decoded in the cycle
kernel. The frames of the segment's latest cycle wait for the next piece (it may go on
there); at a segment's end its last cycle runs and the ECU is re-initialised.
"""

from __future__ import annotations

import itertools
import math
from collections import Counter
from collections.abc import Iterable, Iterator
from typing import TYPE_CHECKING

import numpy as np

from vecu.ecu.com.crc import CRC8_TABLE
from vecu.ecu.runtime.clock import ECU_CYCLE_NS
from vecu.tools.replay import feed
from vecu.tools.replay.blocktime import BlockTimeline, Piece
from vecu.tools.replay.frameblock import ERROR, EXTENDED, REMOTE, FrameBlock
from vecu.tools.replay.phase import LOOKAHEAD, phase_of_block
from vecu.tools.replay.timeline import Timeline

if TYPE_CHECKING:
    from vecu.tools.mapping.convert import Stream
    from vecu.tools.replay.runner import Replayer

P = ECU_CYCLE_NS


class BatchLoop:
    """One offline replay of ``rep`` on blocks (see the module docstring)."""

    def __init__(self, rep: Replayer, streams: list[Stream], channel_names: list[str]) -> None:
        self.rep, self.streams, self.names = rep, streams, channel_names
        self.conv = rep.converter
        self.ids: Counter = Counter()
        self.tally = np.zeros(feed.N_TALLY, np.int64)
        self._out_ids = np.array(sorted(rep._out_ids), np.int64)
        rows = rep._vals.shape[0]
        self._valid = np.zeros(rows, np.int64)
        sig = rep._sig_slots
        self._sig_slots = np.asarray(sig if sig is not None else [], np.intp)
        self._seg = -1
        self._k_next = self._k_last = 0
        self._clear_wait()
        if self.conv is not None:
            self.tables = self.conv.tables()
            n_src = self.tables.src.shape[0]
            self._held = np.full(n_src, np.nan)
            self._fresh = np.zeros(n_src, np.bool_)
            self._scratch = np.zeros(1, np.uint64)
            return
        truth = rep.truth
        if truth is not None:
            tc = truth.codec
            lay = tc.layout
            self._truth = (lay.id_to_msg, lay.msg_i, lay.sig_i, lay.sig_f, tc.values, tc.rx)
            self._t_slots = truth.slots()
        else:  # no truth codec: nothing is decoded (no ID is below 0)
            rx = rep.ecu.inputs.rx
            self._truth = (np.zeros(0, np.int64), np.zeros((0, 7), np.int64),
                           np.zeros((0, 8), np.int64), np.zeros((0, 2)), np.zeros(0),
                           np.zeros((0, rx.shape[1]), rx.dtype))  # fmt: skip
            self._t_slots = np.zeros(0, np.intp)
        self._t_rows = np.zeros((rows, self._t_slots.size))

    def _clear_wait(self) -> None:
        self._wait: FrameBlock | None = None  # frames of the cycles not run yet
        self._wait_k = np.zeros(0, np.int64)  # their cycles
        self._wait_s = np.zeros(0, np.int64)  # their streams (another car's log)

    # --- the stream ----------------------------------------------------------------------
    def run(self, blocks: Iterable[FrameBlock]) -> tuple[Timeline, float]:
        """Replay every block; (the timeline, the first segment's t0 [s] or NaN)."""
        rep = self.rep
        blocks = iter(blocks)
        if rep.align:  # the log's start read ahead (bounded) for the senders' phases
            head: list[FrameBlock] = []
            while sum(b.n for b in head) < LOOKAHEAD:
                b = next(blocks, None)
                if b is None:
                    break
                head.append(b)
            first = FrameBlock.concat(head).take(slice(0, LOOKAHEAD)) if head else None
            keys = [((s.frame_id, s.extended), s.message, s.channel) for s in self.streams]
            rep.phase = phase_of_block(first or FrameBlock.empty(0), keys, self.names)
            blocks = itertools.chain(head, blocks)
        tl = Timeline(rep.max_gap_s, rep.reorder_s, label=rep.label)
        self.tl, t0 = tl, math.nan
        for piece in BlockTimeline(tl).pieces(self._until_stopped(blocks)):
            if piece.seg != self._seg:
                if self._seg >= 0:
                    self._end_segment()
                self._start_segment(piece.seg)
                if math.isnan(t0):
                    t0 = tl.segments[0].t0
            self._piece(piece)
            if rep.stopped:
                break
        if self._seg >= 0:
            self._end_segment()
        return tl, t0

    def _until_stopped(self, blocks: Iterable[FrameBlock]) -> Iterator[FrameBlock]:
        for b in blocks:
            if self.rep.stopped:
                return
            yield b

    def _start_segment(self, seg: int) -> None:
        rep, tl = self.rep, self.tl
        self._seg = seg
        rep._seg_start = rep.cycles
        s = tl.segments[seg]
        rep._seg, rep._t_off, rep._seg_t0 = seg, s.t0 - tl.segments[0].t0, s.t0
        self._off = rep.phase.offset_ns(s.t0)
        self._t_cov = rep.cycles * P * 1e-9  # replayed log time before this segment
        self._k_next = self._k_last = 0
        self._clear_wait()

    def _end_segment(self) -> None:
        if not self.rep.stopped:
            self._run_cycles(self._k_last + 1)
        if self.conv is not None:
            self.conv.reset()
            self._held[:] = np.nan
        self.rep.segment_done(self.tl, self._seg)

    def _piece(self, p: Piece) -> None:
        f = p.frames
        off = self._off
        k = np.where(p.t_ns > off, -(-(p.t_ns - off) // P), 0)
        ext = (f.flags & EXTENDED) != 0
        self._count_ids(f.fid, ext)
        t = self._t_cov + p.t_ns * 1e-9  # [s] replayed log time (what the streams saw)
        if self.conv is None:
            keep, stream = self._keep_own(f, ext, t), None
        else:
            keep, stream = self._keep_foreign(f, ext, t)
        self._k_last = int(k[-1])
        mine = f.take(keep)
        if self._wait is not None:
            mine = FrameBlock.concat([self._wait, mine])
        self._wait = mine
        self._wait_k = np.concatenate([self._wait_k, k[keep]])
        if stream is not None:
            self._wait_s = np.concatenate([self._wait_s, stream])
        self._run_cycles(self._k_last)

    def _count_ids(self, fid: np.ndarray, ext: np.ndarray) -> None:
        key = fid * 2 + ext
        uniq, first, counts = np.unique(key, return_index=True, return_counts=True)
        for i in np.argsort(first, kind="stable").tolist():  # first seen first (Counter order)
            self.ids[(int(uniq[i]) >> 1, bool(uniq[i] & 1))] += int(counts[i])

    def _keep_own(self, f: FrameBlock, ext: np.ndarray, t: np.ndarray) -> np.ndarray:
        """The frames of an own log fed to the ECU (all but its own outputs); streams seen."""
        group = ext | ~np.isin(f.fid, self._out_ids)
        for s in self.streams:
            s.seen_many(t[group & ~ext & (f.fid == s.frame_id)])
        return np.flatnonzero(group)

    def _keep_foreign(
        self, f: FrameBlock, ext: np.ndarray, t: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(frames of a mapped stream, their streams): streams seen, other channels counted."""
        conv = self.conv
        stream = np.full(f.n, -1, np.int64)
        usable = (f.flags & (ERROR | REMOTE)) == 0
        for (fid, x), chans in conv._by_id.items():
            where = np.flatnonzero(usable & (f.fid == fid) & (ext == x))
            if where.size == 0:
                continue
            uniq, first = np.unique(f.chan[where], return_index=True)
            for ci in uniq[np.argsort(first, kind="stable")].tolist():  # in order of arrival
                on = where[f.chan[where] == ci]
                si = conv.channel_stream((fid, x), chans, self.names[ci], on.size)
                if si is not None:
                    stream[on] = si
        for si, s in enumerate(self.streams):
            s.seen_many(t[stream == si])
        keep = np.flatnonzero(stream >= 0)
        return keep, stream[keep]

    # --- the cycles ----------------------------------------------------------------------
    def _run_cycles(self, k_end: int) -> None:
        """Cycles ``_k_next .. k_end - 1`` on the waiting frames, a block of rows at a time."""
        rep, w, wk = self.rep, self._wait, self._wait_k
        if w is None:
            return
        data = w.data.reshape(-1)
        while self._k_next < k_end and not rep.stopped:
            k0, n = self._k_next, k_end - self._k_next
            starts = np.searchsorted(wk, np.arange(k0, k0 + n + 1), side="left")
            r0 = rep._n
            before = self.tally.copy()
            if self.conv is None:
                done = self._own(k0, n, starts, w, data, r0)
            else:
                done = self._foreign(k0, n, starts, w, data, r0)
            d = self.tally - before
            rep.ecu.stage.fd_frames += int(d[feed.T_FD])
            rep.ecu.stage.overflows += int(d[feed.T_OVERFLOW])
            rep.fed += int(d[feed.T_FED])
            if self.conv is not None:
                self.conv.frames_used += int(d[feed.T_USED])
                self.conv.frames_undecodable += int(d[feed.T_UNDECODABLE])
            self._k_next += done
            rep.rows_done(k0, done, self._valid[r0 : r0 + done])
            if rep._stop():
                rep.stopped = True
        cut = int(np.searchsorted(wk, self._k_next, side="left"))
        if cut:
            self._wait, self._wait_k = w.take(slice(cut, w.n)), wk[cut:]
            if self.conv is not None:
                self._wait_s = self._wait_s[cut:]

    def _own(self, k0: int, n: int, starts: np.ndarray, w: FrameBlock, data: np.ndarray,
             r0: int) -> int:  # fmt: skip
        rep = self.rep
        ecu = rep.ecu
        before = self.tally[feed.T_TRUTH]
        done = feed.own_cycles(k0, n, starts, w.fid, w.flags, w.length, data, ecu.arrays,
                               ecu.stage.capacity, r0, rep._vals, rep._tx, rep._in, rep._sig,
                               self._valid, rep._in_slots, self._sig_slots, *self._truth,
                               CRC8_TABLE, self._t_slots, self._t_rows,
                               self.tally)  # fmt: skip
        if rep.truth is not None:
            rep.truth.rows(self._t_rows[r0 : r0 + done], int(self.tally[feed.T_TRUTH] - before))
        return done

    def _foreign(self, k0: int, n: int, starts: np.ndarray, w: FrameBlock, data: np.ndarray,
                 r0: int) -> int:  # fmt: skip
        rep, tb = self.rep, self.tables
        ecu, codec = rep.ecu, self.conv.codec
        f64, f32 = self._scratch.view(np.float64), self._scratch.view(np.float32)
        return feed.foreign_cycles(k0, n, starts, self._wait_s, w.length, data, tb.src, tb.sff,
                                   tb.ft, tb.ff, self._held, self._fresh,
                                   len(self.conv.mapping.inputs), tb.msgs, tb.slots,
                                   codec.tx_counter, codec.saturations, ecu.arrays, r0,
                                   rep._vals, rep._tx, rep._in, rep._sig, self._valid,
                                   rep._in_slots, self._sig_slots, rep._refs, self._scratch,
                                   f64, f32, self.tally)  # fmt: skip

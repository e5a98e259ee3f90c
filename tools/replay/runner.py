"""The replay loop: the ECU stepped every 10 ms of log time on a recorded log's frames.

    frames (streamed) -> timeline (segments, order) -> cycles -> [convert] -> stage
        -> ECU compute -> outputs (writer) and estimates (sink), in blocks

The log is read once, as a stream: memory is bounded whatever its length (a chunk of
frames and a block of ``block_cycles`` output rows at a time). Cycle k of a segment runs at
t_k = k P after the segment's first frame (P = 10 ms) and takes the frames with
t_(k-1) + o < t <= t_k + o, o the offset that puts the boundaries between the senders'
bursts (``phase``: found on the log's first frames, read ahead; o = 0 with ``align`` off,
as ``cycles`` groups them). The cycle's input frames are staged into the ECU's
receive stage exactly as ``ObserverEcu.drain`` would stage them from a bus (same order,
receive time t_k), then ``ObserverEcu.compute(t_k)`` validates, observes and encodes. The
ECU's frames are stamped t_k (log time) and handed to the writer; in real time they are also
sent on the bus (``ObserverEcu.transmit``). Frames carrying the ECU's own output IDs in the
log are the recorded outputs of the run that made the log: they are not fed back. The
cycle-time measurement is not published (``publish_timing`` off), so a lockstep run's log
replays bit for bit. At each new segment (``timeline``) the ECU is re-initialised
(``ObserverEcu.reset``) and its counters carried over (``counters.merge``).

The only calls into the ECU are ``stage.put``/``clear``, ``compute``, ``transmit``, ``reset``,
``counters`` and the output values/bytes: the boundary the rest of replay relies on.

Offline without the inputs logged, the same loop runs on blocks of frames (``batch``: the
log read as arrays, ``logsource``; the timeline's rules on blocks, ``blocktime``; the cycles
compiled, ``feed``: the ECU's staged frames and its compiled cycle as ``compute`` runs it),
and gives the same rows, counters and files (``tests/replay/test_batch_loop.py``); in real
time (``--realtime``) and with ``--with-inputs`` (the input frames in the ECU's log), frame
by frame as above. The block of output rows and its writing: ``rows``.
"""

from __future__ import annotations

import itertools
import math
import time
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import can
import numpy as np

from vecu.ecu.runtime import slots as rs
from vecu.ecu.runtime.clock import ECU_CYCLE_NS, RateKeeper
from vecu.ecu.runtime.ecu import ObserverEcu
from vecu.ecu.runtime.iomap import I_AX, I_AY, I_WS, I_YAW
from vecu.tools.mapping.convert import ForeignConverter, Stream
from vecu.tools.replay import counters as cnt
from vecu.tools.replay.columns import EST_KEYS, quality_slots
from vecu.tools.replay.consistency import Consistency
from vecu.tools.replay.frameblock import Channels, FrameBlock, message_blocks
from vecu.tools.replay.phase import LOOKAHEAD, CyclePhase, phase_of
from vecu.tools.replay.rows import OutputRows
from vecu.tools.replay.sinks import MemorySink
from vecu.tools.replay.timeline import DEFAULT_MAX_GAP_S, DEFAULT_REORDER_S, Timeline
from vecu.tools.rig.run_recorder import ESTIMATES, sigma_slots

P = ECU_CYCLE_NS


@dataclass
class ReplayResult:
    t: np.ndarray  # [s] cycle times after the log's first frame (empty with a file sink)
    t0: float  # [s] timestamp of the log's first frame
    est: dict[str, np.ndarray]  # sent estimates (NaN = sent invalid), EST_KEYS
    valid: np.ndarray  # 1 where the dependent estimates were sent valid
    quality: dict[str, np.ndarray] = field(default_factory=dict)  # EST_KEYS: 0/1/2 per cycle
    refs: dict[str, np.ndarray] = field(default_factory=dict)  # mapping references
    segment: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    cycles: int = 0
    valid_cycles: int = 0
    duration_s: float = 0.0  # [s] log time covered by the cycles run
    frames_in: int = 0
    frames_fed: int = 0
    frames_out: int = 0
    counters: dict = field(default_factory=dict)
    wall_s: float = 0.0
    realtime: dict = field(default_factory=dict)
    timeline: Timeline | None = None
    streams: list[Stream] = field(default_factory=list)  # what was seen of each input
    ids_seen: Counter = field(default_factory=Counter)  # (frame ID, extended) -> frames
    stopped: bool = False


class _Staged:
    """A reusable frame-like object for ``RxStage.put`` (no ``can.Message`` per input)."""

    __slots__ = ("arbitration_id", "data")
    is_error_frame = is_extended_id = is_remote_frame = is_fd = False

    def __init__(self) -> None:
        self.arbitration_id, self.data = 0, b""


class Replayer(OutputRows):
    """Replays a stream of frames through an ECU (``bus`` only for real-time output)."""

    def __init__(
        self,
        ecu: ObserverEcu,
        converter: ForeignConverter | None = None,
        writer: can.Listener | None = None,
        log_inputs: bool = False,
        channel: str = "vcan0",
        max_gap_s: float = DEFAULT_MAX_GAP_S,
        reorder_s: float = DEFAULT_REORDER_S,
        block_cycles: int = 2048,
        sink=None,
        truth=None,
        label: str = "the log",
        align: bool = True,
    ) -> None:
        self.ecu, self.converter, self.writer = ecu, converter, writer
        self.label = label  # names the log in an error ("the log PATH")
        self.log_inputs, self.channel = log_inputs, channel
        self.max_gap_s, self.reorder_s = max_gap_s, reorder_s
        self.block_cycles = block_cycles
        self.sink = sink
        self.truth = truth  # a ``truth.TruthScore`` (own logs): the log's truth per cycle
        self.align = align  # cycles placed between the senders' bursts (``phase``)
        self.phase = CyclePhase(None, asked=not align)
        self.ecu.publish_timing = False
        self._out_ids = {int(f) for f in ecu.outputs.frame_id}
        o = ecu.outputs
        self._slots = np.array([o.signal_slot(*ESTIMATES[k]) for k in ESTIMATES])
        self._yaw = (
            o.signal_slot("EST_VEHICLE_ANGLES", "YAW_ANGLE"),
            o.signal_slot("EST_VEHICLE_ANGLES", "YAW_TURNS"),
        )
        self._q = quality_slots(EST_KEYS, ecu.io)  # EST_QUALITY: the code of each estimate
        # the inputs as decoded (consistency.INPUTS), and the physics they hold the estimates to
        io = ecu.io
        self._in_slots = np.array([*(io[I_WS + k] for k in range(4)), io[I_AX], io[I_AY],
                                   io[I_YAW]], np.intp)  # fmt: skip
        self.ref_names = list(converter.mapping.reference) if converter else []
        self.consistency = Consistency(ecu.params, EST_KEYS, self.ref_names)
        # the ekf's stated 1-sigma of each estimate (``ecu.observer.sigma``), per cycle
        self._sig_slots = sigma_slots(ecu)

    # --- the loop ---------------------------------------------------------------------------
    def run(
        self,
        frames: Iterable[can.Message] | Iterable[FrameBlock],
        realtime: bool = False,
        should_stop: Callable[[], bool] | None = None,
    ) -> ReplayResult:
        """Replay ``frames``: ``can.Message``-likes, or a block source (``blocks()`` and
        ``channels``: ``tools.replay.logsource``). Offline without ``log_inputs`` the loop
        runs on blocks (``batch``); in real time or with the inputs logged, frame by frame."""
        ecu, conv = self.ecu, self.converter
        sink = self.sink if self.sink is not None else MemorySink(self.ref_names)
        self._sink, self._realtime = sink, realtime
        self._stop = should_stop or (lambda: False)
        self._keeper = RateKeeper(ECU_CYCLE_NS) if realtime else None
        self._alloc_block()
        self.fed = self.out = self.cycles = self.valid_cycles = 0
        self._total: dict | None = None
        self._staged = _Staged()
        streams = conv.streams if conv else self._own_streams()
        self.stopped = False
        wall0 = time.perf_counter()
        if realtime or self.log_inputs:
            if hasattr(frames, "blocks"):
                frames = frames.messages()
            tl, ids, t0 = self._run_frames(frames, streams)
        else:
            from vecu.tools.replay.batch import BatchLoop

            if hasattr(frames, "blocks"):
                channels, blocks = frames.channels, frames.blocks()
            else:
                channels = Channels()
                blocks = message_blocks(frames, channels)
            loop = BatchLoop(self, streams, channels.names)
            tl, t0 = loop.run(blocks)
            ids = loop.ids
        self._flush()
        res = sink.result() if hasattr(sink, "result") else {}
        return ReplayResult(
            t=res.get("t", np.zeros(0)),
            t0=0.0 if math.isnan(t0) else t0,
            est=res.get("est", {k: np.zeros(0) for k in EST_KEYS}),
            valid=res.get("valid", np.zeros(0, np.int8)),
            quality=res.get("quality", {}),
            refs=res.get("refs", {}),
            segment=res.get("segment", np.zeros(0, np.int64)),
            cycles=self.cycles,
            valid_cycles=self.valid_cycles,
            duration_s=sum(s.cycles for s in tl.segments) * P * 1e-9,
            frames_in=tl.frames_read,
            frames_fed=self.fed,
            frames_out=self.out,
            counters=self._total if self._total is not None else ecu.counters(),
            wall_s=time.perf_counter() - wall0,
            realtime=self._keeper.summary() if self._keeper else {},
            timeline=tl,
            streams=streams,
            ids_seen=ids,
            stopped=self.stopped,
        )

    def _run_frames(self, frames: Iterable[can.Message], streams: list[Stream]):
        """The loop frame by frame: (timeline, IDs seen, the first segment's t0 [s])."""
        conv = self.converter
        own_idx = {(s.frame_id, False): i for i, s in enumerate(streams)} if not conv else {}
        frames = iter(frames)
        if self.align:  # the log's start read ahead (bounded) for the senders' phases
            head = list(itertools.islice(frames, LOOKAHEAD))
            keys = [((s.frame_id, s.extended), s.message, s.channel) for s in streams]
            self.phase = phase_of(head, keys)
            frames = itertools.chain(head, frames)
        off = 0
        tl = Timeline(self.max_gap_s, self.reorder_s, label=self.label)
        ids: Counter = Counter()
        chunk = 1 if self._realtime else self.block_cycles
        seg_cur, t_off, t_cov, t0 = -1, 0.0, 0.0, math.nan
        k_cur, group = 0, []
        for seg, t_ns, msg in tl.frames(frames):
            if seg != seg_cur:
                if seg_cur >= 0:
                    self._end_segment(tl, seg_cur, k_cur, group)
                    group = []
                seg_cur, k_cur = seg, 0
                self._seg_start = self.cycles
                if math.isnan(t0):
                    t0 = tl.segments[0].t0
                t_off = tl.segments[seg].t0 - t0
                self._seg, self._t_off, self._seg_t0 = seg, t_off, tl.segments[seg].t0
                off = self.phase.offset_ns(tl.segments[seg].t0)
                t_cov = self.cycles * P * 1e-9  # replayed log time before this segment
            key = (msg.arbitration_id, msg.is_extended_id)
            ids[key] += 1
            k = -(-(t_ns - off) // P) if t_ns > off else 0  # the cycle ending after it
            if conv is not None:
                if k >= conv.k_next + chunk:
                    self._run_block(k)
                conv.accept(msg, k, t_cov + t_ns * 1e-9)
                k_cur = k
            else:
                if k > k_cur:
                    self._own_cycle(k_cur, group)
                    group = []
                    for kk in range(k_cur + 1, k):
                        if self.stopped:
                            break
                        self._own_cycle(kk, group)
                    k_cur = k
                if msg.is_extended_id or msg.arbitration_id not in self._out_ids:
                    si = own_idx.get(key)
                    if si is not None:
                        streams[si].seen(t_cov + t_ns * 1e-9)
                    group.append(msg)
            if self.stopped or self._stop():
                self.stopped = True
                break
        if seg_cur >= 0:
            self._end_segment(tl, seg_cur, k_cur, group)
        return tl, ids, t0

    def _own_streams(self) -> list[Stream]:
        i = self.ecu.inputs
        return [Stream(int(i.frame_id[m]), False, None, name)
                for m, name in enumerate(i.message_names)]  # fmt: skip

    def _end_segment(self, tl: Timeline, seg: int, k_last: int, group: list) -> None:
        """Run the segment's last cycles, then re-initialise the ECU for the next one."""
        if self.converter is not None:
            if not self.stopped:
                self._run_block(k_last + 1)
            self.converter.reset()
        elif not self.stopped:
            self._own_cycle(k_last, group)
        self.segment_done(tl, seg)

    def segment_done(self, tl: Timeline, seg: int) -> None:
        """A segment's cycles all run: its count, the counters kept, the ECU re-initialised."""
        tl.segments[seg].cycles = self.cycles - self._seg_start
        self._total = cnt.merge(self._total, self.ecu.counters())
        self.ecu.reset()

    # --- one cycle ------------------------------------------------------------------------------
    def _pace(self) -> None:
        if self._keeper is not None:
            if self.cycles and self._keeper.wait():
                self.ecu.c[rs.C_DEADLINE_MISSES] += 1
            if self._stop():
                self.stopped = True

    def _own_cycle(self, k: int, group: list[can.Message]) -> None:
        self._pace()
        ecu, t_ns = self.ecu, k * P
        st, c = ecu.stage, ecu.c
        st.clear()
        for msg in group:
            if not st.put(msg, t_ns):
                c[rs.C_STAGE_OVERFLOW] += 1
                break
        c[rs.C_ERROR_FRAMES] += st.error_frames
        st.error_frames = 0
        ecu.compute(t_ns)
        self.fed += len(group)
        if self.truth is not None:
            self.truth.cycle(group)
        self._after(k, group)

    def _run_block(self, k_end: int) -> None:
        conv, ecu = self.converter, self.ecu
        block = conv.take(k_end)
        st, staged = ecu.stage, self._staged
        ref_rows = [block.refs[n] for n in self.ref_names]
        for j in range(block.n):
            if self.stopped:
                return
            self._pace()
            k = block.k0 + j
            t_ns = k * P
            st.clear()
            frames = conv.encode_cycle(block, j)
            for fid, data in frames:
                staged.arbitration_id, staged.data = fid, data
                st.put(staged, t_ns)
            ecu.compute(t_ns)
            self.fed += len(frames)
            fed = None
            if self.log_inputs or self._realtime:
                fed = [self._message(fid, bytes(data), t_ns) for fid, data in frames]
            self._after(k, fed, [r[j] for r in ref_rows])

    def _message(self, fid: int, data: bytes, t_ns: int) -> can.Message:
        return can.Message(timestamp=self._seg_t0 + t_ns * 1e-9, arbitration_id=fid,
                           is_extended_id=False, data=data, channel=self.channel)  # fmt: skip

    def _after(self, k: int, fed, refs=()) -> None:
        """Record the cycle's outputs; in real time send the inputs and the ECU's frames."""
        ecu = self.ecu
        if self._realtime and ecu.bus is not None:
            for msg in fed or ():
                try:
                    ecu.bus.send(msg, 0.0)
                except (can.CanError, OSError):
                    ecu.c[rs.C_TX_ERRORS] += 1
            ecu.transmit()
        i = self._n
        self._meta[i] = (self._t_off + k * P * 1e-9, self._seg, ecu.c[rs.C_OUTPUTS_VALID],
                         self._seg_t0 + k * P * 1e-9)  # fmt: skip
        self._vals[i] = ecu.outputs.values
        np.take(ecu.inputs.values, self._in_slots, out=self._in[i])
        if self._sig_slots is not None:
            np.take(ecu.y, self._sig_slots, out=self._sig[i])
        self._tx[i] = ecu.tx_bytes
        if refs:
            self._refs[i] = refs
        if self.log_inputs and fed:
            self._fed_log.extend(fed)
        self._n = i + 1
        self.cycles += 1
        if self._n == self._vals.shape[0]:
            self._flush()

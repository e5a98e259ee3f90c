"""Another car's frames -> the ECU's input frames (our DBC, fresh E2E counters), in batches.

``ForeignConverter.accept(msg, k, t)`` keeps a frame of a mapped message (the right
channel, not an error or remote frame) in a chunk: its cycle ``k``, its bytes, its length;
every other frame costs one dictionary look-up. ``take(k_end)`` decodes the chunk's frames
of cycles before ``k_end`` in one vectorised pass per mapped signal (``decode.SignalField``;
no cantools call per frame), converts them (``entry.Source``: sums, scale, offset, sign,
unit) and returns a ``Block``: for each cycle, the held value of every observer input and
reference (the latest frame's value at or before the cycle) and which of our four input
messages to send. ``encode_cycle(block, j)`` encodes those with our ``Codec`` (quantised,
E2E header with its own counter), qualities 0 (OK).

A message is sent in a cycle when one of its inputs got a frame in that cycle and every one
of its inputs has a value (no made-up zeros at the start of a log). Frames shorter than the
bytes a mapped signal needs are counted (``frames_undecodable``) and skipped. Wheel speeds
are sent as magnitudes: our wheel-speed signals are unsigned, as a passive ABS sensor is.
A mapped message that arrives on two channels of the log while the mapping names none is
a ``UserError``: two buses' frames would be mixed into one input.
"""

from __future__ import annotations

import math
from array import array
from dataclasses import dataclass

import can
import numpy as np

from vecu.ecu.com.codec import Codec
from vecu.tools.cli.errors import UserError
from vecu.tools.mapping.decode import SignalField, field_table, words
from vecu.tools.mapping.entry import Source
from vecu.tools.mapping.file import Mapping

# our input message -> (observer inputs it carries, signal of each), quality signals set to 0
OUR_MESSAGES = {
    "WHEEL_SPEED_FRONT": (("ws_fl", "WS_FL"), ("ws_fr", "WS_FR")),
    "WHEEL_SPEED_REAR": (("ws_rl", "WS_RL"), ("ws_rr", "WS_RR")),
    "IMU_ACCEL_YAW": (("ax", "AX"), ("ay", "AY"), ("yaw_rate", "YAW_RATE")),
    "STEERING_ANGLE": (("swa", "SWA"),),
}
QUALITY = {
    "WHEEL_SPEED_FRONT": ("WS_FL_QUALITY", "WS_FR_QUALITY"),
    "WHEEL_SPEED_REAR": ("WS_RL_QUALITY", "WS_RR_QUALITY"),
    "IMU_ACCEL_YAW": ("IMU_QUALITY",),
    "STEERING_ANGLE": ("SAS_QUALITY",),
}


@dataclass
class Stream:
    """One (frame ID, channel) the mapping reads, with what was seen of it."""

    frame_id: int
    extended: bool
    channel: str | None  # None: any channel
    message: str
    frames: int = 0
    first_t: float = math.nan  # [s] of replayed log time (segments end to end, no gaps)
    last_t: float = math.nan
    max_gap_s: float = 0.0

    @property
    def label(self) -> str:
        ch = f" on {self.channel}" if self.channel is not None else ""
        return f"{self.message} (0x{self.frame_id:X}{ch})"

    def seen(self, t: float) -> None:
        """Count a frame at replayed log time ``t`` [s]: first and last time, longest gap."""
        if self.frames:
            gap = t - self.last_t
            if gap > self.max_gap_s:
                self.max_gap_s = gap
        else:
            self.first_t = t
        self.frames += 1
        self.last_t = t

    def seen_many(self, t: np.ndarray) -> None:
        """``seen`` of each time of ``t`` [s] in turn (one pass of numpy)."""
        if t.size == 0:
            return
        gaps = np.diff(t)
        if self.frames:
            gaps = np.append(t[0] - self.last_t, gaps)
        else:
            self.first_t = float(t[0])
        if gaps.size:
            self.max_gap_s = max(self.max_gap_s, float(gaps.max()))
        self.frames += int(t.size)
        self.last_t = float(t[-1])


@dataclass
class Block:
    """Cycles k0 .. k0 + n - 1 of the current segment, decoded."""

    k0: int
    n: int
    values: list[list[float]]  # [input][cycle] held value (observer units), INPUTS order
    send: list[list[bool]]  # [our message][cycle]
    refs: dict[str, np.ndarray]  # reference -> held value per cycle


@dataclass
class ForeignTables:
    """``ForeignConverter.tables()``: the rows ``tools.replay.feed.foreign_cycles`` reads."""

    src: np.ndarray  # int64 [source, 4]: stream, bytes needed, first field, fields
    sff: np.ndarray  # float64 [source, 2]: factor, bias (``entry.Source``)
    ft: np.ndarray  # int64 [field, 5] (``decode.field_table``)
    ff: np.ndarray  # float64 [field, 2]: scale, offset
    msgs: np.ndarray  # int64 [message, 6]: codec index, ID, first slot, slots, first q, qs
    slots: np.ndarray  # int64 [row, 3]: input, codec slot, wheel (sent as a magnitude)


class ForeignConverter:
    """Converts a foreign car's traffic into our input frames, chunk by chunk."""

    def __init__(self, mapping: Mapping, db, inputs: Codec) -> None:
        self.mapping, self.db, self.codec = mapping, db, inputs
        self.input_names = list(mapping.inputs)
        self.streams: list[Stream] = []
        self._by_id: dict[tuple[int, bool], dict[str | None, int]] = {}
        self._seen_channel: dict[tuple[int, bool], str] = {}
        self.other_channel: dict[str, int] = {}  # message label -> frames of other channels
        self._sources: list[tuple[Source, int, list[SignalField], int]] = []
        for src in (*mapping.inputs.values(), *mapping.reference.values()):
            si = self._stream(src)
            msg = db.get_message_by_name(src.message)
            fields = [SignalField.from_cantools(msg.get_signal_by_name(n)) for n in src.signals]
            self._sources.append((src, si, fields, max(f.nbytes for f in fields)))
        self._n_inputs = len(mapping.inputs)
        self._msgs = []
        for name, pairs in OUR_MESSAGES.items():
            mi = inputs.message_index(name)
            slots = [
                (self.input_names.index(inp), inputs.signal_slot(name, sig), inp.startswith("ws_"))
                for inp, sig in pairs
            ]
            q = [inputs.signal_slot(name, sig) for sig in QUALITY[name]]
            self._msgs.append((mi, int(inputs.frame_id[mi]), slots, q))
        self.frames_used = 0
        self.frames_undecodable = 0
        self.reset()

    def tables(self) -> ForeignTables:
        """The sources and our messages as the arrays ``tools.replay.feed`` reads."""
        fields = [f for _src, _si, fs, _nb in self._sources for f in fs]
        ft, ff = field_table(fields)
        src, sff, k = [], [], 0
        for s, si, fs, nbytes in self._sources:
            src.append((si, nbytes, k, len(fs)))
            sff.append((s.factor, s.bias))
            k += len(fs)
        msgs, slots = [], []
        for mi, fid, pairs, q in self._msgs:
            first = len(slots)
            slots += [(ii, slot, int(wheel)) for ii, slot, wheel in pairs]
            slots += [(0, slot, 0) for slot in q]
            msgs.append((mi, fid, first, len(pairs), first + len(pairs), len(q)))
        return ForeignTables(np.array(src, np.int64).reshape(-1, 4),
                             np.array(sff, np.float64).reshape(-1, 2), ft, ff,
                             np.array(msgs, np.int64).reshape(-1, 6),
                             np.array(slots, np.int64).reshape(-1, 3))  # fmt: skip

    def _stream(self, src: Source) -> int:
        chans = self._by_id.setdefault((src.frame_id, src.extended), {})
        if src.channel not in chans:
            chans[src.channel] = len(self.streams)
            self.streams.append(Stream(src.frame_id, src.extended, src.channel, src.message))
        return chans[src.channel]

    def stream_index(self, key: tuple[int, bool], channel: str | None) -> int:
        return self._by_id[key][channel]

    def reset(self) -> None:
        """A new segment: nothing held, an empty chunk, cycles from 0."""
        self._held = [math.nan] * (self._n_inputs + len(self.mapping.reference))
        self._ck, self._sk, self._len = array("q"), array("q"), array("B")
        self._data = bytearray()
        self.k_next = 0

    @property
    def chunk_frames(self) -> int:
        return len(self._ck)

    def channel_stream(self, key: tuple[int, bool], chans: dict, ch: str, n: int) -> int | None:
        """The stream of ``n`` frames of ``key`` (mapped on ``chans``: channel -> stream, None
        for any channel) on channel ``ch``; None for another channel's (counted). A message
        mapped for any channel must stay on the first it arrives on."""
        si = chans.get(ch)
        if si is not None:
            return si
        si = chans.get(None)
        if si is None:
            label = self.streams[next(iter(chans.values()))].message
            self.other_channel[label] = self.other_channel.get(label, 0) + n
            return None
        first = self._seen_channel.setdefault(key, ch)
        if first != ch:
            s = self.streams[si]
            raise UserError(
                f"message {s.message} (0x{s.frame_id:X}) arrives on channels {first} and "
                f'{ch} of the log; add channel = "{first}" to the mapping (its top level or '
                "the entry) to read one bus"
            )
        return si

    def accept(self, msg: can.Message, k: int, t: float) -> None:
        """Keep ``msg`` (cycle ``k``, ``t`` [s] of replayed log time) if it is mapped."""
        key = (msg.arbitration_id, msg.is_extended_id)
        chans = self._by_id.get(key)
        if chans is None or msg.is_error_frame or msg.is_remote_frame:
            return
        si = self.channel_stream(key, chans, str(msg.channel), 1)
        if si is None:
            return
        self.streams[si].seen(t)
        data = msg.data
        n = len(data)
        self._ck.append(k)
        self._sk.append(si)
        self._len.append(min(n, 8))
        if n >= 8:
            self._data += data[:8]
        else:
            self._data += data
            self._data += bytes(8 - n)

    def take(self, k_end: int) -> Block:
        """Decode and hold the chunk's cycles ``k_next`` .. ``k_end - 1``."""
        k0, n = self.k_next, k_end - self.k_next
        ck = np.frombuffer(self._ck, dtype=np.int64) if len(self._ck) else np.zeros(0, np.int64)
        split = int(np.searchsorted(ck, k_end, side="left"))
        sk = np.frombuffer(self._sk, dtype=np.int64)[:split] if split else np.zeros(0, np.int64)
        lens = np.frombuffer(self._len, dtype=np.uint8)[:split]
        rows = np.frombuffer(self._data, dtype=np.uint8)[: 8 * split].reshape(-1, 8)
        le, be = words(rows)
        ck_now = ck[:split]
        n_in = self._n_inputs
        fresh = np.zeros((n_in, max(n, 0)), dtype=bool)
        held = np.empty((len(self._sources), max(n, 0)))
        used = np.zeros(split, dtype=bool)
        for i, (src, si, fields, nbytes) in enumerate(self._sources):
            of_stream = sk == si
            sel = of_stream & (lens >= nbytes)
            used |= sel
            self.frames_undecodable += int(np.count_nonzero(of_stream & ~sel)) if i < n_in else 0
            x = sum(f.decode(le[sel], be[sel]) for f in fields)
            v = src.factor * x + src.bias
            held[i] = self._hold(i, ck_now[sel] - k0, v, n, fresh[i] if i < n_in else None)
        self.frames_used += int(np.count_nonzero(used))
        send = []
        for _mi, _fid, slots, _q in self._msgs:
            f = np.zeros(max(n, 0), dtype=bool)
            ok = np.ones(max(n, 0), dtype=bool)
            for ii, _slot, _abs in slots:
                f |= fresh[ii]
                ok &= np.isfinite(held[ii])
            send.append((f & ok).tolist())
        values = held[:n_in].copy()
        for _mi, _fid, slots, _q in self._msgs:
            for ii, _slot, is_wheel in slots:
                if is_wheel:
                    values[ii] = np.abs(values[ii])
        refs = {name: held[n_in + j] for j, name in enumerate(self.mapping.reference)}
        self._keep_from(split)
        self.k_next = k_end
        return Block(k0, n, values.tolist(), send, refs)

    def _hold(self, i: int, idx: np.ndarray, v: np.ndarray, n: int, fresh) -> np.ndarray:
        """Per cycle, the latest value at or before it (``idx``: cycles of the values)."""
        out = np.full(n, np.nan)
        if idx.size:
            last = np.ones(idx.size, dtype=bool)
            last[:-1] = idx[1:] != idx[:-1]  # the last frame of each cycle wins
            out[idx[last]] = v[last]
            if fresh is not None:
                fresh[idx[last]] = True
        pos = np.where(_mask(n, idx), np.arange(n), -1)
        np.maximum.accumulate(pos, out=pos)
        res = np.where(pos >= 0, out[np.maximum(pos, 0)], self._held[i])
        if n:
            self._held[i] = float(res[-1])
        return res

    def _keep_from(self, split: int) -> None:
        if split == 0:
            return
        self._ck = array("q", self._ck[split:])
        self._sk = array("q", self._sk[split:])
        self._len = array("B", self._len[split:])
        self._data = self._data[8 * split :]  # a new buffer: numpy views hold the old

    def encode_cycle(self, block: Block, j: int) -> list[tuple[int, bytearray]]:
        """Our input frames of cycle ``block.k0 + j``: (frame ID, data) in message order."""
        out = []
        vals, values, codec = self.codec.values, block.values, self.codec
        for m, (mi, fid, slots, q) in enumerate(self._msgs):
            if not block.send[m][j]:
                continue
            for ii, slot, _w in slots:
                vals[slot] = values[ii][j]
            for slot in q:
                vals[slot] = 0.0
            out.append((fid, codec.encode(mi)))
        return out


def _mask(n: int, idx: np.ndarray) -> np.ndarray:
    m = np.zeros(n, dtype=bool)
    m[idx] = True
    return m

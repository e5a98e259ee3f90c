"""Physical values -> CAN frames, as the plant reads the contract: cantools places the bits.

    enc = Encoder(dbcfile.load(dbc.path(dbc.INPUTS)))
    mi = enc.message_index("IMU_ACCEL_YAW")
    enc.values[enc.signal_slot("IMU_ACCEL_YAW", "AX")] = -2.5     # [m/s^2], the DBC's unit
    data = enc.encode(mi)         # the message's preallocated bytearray, E2E header filled

``values`` holds one physical value per data signal (every signal but the E2E header's CRC
and COUNTER), in the DBC's unit; NaN means "unknown". Per data signal, built once from the
cantools signal object (scale, offset, [min|max], length, signedness, the ``InvalidRaw``
attribute):
    raw = floor((phys - offset) / scale + 0.5)      round half up
    raw saturated at the DBC range [min|max] (never beyond the field), counted in
        ``saturations``, never wrapped
    NaN -> the signal's InvalidRaw (a signal without one: its lowest raw, counted)
Then the raw's bits go where cantools puts them: at start-up ``bit_runs`` asks cantools'
``Message.encode(raw, scaling=False)`` for every single bit of every signal (the DBC's start
bit, length, byte order and sign, as cantools reads them) and keeps the result as runs of
consecutive frame bits. Per frame one compiled call (``pack_frame``, tables built once, no
cantools call, no allocation) quantizes, or-s each raw into the frame with those runs, puts
the alive counter into the COUNTER signal's bits and the CRC (the plant's own table,
``plant.contract.e2e``, from the message's ``Header``) into byte 0.

``encode_many(mis, n)`` encodes the first ``n`` messages of ``mis`` in one compiled call
(``pack_frames``: the broadcaster's instant, every due frame), the same bytes and counters as
``encode`` of each in turn. The alive counters live in ``counters`` (one per message; a
message's ``Header.counter`` reads and writes its slot), so both paths share them.

E2E header: a message with signals CRC (start 0, 8 bits) and COUNTER (start 8, 4 bits)
carries it, with the Data ID of its ``E2E_DataID`` attribute (the frame ID where the
attribute is 0 or missing, the vecu DBC convention). The tests check every frame against
cantools' own ``Message.encode`` of the same raws (tests/plant_sensors/test_plant_contract.py).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import cantools
import numpy as np

from vecu.common import dbcnames
from vecu.common.errors import ConfigError
from vecu.common.jit import kernel
from vecu.plant.contract import e2e
from vecu.plant.contract.dbcfile import attribute, load

CRC_TABLE = np.array(e2e.TABLE, dtype=np.uint8)  # the plant's own table (plant.contract.e2e)
# columns of the per-field integer table ``fi``
FI_LO, FI_HI, FI_INVALID, FI_HAS_INVALID, FI_RUN0, FI_NRUN = range(6)
CRC_SIGNAL = ("CRC", 0, 8)  # name, start bit, length
COUNTER_SIGNAL = ("COUNTER", 8, 4)
# columns of the per-message plan ``plan``
PL_FIRST, PL_STOP, PL_CRC, PL_CRUN0, PL_NCRUN = range(5)
MAX_BITS = 62  # longest signal the packer handles (its bit runs are int64 arithmetic)
RANGE_EPS = 1e-6  # [raw LSB] a DBC bound within this of an integer raw is that raw


class Field(NamedTuple):
    """How one signal's physical value becomes bits of the frame (built once per signal)."""

    name: str
    scale: float
    offset: float
    lo: int  # lowest raw inside the DBC range and the field
    hi: int  # highest raw
    invalid: int | None  # raw for NaN (InvalidRaw attribute), None if the signal has none
    runs: tuple[tuple[int, int, int], ...]  # (raw bit, width, frame bit) of each bit run


def raw_range(sig, where: str) -> tuple[int, int]:
    """The raws [lo, hi] a signal may carry: its DBC [min|max] inside its field's width."""
    n = sig.length
    lo, hi = (-(1 << (n - 1)), (1 << (n - 1)) - 1) if sig.is_signed else (0, (1 << n) - 1)
    scale, offset = float(sig.scale), float(sig.offset)
    if scale == 0:
        raise ConfigError(f"{where} has a scale of 0; give it a non-zero factor in the DBC")
    bounds = [(float(b) - offset) / scale for b in (sig.minimum, sig.maximum) if b is not None]
    if len(bounds) == 2:
        lo = max(lo, math.ceil(min(bounds) - RANGE_EPS))
        hi = min(hi, math.floor(max(bounds) + RANGE_EPS))
    if lo > hi:
        raise ConfigError(f"{where} has an empty range [{sig.minimum}|{sig.maximum}]")
    return lo, hi


def bit_runs(m, sig, where: str) -> tuple[tuple[int, int, int], ...]:
    """Where cantools puts each bit of the signal's raw: the frame read as one little-endian
    integer, raw bit i lands on frame bit dst[i]; consecutive bits are merged into runs.

    Found by asking cantools to encode one raw bit at a time (every other signal 0), so the
    placement (start bit, byte order, length) is cantools' reading of the DBC, not ours.
    """
    n, zero = sig.length, {s.name: 0 for s in m.signals}
    dst = []
    for i in range(n):
        raw = -(1 << i) if sig.is_signed and i == n - 1 else 1 << i
        word = int.from_bytes(m.encode({**zero, sig.name: raw}, scaling=False, strict=False),
                              "little")  # fmt: skip
        if word.bit_count() != 1:
            raise ConfigError(f"{where} does not map its bit {i} to one bit of the frame")
        dst.append(word.bit_length() - 1)
    runs, i0 = [], 0
    for i in range(1, n + 1):
        if i == n or dst[i] != dst[i - 1] + 1:
            runs.append((i0, i - i0, dst[i0]))
            i0 = i
    return tuple(runs)


def field_of(m, sig, where: str) -> Field:
    if sig.is_float or sig.is_multiplexer or sig.multiplexer_ids:
        raise ConfigError(f"{where} is a float or multiplexed signal, which the plant cannot send")
    if sig.length > MAX_BITS:
        raise ConfigError(f"{where} has {sig.length} bits; the plant sends up to {MAX_BITS}")
    lo, hi = raw_range(sig, where)
    inv = attribute(sig, "InvalidRaw")
    if inv is not None:
        n = sig.length
        field = (-(1 << (n - 1)), (1 << (n - 1)) - 1) if sig.is_signed else (0, (1 << n) - 1)
        if not field[0] <= int(inv) <= field[1]:
            raise ConfigError(f"{where} has an InvalidRaw {inv} outside its {n}-bit field")
        inv = int(inv)
    runs = bit_runs(m, sig, where)
    return Field(sig.name, float(sig.scale), float(sig.offset), lo, hi, inv, runs)


def e2e_header(m, where: str) -> e2e.Header | None:
    """The message's E2E header, None if it has no CRC and COUNTER signals."""
    sigs = {s.name: s for s in m.signals}
    present = [spec for spec in (CRC_SIGNAL, COUNTER_SIGNAL) if spec[0] in sigs]
    if not present:
        return None
    for name, start, length in (CRC_SIGNAL, COUNTER_SIGNAL):
        s = sigs.get(name)
        if s is None or s.start != start or s.length != length or s.byte_order != "little_endian":
            raise ConfigError(
                f"{where} needs the E2E header as signals CRC (bits 0-7) and COUNTER "
                f"(bits 8-11), little-endian; fix {name} in the DBC"
            )
    data_id = int(attribute(m, "E2E_DataID", 0) or 0) or m.frame_id
    if not 0 < data_id <= 0xFFFF:
        raise ConfigError(f"{where} has an E2E_DataID {data_id} outside 1..65535")
    return e2e.Header(data_id)


@kernel
def pack_frame(values, first, stop, fi, ff, runs, out, counter, counter_runs, crc_start,
               crc_table, saturations):  # fmt: skip
    """Quantize ``values[first:stop]`` (field k: ``fi[k]``, ``ff[k]`` = scale, offset), place
    the raws' bits by ``runs`` (raw bit, width, frame bit), write the frame into ``out``; with
    ``crc_start >= 0`` also the counter (``counter_runs``) and the CRC into byte 0."""
    word = np.uint64(0)
    for k in range(first, stop):
        v = values[k]
        lo = fi[k, FI_LO]
        hi = fi[k, FI_HI]
        if math.isnan(v):  # unknown: the invalid raw (or the lowest raw, counted)
            if fi[k, FI_HAS_INVALID] != 0:
                r = fi[k, FI_INVALID]
            else:
                r = lo
                saturations[k] += 1
        else:
            x = (v - ff[k, 1]) / ff[k, 0]
            if x < lo - 0.5:
                r = lo
                saturations[k] += 1
            elif x >= hi + 0.5:
                r = hi
                saturations[k] += 1
            else:  # round half up, then stay inside [lo, hi]
                r = min(max(np.int64(math.floor(x + 0.5)), lo), hi)
        j0 = fi[k, FI_RUN0]
        for j in range(j0, j0 + fi[k, FI_NRUN]):
            word |= _run_bits(r, runs[j, 0], runs[j, 1], runs[j, 2])
    if crc_start >= 0:
        for j in range(counter_runs.shape[0]):
            word |= _run_bits(counter, counter_runs[j, 0], counter_runs[j, 1], counter_runs[j, 2])
    for i in range(out.shape[0]):
        out[i] = np.uint8((word >> np.uint64(8 * i)) & np.uint64(0xFF))
    if crc_start >= 0:
        crc = crc_start
        for i in range(1, out.shape[0]):
            crc = crc_table[(crc ^ out[i]) & 0xFF]
        out[0] = crc


@kernel
def pack_frames(mis, n, values, plan, fi, ff, runs, cruns, counters, frames, crc_table,
                saturations) -> None:  # fmt: skip
    """``pack_frame`` for messages ``mis[:n]``: message m's fields ``plan[m]`` (first, stop,
    CRC start or -1, its first counter run in ``cruns`` and their number), its counter
    ``counters[m]`` (advanced 0..14 where it has a header), its frame ``frames[m]``."""
    for j in range(n):
        m = mis[j]
        crc_start = plan[m, PL_CRC]
        counter = 0
        if crc_start >= 0:
            counter = counters[m]
            counters[m] = (counter + 1) % e2e.COUNTER_MODULO
        c0 = plan[m, PL_CRUN0]
        counter_runs = cruns[c0 : c0 + plan[m, PL_NCRUN]]
        pack_frame(values, plan[m, PL_FIRST], plan[m, PL_STOP], fi, ff, runs, frames[m], counter,
                   counter_runs, crc_start, crc_table, saturations)  # fmt: skip


@kernel
def _run_bits(raw, src, width, dst):
    """Bits src..src+width-1 of ``raw`` (two's complement) moved to frame bits dst.."""
    part = (np.int64(raw) >> np.int64(src)) & ((np.int64(1) << np.int64(width)) - np.int64(1))
    return np.uint64(part) << np.uint64(dst)


class CounterHeader(e2e.Header):
    """An ``e2e.Header`` whose alive counter is slot ``index`` of the encoder's ``counters``."""

    __slots__ = ("_counters", "_index")

    def __init__(self, data_id: int, counters: np.ndarray, index: int) -> None:
        self._counters, self._index = counters, index
        super().__init__(data_id)

    @property  # type: ignore[override]
    def counter(self) -> int:
        return int(self._counters[self._index])

    @counter.setter
    def counter(self, value: int) -> None:
        self._counters[self._index] = value


class Encoder:
    """Encodes the messages of one cantools database into preallocated bytearrays."""

    def __init__(self, db: cantools.database.can.Database) -> None:
        self.db = db
        msgs = list(db.messages)
        self.message_names: tuple[str, ...] = tuple(m.name for m in msgs)
        self.frame_id = [m.frame_id for m in msgs]
        self.is_extended = [bool(m.is_extended_frame) for m in msgs]
        self.length = [m.length for m in msgs]
        self.cycle_ns = [int(m.cycle_time or 0) * 1_000_000 for m in msgs]  # [ns], 0: none
        self.frames = [bytearray(m.length) for m in msgs]
        self.headers: list[e2e.Header | None] = []
        self.signal_names: list[tuple[str, str]] = []  # (message, signal) per value slot
        self.counters = np.zeros(len(msgs), dtype=np.int64)  # alive counter of the next frame
        self._plans: list[tuple] = []
        all_fields: list[Field] = []
        for mi, m in enumerate(msgs):
            where = f"message {m.name} (0x{m.frame_id:X})"
            if m.length > 8:
                raise ConfigError(f"{where} is {m.length} bytes; classic CAN frames have 8 at most")
            hdr = e2e_header(m, where)
            if hdr is not None:
                hdr = CounterHeader(hdr.data_id, self.counters, mi)
            header_names = (CRC_SIGNAL[0], COUNTER_SIGNAL[0]) if hdr is not None else ()
            fields = tuple(
                field_of(m, s, f"signal {s.name} of {where}")
                for s in m.signals
                if s.name not in header_names
            )
            counter = np.zeros((0, 3), dtype=np.int64)
            if hdr is not None:
                cf = field_of(m, m.get_signal_by_name(COUNTER_SIGNAL[0]), where)
                counter = np.array(cf.runs, dtype=np.int64)
            first = len(self.signal_names)
            self.signal_names += [(m.name, f.name) for f in fields]
            all_fields += fields
            self.headers.append(hdr)
            self._plans.append((hdr, counter, first, first + len(fields)))
        self.fields: tuple[Field, ...] = tuple(all_fields)
        n = len(all_fields)
        self._fi = np.zeros((n, 6), dtype=np.int64)
        self._ff = np.zeros((n, 2), dtype=np.float64)
        runs: list[tuple[int, int, int]] = []
        for k, f in enumerate(all_fields):
            inv = 0 if f.invalid is None else f.invalid
            self._fi[k] = (f.lo, f.hi, inv, f.invalid is not None, len(runs), len(f.runs))
            self._ff[k] = (f.scale, f.offset)
            runs += f.runs
        self._runs = np.array(runs, dtype=np.int64).reshape(-1, 3)
        self._views = [np.frombuffer(b, dtype=np.uint8) for b in self.frames]
        self._frames_t = tuple(self._views)  # one typed argument of ``pack_frames``
        self._plan = np.zeros((len(msgs), 5), dtype=np.int64)
        cruns: list[np.ndarray] = []
        for mi, (hdr, counter_runs, first, stop) in enumerate(self._plans):
            c0 = sum(len(c) for c in cruns)
            crc = -1 if hdr is None else hdr.start
            self._plan[mi] = (first, stop, crc, c0, len(counter_runs))
            cruns.append(counter_runs)
        self._cruns = np.concatenate([np.zeros((0, 3), dtype=np.int64), *cruns])
        self.values = np.zeros(len(self.signal_names), dtype=np.float64)
        self.saturations = np.zeros(len(self.signal_names), dtype=np.int64)
        self._index = {name: i for i, name in enumerate(self.message_names)}
        self._slots = {ms: k for k, ms in enumerate(self.signal_names)}

    @classmethod
    def from_dbc(cls, paths) -> Encoder:
        return cls(load(paths))

    # --- names -> indices (start-up only) -------------------------------------------
    def message_index(self, name: str) -> int:
        return dbcnames.message_index(self._index, self.message_names, name)

    def signal_slot(self, message: str, signal: str) -> int:
        self.message_index(message)
        where = "a data signal of message"
        return dbcnames.signal_slot(self._slots, self.signal_names, message, signal, where)

    def message_slots(self, mi: int) -> range:
        """The value slots of message ``mi``'s data signals."""
        plan = self._plans[mi]
        return range(plan[2], plan[3])

    # --- per frame --------------------------------------------------------------------
    def encode(self, mi: int) -> bytearray:
        """Frame of message ``mi`` from ``values``; returns its preallocated bytearray.

        Advances the message's alive counter. The bytearray is overwritten by the next
        ``encode`` of the same message.
        """
        hdr, counter_runs, first, stop = self._plans[mi]
        if hdr is None:
            counter, crc_start = 0, -1
        else:
            counter, crc_start = hdr.take_counter(), hdr.start
        pack_frame(self.values, first, stop, self._fi, self._ff, self._runs, self._views[mi],
                   counter, counter_runs, crc_start, CRC_TABLE, self.saturations)  # fmt: skip
        return self.frames[mi]

    def encode_many(self, mis: np.ndarray, n: int) -> None:
        """Frames of messages ``mis[:n]`` (int64) from ``values``, in one compiled call; each
        as ``encode`` would make it (counters advanced), in its preallocated bytearray."""
        if n:
            pack_frames(mis, n, self.values, self._plan, self._fi, self._ff, self._runs,
                        self._cruns, self.counters, self._frames_t, CRC_TABLE,
                        self.saturations)  # fmt: skip

    def set_values(self, mi: int, values: dict[str, float]) -> None:
        """Write physical values by signal name (slow path for tools and tests)."""
        for sig, v in values.items():
            self.values[self.signal_slot(self.message_names[mi], sig)] = v


def as_encoder(contract) -> Encoder:
    """An ``Encoder`` from an ``Encoder``, a cantools database, or DBC path(s)."""
    if isinstance(contract, Encoder):
        return contract
    if isinstance(contract, cantools.database.can.Database):
        return Encoder(contract)
    return Encoder(load(contract))

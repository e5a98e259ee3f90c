"""Vectorised decoding of another car's signals: one numpy pass per signal over a batch.

``SignalField.from_cantools(signal)`` turns a cantools signal into a table row (start bit,
length, byte order, signedness, float, scale, offset), built once. ``decode(rows)`` applies
it to a batch of frames (``rows``: uint8 array [n, 8], zero padded) with a few numpy
operations on the frames read as 64-bit integers:

    little endian (Intel):    raw = (le >> start) & mask       le: bytes 0..7, byte 0 lowest
    big endian (Motorola):    raw = (be >> lsb) & mask         be: bytes 0..7, byte 0 highest
                              lsb = msb - length + 1, msb = 8 (7 - start // 8) + start % 8
                              (cantools' start of a big-endian signal is its MSB, numbered
                              as in the DBC: bit b of byte B is 8 B + b, bit 7 the highest)
    signed:                   raw - 2^length where the top bit is set
    IEEE float (32/64 bit):   the raw bits viewed as float32 / float64
    physical = raw * scale + offset

cantools' ``decode_message`` is the oracle in the tests; it is never called per frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SignalField:
    name: str
    shift: int  # bit position of the LSB in the 64-bit word of its byte order
    length: int  # [bit]
    big_endian: bool
    signed: bool
    is_float: bool
    scale: float
    offset: float
    nbytes: int  # bytes of the frame the signal needs

    @classmethod
    def from_cantools(cls, sig) -> SignalField:
        length = int(sig.length)
        start = int(sig.start)
        big = sig.byte_order == "big_endian"
        if big:
            msb = 8 * (7 - start // 8) + start % 8
            shift = msb - length + 1
            last_byte = 7 - shift // 8  # byte of the LSB
        else:
            shift = start
            last_byte = (start + length - 1) // 8
        if shift < 0 or shift + length > 64:
            raise ValueError(f"signal {sig.name} does not fit in 8 bytes")
        return cls(
            name=sig.name,
            shift=shift,
            length=length,
            big_endian=big,
            signed=bool(sig.is_signed),
            is_float=bool(sig.is_float),
            scale=float(sig.scale),
            offset=float(sig.offset),
            nbytes=last_byte + 1 if not big else max(last_byte, start // 8) + 1,
        )

    def decode(self, le: np.ndarray, be: np.ndarray) -> np.ndarray:
        """Physical values [DBC unit] of a batch (``le``/``be``: the frames as uint64)."""
        word = be if self.big_endian else le
        n = self.length
        mask = np.uint64((1 << n) - 1) if n < 64 else np.uint64(0xFFFFFFFFFFFFFFFF)
        raw = (word >> np.uint64(self.shift)) & mask
        with np.errstate(all="ignore"):  # NaN payloads of float signals are values too
            return self._physical(raw, n)

    def _physical(self, raw: np.ndarray, n: int) -> np.ndarray:
        if self.is_float:
            if n == 32:
                phys = raw.astype(np.uint32).view(np.float32).astype(np.float64)
            else:
                phys = raw.view(np.float64).copy()
        elif self.signed:
            up = np.uint64(64 - n)  # sign-extended by shifts (2^63 is no int64)
            v = (raw << up).view(np.int64) >> np.int64(64 - n)
            phys = v.astype(np.float64)
        else:
            phys = raw.astype(np.float64)
        return phys * self.scale + self.offset


def words(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A batch of frames (uint8 [n, 8]) as little- and big-endian 64-bit words."""
    rows = np.ascontiguousarray(rows, dtype=np.uint8)
    le = rows.view("<u8").reshape(-1).astype(np.uint64)
    be = rows.view(">u8").reshape(-1).astype(np.uint64)
    return le, be


def field_table(fields: list[SignalField]) -> tuple[np.ndarray, np.ndarray]:
    """``fields`` as the rows the compiled decoder reads (``tools.replay.feed``): int64
    [n, 5] (shift, length [bit], big endian, signed, float) and float64 [n, 2] (scale,
    offset), the same numbers ``SignalField.decode`` uses."""
    ints = np.array([(f.shift, f.length, f.big_endian, f.signed, f.is_float) for f in fields],
                    dtype=np.int64).reshape(-1, 5)  # fmt: skip
    floats = np.array([(f.scale, f.offset) for f in fields], dtype=np.float64).reshape(-1, 2)
    return ints, floats

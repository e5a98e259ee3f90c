"""The compiled parser of candump -L lines: bytes in, one row of arrays per frame out.

``parse_lines(buf, start, stop, rows..., table...)`` reads the lines of ``buf[start:stop]``
(each ended by ``\\n``, ``\\r\\n`` or ``\\r``: Python's universal newlines) until the rows are
full and returns (rows written, position of the next line). It takes the usual line,

    (SECONDS) CHANNEL ID#HEXDATA [R|r|T|t]        fields split by spaces or tabs

and computes exactly what python-can's reader gives it (``tools.inspect.candumpread``):

    timestamp   the decimal number between the parentheses, as Python's ``float`` reads it:
                digits m with f of them after the point give m / 10^f, one correctly
                rounded division of two exact doubles (m <= 2^53: exact as a double), so
                the very double ``float()`` returns [s]
    ID          hexadecimal, at most 8 digits; more than 3 digits: a 29-bit (extended) ID;
                ``id & 0x1FFFFFFF``
    data        pairs of hex digits (at most 64 bytes); the first 8 kept, the length counted
    channel     an index into a small table of the channel names seen (``ctab``/``clen``,
                ``nchan[0]`` used), filled as names come

A line it does not take whole (a remote ``R``, CAN FD ``##``, an error frame, an odd number
of digits, a timestamp in another notation or with more digits, any byte outside printable
ASCII, a new channel beyond the table) is marked ``odd[r] = 1`` with its bytes
``lines[r] = (begin, end)``: the caller reads it with python-can's own code. A blank line
(spaces and tabs only) gives no row.
"""

from __future__ import annotations

import numpy as np

from vecu.common.jit import kernel

MAX_CHANNELS = 32  # distinct channel names the table holds
CHANNEL_BYTES = 32  # [bytes] of one channel name in the table
MAX_DIGITS = 18  # digits of a timestamp read here (< 10^18: an int64)
MAX_MANTISSA = 2**53  # its digits as an integer, exact as a double up to this
POW10 = np.array([10.0**k for k in range(MAX_DIGITS + 1)])  # exact doubles (to 10^22)
_SP, _TAB, _LF, _CR = 32, 9, 10, 13
_HASH, _DOT, _MINUS, _PLUS, _OPEN, _CLOSE = 35, 46, 45, 43, 40, 41


@kernel
def _hex(b: int) -> int:
    """The value of an ASCII hex digit, -1 for another byte."""
    if 48 <= b <= 57:
        return b - 48
    if 65 <= b <= 70:
        return b - 55
    if 97 <= b <= 102:
        return b - 87
    return -1


@kernel
def _timestamp(buf: np.ndarray, a: int, b: int, pow10: np.ndarray) -> tuple[bool, float]:
    """``(SECONDS)`` at ``buf[a:b]``: (taken, seconds)."""
    if b - a < 3 or buf[a] != _OPEN or buf[b - 1] != _CLOSE:
        return False, 0.0
    i, end = a + 1, b - 1
    neg = False
    if buf[i] == _MINUS or buf[i] == _PLUS:
        neg = buf[i] == _MINUS
        i += 1
    mant, digits, frac, point = 0, 0, 0, False
    while i < end:
        c = buf[i]
        if c == _DOT and not point:
            point = True
        elif 48 <= c <= 57:
            mant = 10 * mant + (c - 48)
            digits += 1
            if point:
                frac += 1
        else:
            return False, 0.0
        i += 1
    if digits == 0 or digits > MAX_DIGITS or mant > MAX_MANTISSA:
        return False, 0.0
    t = mant / pow10[frac]
    return True, -t if neg else t


@kernel
def _channel(buf: np.ndarray, a: int, b: int, ctab: np.ndarray, clen: np.ndarray,
             nchan: np.ndarray) -> int:  # fmt: skip
    """Index of the channel name ``buf[a:b]`` in the table (added if new), -1: no room."""
    n = b - a
    for c in range(nchan[0]):
        if clen[c] == n:
            same = True
            for j in range(n):
                if ctab[c, j] != buf[a + j]:
                    same = False
                    break
            if same:
                return c
    c = nchan[0]
    if c >= ctab.shape[0] or n > ctab.shape[1]:
        return -1
    for j in range(n):
        ctab[c, j] = buf[a + j]
    clen[c] = n
    nchan[0] = c + 1
    return c


@kernel
def _frame(buf, a, b, r, fid, flags, length, data) -> bool:
    """``ID#HEXDATA`` at ``buf[a:b]`` into row ``r``; False for anything else."""
    h = a
    v = 0
    while h < b and buf[h] != _HASH:
        d = _hex(buf[h])
        if d < 0:
            return False
        v = 16 * v + d
        h += 1
    digits = h - a
    if h >= b or digits == 0 or digits > 8:
        return False
    if (v & 0x20000000) != 0 and (v & 0x80) != 0:
        return False  # an error frame: python-can's
    nd = b - h - 1
    if nd % 2 != 0 or nd > 128:
        return False
    for j in range(8):
        data[r, j] = 0
    for j in range(nd // 2):
        hi = _hex(buf[h + 1 + 2 * j])
        lo = _hex(buf[h + 2 + 2 * j])
        if hi < 0 or lo < 0:
            return False  # "R", "#" (FD) or any other byte
        if j < 8:
            data[r, j] = 16 * hi + lo
    fid[r] = v & 0x1FFFFFFF
    flags[r] = 1 if digits > 3 else 0
    length[r] = nd // 2
    return True


@kernel
def _line(buf, a, b, r, ts, fid, flags, length, data, chan, ctab, clen, nchan, pow10) -> int:
    """Line ``buf[a:b]`` into row ``r``: 0 blank, 1 taken, 2 odd (python-can's to read)."""
    starts = (0, 0, 0, 0)
    ends = (0, 0, 0, 0)
    n = 0
    i = a
    while i < b:
        c = buf[i]
        if c == _SP or c == _TAB:
            i += 1
            continue
        j = i
        while j < b and buf[j] != _SP and buf[j] != _TAB:
            if buf[j] < 33 or buf[j] > 126:
                return 2
            j += 1
        if n == 4:
            return 2
        if n == 0:
            starts, ends = (i, 0, 0, 0), (j, 0, 0, 0)
        elif n == 1:
            starts, ends = (starts[0], i, 0, 0), (ends[0], j, 0, 0)
        elif n == 2:
            starts, ends = (starts[0], starts[1], i, 0), (ends[0], ends[1], j, 0)
        else:
            starts, ends = (starts[0], starts[1], starts[2], i), (ends[0], ends[1], ends[2], j)
        n += 1
        i = j
    if n == 0:
        return 0
    if n == 4:
        d = buf[starts[3]]
        if ends[3] - starts[3] != 1 or not (d == 82 or d == 114 or d == 84 or d == 116):
            return 2
    elif n != 3:
        return 2
    ok, t = _timestamp(buf, starts[0], ends[0], pow10)
    if not ok or not _frame(buf, starts[2], ends[2], r, fid, flags, length, data):
        return 2
    ci = _channel(buf, starts[1], ends[1], ctab, clen, nchan)
    if ci < 0:
        return 2
    ts[r] = t
    chan[r] = ci
    return 1


@kernel
def parse_lines(buf, start, stop, ts, fid, flags, length, data, chan, odd, lines, ctab, clen,
                nchan, pow10) -> tuple[int, int]:  # fmt: skip
    """(rows written, position after the last line read) of ``buf[start:stop]``."""
    cap = ts.size
    r = 0
    pos = start
    while pos < stop and r < cap:
        e = pos
        while e < stop and buf[e] != _LF and buf[e] != _CR:
            e += 1
        nxt = e
        if nxt < stop:
            nxt += 2 if buf[nxt] == _CR and nxt + 1 < stop and buf[nxt + 1] == _LF else 1
        kind = _line(buf, pos, e, r, ts, fid, flags, length, data, chan, ctab, clen, nchan,
                     pow10)  # fmt: skip
        if kind != 0:
            odd[r] = 1 if kind == 2 else 0
            lines[r, 0] = pos
            lines[r, 1] = e
            r += 1
        pos = nxt
    return r, pos

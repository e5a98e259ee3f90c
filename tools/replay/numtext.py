"""Numbers as Python's ``%`` writes them, compiled, for the replay's text outputs.

``format_rows(values, kinds, digits, out, offsets)`` writes every row of ``values`` (float64
[rows, cols]) as one line of text into ``out`` (bytes, comma-separated cells, a newline each)
with the conversion of its column: ``K_INT`` ``%d`` (the float truncated), ``K_FIXED``
``%.Nf``, ``K_GENERAL`` ``%.Ng`` (N = ``digits`` of the column). ``offsets[r]`` is where
row r begins (``offsets[rows]`` the end); it returns a flag per row: 0 written, 1 not
decided here (the caller writes that row with Python's ``%``).

Python rounds the exact binary value of a double, half to even. Here the decimal digits come
from the double scaled by an exact power of ten (one rounding: an error below 1e-10 of the
last digit kept); when the discarded part is within ``TIE`` of one half (a tie or too close
to tell), or the number is beyond the exact powers of ten (|x| > 1e16, subnormal, or a %d
that is not finite), the row is left to Python. Every other digit string is the one Python
writes, as are ``nan``, ``inf``, ``-inf`` and the sign of a negative zero (``-0``).
"""

from __future__ import annotations

import math

import numpy as np

from vecu.common.jit import kernel

K_INT, K_FIXED, K_GENERAL = range(3)
TIE = 1e-6  # [last digit] a discarded part closer than this to 1/2 is Python's to round
POW10 = np.array([10.0**k for k in range(23)])  # exact doubles
MAX_CELL = 32  # [bytes] at most, of one cell (a %.6g or %.3f below 1e16)
_NAN, _INF, _MINF = (np.frombuffer(t, np.uint8) for t in (b"nan", b"inf", b"-inf"))


@kernel
def _digits(out: np.ndarray, p: int, v: int, n: int) -> int:
    """``v`` (>= 0) as exactly ``n`` decimal digits (zero padded) at ``out[p]``."""
    for i in range(n - 1, -1, -1):
        out[p + i] = 48 + v % 10
        v //= 10
    return p + n


@kernel
def _uint(out: np.ndarray, p: int, v: int) -> int:
    """``v`` (>= 0) in decimal at ``out[p]``, no padding."""
    n = 1
    t = v
    while t >= 10:
        t //= 10
        n += 1
    return _digits(out, p, v, n)


@kernel
def _special(out: np.ndarray, p: int, x: float) -> int:
    """nan, inf or -inf at ``out[p]``."""
    text = _NAN if math.isnan(x) else _MINF if x < 0 else _INF
    for i in range(text.size):
        out[p + i] = text[i]
    return p + text.size


@kernel
def _rounded(y: float) -> tuple[bool, int]:
    """(decided, y rounded to an integer half to even), undecided within TIE of a tie."""
    q = math.floor(y)
    rem = y - q
    if abs(rem - 0.5) < TIE:
        return False, 0
    return True, int(q) + (1 if rem > 0.5 else 0)


@kernel
def _fixed(out: np.ndarray, p: int, x: float, n: int, pow10: np.ndarray) -> int:
    """``%.nf`` of ``x`` at ``out[p]``; -1: not decided."""
    if not math.isfinite(x):
        return _special(out, p, x)
    a = abs(x)
    if a >= 1e16 / pow10[n]:
        return -1
    ip = math.floor(a)
    ok, q = _rounded((a - ip) * pow10[n])
    if not ok:
        return -1
    whole = int(ip)
    if q == int(pow10[n]):
        whole += 1
        q = 0
    if math.copysign(1.0, x) < 0:
        out[p] = 45
        p += 1
    p = _uint(out, p, whole)
    if n > 0:
        out[p] = 46
        p = _digits(out, p + 1, q, n)
    return p


@kernel
def _general(out: np.ndarray, p: int, x: float, n: int, pow10: np.ndarray) -> int:
    """``%.ng`` of ``x`` at ``out[p]`` (1 <= n <= 15); -1: not decided."""
    if not math.isfinite(x):
        return _special(out, p, x)
    neg = math.copysign(1.0, x) < 0
    if x == 0.0:
        if neg:
            out[p] = 45
            p += 1
        out[p] = 48
        return p + 1
    a = abs(x)
    e = math.floor(math.log10(a))
    lo, hi = pow10[n - 1], pow10[n]
    y = 0.0
    for _ in range(3):  # the exponent from log10, corrected by one where it was off
        s = n - 1 - e
        if abs(s) > 22:
            return -1
        y = a * pow10[s] if s >= 0 else a / pow10[-s]
        if y < lo:
            e -= 1
        elif y >= hi:
            e += 1
        else:
            break
    if not (lo <= y < hi) or y - lo < TIE or hi - y < TIE:
        return -1
    ok, q = _rounded(y)
    if not ok:
        return -1
    if q == int(hi):
        q = int(lo)
        e += 1
    if neg:
        out[p] = 45
        p += 1
    keep = n  # significant digits left after the trailing zeros
    t = q
    while keep > 1 and t % 10 == 0:
        t //= 10
        keep -= 1
    if -4 <= e < n:
        if e >= 0:
            p = _digits(out, p, q // int(pow10[n - 1 - e]), e + 1)
            if keep > e + 1:
                out[p] = 46
                frac = t % int(pow10[keep - e - 1])
                p = _digits(out, p + 1, frac, keep - e - 1)
        else:
            out[p] = 48
            out[p + 1] = 46
            p += 2
            for _ in range(-e - 1):
                out[p] = 48
                p += 1
            p = _digits(out, p, t, keep)
        return p
    p = _digits(out, p, t // int(pow10[keep - 1]), 1)
    if keep > 1:
        out[p] = 46
        p = _digits(out, p + 1, t % int(pow10[keep - 1]), keep - 1)
    out[p] = 101
    out[p + 1] = 45 if e < 0 else 43
    return _digits(out, p + 2, abs(e), 2 if abs(e) < 100 else 3)


@kernel
def format_rows(values: np.ndarray, kinds: np.ndarray, digits: np.ndarray, out: np.ndarray,
                offsets: np.ndarray) -> np.ndarray:  # fmt: skip
    """Each row of ``values`` as one line into ``out`` (see the module docstring)."""
    rows, cols = values.shape
    flags = np.zeros(rows, np.uint8)
    p = 0
    for r in range(rows):
        offsets[r] = p
        start = p
        for c in range(cols):
            if c > 0:
                out[p] = 44
                p += 1
            x = values[r, c]
            k = kinds[c]
            if k == K_INT:
                if not math.isfinite(x) or abs(x) >= 9.2e18:
                    p = -1
                else:
                    v = int(x)
                    if v < 0:
                        out[p] = 45
                        p += 1
                        v = -v
                    p = _uint(out, p, v)
            elif k == K_FIXED:
                p = _fixed(out, p, x, digits[c], POW10)
            else:
                p = _general(out, p, x, digits[c], POW10)
            if p < 0:
                flags[r] = 1
                p = start
                break
        if flags[r] == 0:
            out[p] = 10
            p += 1
    offsets[rows] = p
    return flags


def write_rows(values: np.ndarray, kinds: np.ndarray, digits: np.ndarray, fmt: str) -> str:
    """The text of ``values``'s rows, ``fmt % row`` each (``fmt``: the same conversions as
    ``kinds``/``digits``, the one Python writes the undecided rows with)."""
    values = np.ascontiguousarray(values, dtype=np.float64)
    rows = values.shape[0]
    if rows == 0:
        return ""
    out = np.empty(rows * (values.shape[1] * MAX_CELL + 1), np.uint8)
    offsets = np.zeros(rows + 1, np.int64)
    flags = format_rows(values, kinds, digits, out, offsets)
    bad = np.flatnonzero(flags)
    if bad.size == 0:
        return out[: offsets[rows]].tobytes().decode("ascii")
    parts, at = [], 0
    for r in bad.tolist():
        parts.append(out[offsets[at] : offsets[r]].tobytes().decode("ascii"))
        parts.append(fmt % tuple(values[r].tolist()))
        at = r + 1
    parts.append(out[offsets[at] : offsets[rows]].tobytes().decode("ascii"))
    return "".join(parts)


def conversions(fmt: str) -> tuple[np.ndarray, np.ndarray]:
    """(kinds, digits) of a row format of comma-separated ``%d``, ``%.Nf`` and ``%.Ng``."""
    kinds, digits = [], []
    for cell in fmt.rstrip("\n").split(","):
        if cell == "%d":
            kinds.append(K_INT)
            digits.append(0)
        elif cell[:2] == "%." and cell[-1] in "fg" and cell[2:-1].isdigit():
            kinds.append(K_FIXED if cell[-1] == "f" else K_GENERAL)
            digits.append(int(cell[2:-1]))
        else:
            raise ValueError(f"not a conversion of numtext: {cell!r}")
    return np.array(kinds, np.int64), np.array(digits, np.int64)

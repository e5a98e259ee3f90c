"""The ECU's frames as a candump -L log, a block of cycles at a time.

``CandumpWriter`` writes the same lines as python-can's ``CanutilsLogWriter`` (it is one,
on the same file, for single messages), but formats the ECU's fixed set of output frames
for a whole block of cycles in one pass (the stamps by Python's ``f"{t:f}"``, the lines
put together compiled: ``frame_lines``): a ``can.Message`` and a writer call per frame
were the largest cost of a replay (2.5 million frames per hour of log). A test checks the
lines against python-can's writer byte for byte, the clamping of earlier timestamps too
(python-can writes a timestamp older than the first one as the first one).
"""

from __future__ import annotations

from pathlib import Path

import can
import numpy as np

from vecu.common.jit import kernel

_HEX = np.frombuffer(b"0123456789ABCDEF", np.uint8)


@kernel
def frame_lines(stamps, stamp_off, pre, pre_len, lens, tx, out) -> int:
    """Bytes of the lines ``(STAMP)PREFIX HEX R``: frame j of cycle i, stamp i (the text
    ``stamps[stamp_off[i]:stamp_off[i+1]]``), prefix ``pre[j, :pre_len[j]]``, the first
    ``lens[j]`` bytes of ``tx[i, j]`` in upper-case hex; returns the length written."""
    p = 0
    for i in range(tx.shape[0]):
        for j in range(tx.shape[1]):
            out[p] = 40
            p += 1
            for c in range(stamp_off[i], stamp_off[i + 1]):
                out[p] = stamps[c]
                p += 1
            out[p] = 41
            p += 1
            for c in range(pre_len[j]):
                out[p] = pre[j, c]
                p += 1
            for b in range(lens[j]):
                out[p] = _HEX[tx[i, j, b] >> 4]
                out[p + 1] = _HEX[tx[i, j, b] & 15]
                p += 2
            out[p] = 32
            out[p + 1] = 82
            out[p + 2] = 10
            p += 3
    return p


class CandumpWriter(can.Listener):
    def __init__(self, path: str | Path, channel: str = "vcan0") -> None:
        self._f = open(path, "w")  # noqa: SIM115  (closed by stop)
        self._pc = can.CanutilsLogWriter(self._f, channel=channel)
        self.channel = channel

    def on_message_received(self, msg: can.Message) -> None:
        self._pc.on_message_received(msg)

    def write_block(self, stamps: np.ndarray, ids, tx: np.ndarray, lengths=None) -> None:
        """Frames ``ids`` of each cycle i, stamped ``stamps[i]`` [s], data ``tx[i, j]``.

        ``lengths``: each frame's data length (the DBC's; default 8 bytes for all).
        """
        n = len(stamps)
        if n == 0:
            return
        if self._pc.last_timestamp is None:
            self._pc.last_timestamp = float(stamps[0]) or 0.0
        first = self._pc.last_timestamp
        ch = self.channel
        if ch.isdigit():
            ch = f"can{ch}"
        pre = [f" {ch} {int(fid):03X}#".encode() for fid in ids]
        m = len(pre)
        lens = np.array([8 if lengths is None else int(n_) for n_ in (lengths or [8] * m)])
        texts = [f"{ts:f}".encode() for ts in np.maximum(stamps, first).tolist()]
        stamp_off = np.zeros(n + 1, np.int64)
        np.cumsum([len(x) for x in texts], out=stamp_off[1:])
        width = max(len(x) for x in pre)
        table = np.zeros((m, width), np.uint8)
        for j, x in enumerate(pre):
            table[j, : len(x)] = np.frombuffer(x, np.uint8)
        per_cycle = 5 * m + sum(len(x) for x in pre) + 2 * int(lens.sum())  # [bytes] but stamps
        size = int(stamp_off[n]) * m + n * per_cycle
        out = np.empty(size, np.uint8)
        end = frame_lines(np.frombuffer(b"".join(texts), np.uint8), stamp_off, table,
                          np.array([len(x) for x in pre], np.int64), lens.astype(np.int64),
                          np.ascontiguousarray(tx[:n], dtype=np.uint8), out)  # fmt: skip
        self._f.write(out[:end].tobytes().decode("ascii"))

    def stop(self) -> None:
        self._pc.stop()

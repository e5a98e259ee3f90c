"""A candump -L log (``.log``) read in blocks of arrays, compiled, with python-can's values.

``CandumpBlocks(path)`` reads the file ``BLOCK_BYTES`` at a time (a block of whole lines; the
cut line waits for the next read) and parses it with ``candumpparse.parse_lines`` into
``FrameBlock``s of at most ``rows`` frames: memory is a block whatever the log's length.
The few lines the compiled parser does not take (remote and error frames, CAN FD, anything
unusual) are read by ``tools.inspect.candumpread.parse_line``, python-can's own reading,
imported only for them; a line python-can refuses (or bytes that are not UTF-8) ends the log
as broken: a ``UserError`` naming the frames read before it, raised after the block of those
frames. ``count``, ``ended`` and ``truncated()`` are those of ``tools.inspect.logio``'s
``LogFrames``.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from vecu.tools.cli.errors import UserError
from vecu.tools.inspect.logcheck import truncation
from vecu.tools.replay.candumpparse import CHANNEL_BYTES, MAX_CHANNELS, POW10, parse_lines
from vecu.tools.replay.frameblock import BLOCK_ROWS, Channels, FrameBlock, put_message

BLOCK_BYTES = 1 << 20  # [bytes] read at a time


class CandumpBlocks:
    """The frames of a candump -L file in file order, as ``FrameBlock``s."""

    def __init__(
        self, path: str | Path, rows: int = BLOCK_ROWS, channels: Channels | None = None
    ) -> None:
        self.path = Path(path)
        self.rows = rows
        self.channels = channels if channels is not None else Channels()
        self.count = 0  # frames read so far
        self.ended = False  # read to its end
        self._ctab = np.zeros((MAX_CHANNELS, CHANNEL_BYTES), np.uint8)
        self._clen = np.zeros(MAX_CHANNELS, np.int64)
        self._nchan = np.zeros(1, np.int64)
        self._cmap = np.zeros(MAX_CHANNELS, np.int64)  # table entry -> Channels index

    def truncated(self) -> str | None:
        """Why the file looks cut short (``logcheck.truncation``), or None."""
        return truncation(self.path)

    def __iter__(self) -> Iterator[FrameBlock]:
        try:
            fh = self.path.open("rb")
        except OSError as exc:
            raise UserError(f"cannot read the log {self.path} ({exc.strerror or exc})") from None
        with fh:
            rest = b""
            while True:
                chunk = fh.read(BLOCK_BYTES)
                buf = rest + chunk
                if not chunk:  # the end: the last line may lack its newline
                    yield from self._blocks(buf, len(buf))
                    self.ended = True
                    return
                cut = max(buf.rfind(b"\n"), buf.rfind(b"\r", 0, len(buf) - 1)) + 1
                yield from self._blocks(buf, cut)
                rest = buf[cut:]

    def _blocks(self, raw: bytes, stop: int) -> Iterator[FrameBlock]:
        buf = np.frombuffer(raw, np.uint8)
        pos = 0
        while pos < stop:
            b = FrameBlock.empty(self.rows)
            odd = np.zeros(self.rows, np.uint8)
            lines = np.zeros((self.rows, 2), np.int64)
            n, pos = parse_lines(buf, pos, stop, b.ts, b.fid, b.flags, b.length, b.data,
                                 b.chan, odd, lines, self._ctab, self._clen, self._nchan,
                                 POW10)  # fmt: skip
            self._map_channels()
            b.chan[:n] = self._cmap[b.chan[:n]]
            keep, failure = self._odd_lines(raw, b, odd, lines, n)
            block = b.take(keep) if keep is not None else b.take(slice(0, n))
            block.file_index[:] = np.arange(self.count, self.count + block.n)
            self.count += block.n
            if block.n:
                yield block
            if failure is not None:
                raise failure

    def _map_channels(self) -> None:
        for c in range(int(self._nchan[0])):
            name = bytes(self._ctab[c, : self._clen[c]]).decode("ascii")
            self._cmap[c] = self.channels.index(int(name) if name.isdigit() else name)

    def _odd_lines(
        self, raw: bytes, b: FrameBlock, odd: np.ndarray, lines: np.ndarray, n: int
    ) -> tuple[np.ndarray | None, UserError | None]:
        """Rows of the lines python-can reads (None: all rows kept), and the error of a line
        it refuses (the rows before it kept)."""
        where = np.flatnonzero(odd[:n])
        if where.size == 0:
            return None, None
        from vecu.tools.inspect.candumpread import parse_line

        drop = []
        for r in where.tolist():
            a, e = lines[r]
            try:
                msg = parse_line(raw[a:e].decode("utf-8"))
            except ValueError as exc:  # python-can's error, or bytes that are not UTF-8
                frames = self.count + r - len(drop)
                text = str(exc).strip()
                first = text.splitlines()[0] if text else type(exc).__name__
                failure = UserError(
                    f"the log {self.path} is broken after {frames} frames ({first})"
                )
                keep = np.setdiff1d(np.arange(r), drop)
                return keep, failure
            if msg is None:
                drop.append(r)
            else:
                put_message(b, r, msg, self.channels, 0)
        return (np.setdiff1d(np.arange(n), drop) if drop else None), None

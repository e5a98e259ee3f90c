"""A block of a log's frames as arrays: what the replay reads of each frame, no object each.

``FrameBlock`` holds up to ``BLOCK_ROWS`` frames in file order (or, after the timeline, in
time order): the timestamp [s], the arbitration ID, the flags python-can gives a frame
(``EXTENDED``, ``ERROR``, ``REMOTE``, ``FD``), its data length [bytes] (the real one, up to
64 for CAN FD), its first 8 data bytes (zero padded) and its channel, an index into the
source's ``Channels`` (the channel values as python-can reads them: ``int`` for a digit
string, else the string). ``file_index`` is each frame's 0-based position in the file.

``message_blocks(msgs)`` packs any stream of ``can.Message``-like objects (python-can's
readers of the formats without a reader of our own, a list in a test) into such blocks: the
one place where a frame is looked at one by one in Python.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import can

BLOCK_ROWS = 32768  # frames per block: the memory a block takes is ~30 bytes a frame
EXTENDED, ERROR, REMOTE, FD = 1, 2, 4, 8  # bits of ``FrameBlock.flags``


class Channels:
    """The channel values of a log, each once, in order of first appearance."""

    def __init__(self) -> None:
        self.values: list[object] = []
        self.names: list[str] = []  # str(value): what a mapping's ``channel`` is compared to
        self._index: dict[object, int] = {}

    def index(self, value: object) -> int:
        i = self._index.get(value)
        if i is None:
            i = self._index[value] = len(self.values)
            self.values.append(value)
            self.names.append(str(value))
        return i


@dataclass
class FrameBlock:
    """Frames ``file_index[0] ..`` of a log (see the module docstring)."""

    ts: np.ndarray  # float64 [n]: [s] timestamps as the log has them
    fid: np.ndarray  # int64 [n]: arbitration ID
    flags: np.ndarray  # uint8 [n]: EXTENDED | ERROR | REMOTE | FD
    length: np.ndarray  # int64 [n]: [bytes] data length
    data: np.ndarray  # uint8 [n, 8]: the first 8 data bytes, zero padded
    chan: np.ndarray  # int64 [n]: index into the source's ``Channels``
    file_index: np.ndarray  # int64 [n]: position of the frame in the file (0-based)

    @property
    def n(self) -> int:
        return int(self.ts.size)

    def take(self, idx: np.ndarray | slice) -> FrameBlock:
        """The frames ``idx`` of this block (a copy for an index array, a view for a slice)."""
        return FrameBlock(self.ts[idx], self.fid[idx], self.flags[idx], self.length[idx],
                          self.data[idx], self.chan[idx], self.file_index[idx])  # fmt: skip

    @staticmethod
    def empty(rows: int) -> FrameBlock:
        return FrameBlock(np.zeros(rows), np.zeros(rows, np.int64), np.zeros(rows, np.uint8),
                          np.zeros(rows, np.int64), np.zeros((rows, 8), np.uint8),
                          np.zeros(rows, np.int64), np.zeros(rows, np.int64))  # fmt: skip

    @staticmethod
    def concat(blocks: list[FrameBlock]) -> FrameBlock:
        if len(blocks) == 1:
            return blocks[0]
        return FrameBlock(*(np.concatenate([getattr(b, f) for b in blocks]) for f in FIELDS))


FIELDS = ("ts", "fid", "flags", "length", "data", "chan", "file_index")


def put_message(
    block: FrameBlock, i: int, msg: can.Message, channels: Channels, file_index: int
) -> None:
    """Row ``i`` of ``block`` from a ``can.Message``-like ``msg``."""
    data = bytes(msg.data)
    n = len(data)
    block.ts[i] = msg.timestamp
    block.fid[i] = msg.arbitration_id
    block.flags[i] = ((EXTENDED if msg.is_extended_id else 0) | (ERROR if msg.is_error_frame
                      else 0) | (REMOTE if msg.is_remote_frame else 0)
                      | (FD if msg.is_fd else 0))  # fmt: skip
    block.length[i] = n
    block.data[i] = 0
    block.data[i, : min(n, 8)] = np.frombuffer(data[:8], np.uint8)
    block.chan[i] = channels.index(msg.channel)
    block.file_index[i] = file_index


def message_blocks(
    msgs: Iterable, channels: Channels, rows: int = BLOCK_ROWS
) -> Iterator[FrameBlock]:
    """``msgs`` in blocks of at most ``rows`` frames. An error of the stream (a broken file)
    comes after the block of the frames read before it."""
    it = iter(msgs)
    done = 0
    while True:
        block = FrameBlock.empty(rows)
        n = 0
        failure: BaseException | None = None
        try:
            for msg in it:
                put_message(block, n, msg, channels, done + n)
                n += 1
                if n == rows:
                    break
        except Exception as exc:  # the reader's own error (a UserError naming the frame)
            failure = exc
        if n:
            yield block.take(slice(0, n))
            done += n
        if failure is not None:
            raise failure
        if n < rows:
            return

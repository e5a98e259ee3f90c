"""A log file for the replay, read by the one reader its format needs.

``LogSource(path)`` gives the frames of a log as ``FrameBlock``s (``blocks()``) or, for the
replay's loop frame by frame (``--realtime``, ``--with-inputs``), as single frames
(``messages()``). A candump ``.log`` is read by the compiled block reader
(``candumpblocks``); any other format (``.asc``, ``.blf``, ``.csv``, ``.mf4``, ``.trc``) by
python-can's reader of that format (``tools.inspect.logio``), packed into blocks. Only the
module of the reader the file needs is imported. ``head(n)`` reads the log's first ``n``
frames once (kept, bounded by ``n`` and a block) for a look before the replay;
``count``, ``ended`` and ``truncated()`` are those of ``logio.LogFrames``.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from vecu.tools.replay.frameblock import Channels, FrameBlock, message_blocks


class LogSource:
    """The frames of the log at ``path`` (checked readable by the caller)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._candump = self.path.suffix.lower() == ".log"
        self._reader = None
        self._head: list[FrameBlock] = []
        self._it: Iterator[FrameBlock] | None = None
        self.channels = Channels()

    @property
    def count(self) -> int:
        return self._reader.count if self._reader is not None else 0

    @property
    def ended(self) -> bool:
        return bool(self._reader is not None and self._reader.ended)

    def truncated(self) -> str | None:
        from vecu.tools.inspect.logcheck import truncation

        return truncation(self.path)

    def _blocks(self) -> Iterator[FrameBlock]:
        if self._candump:
            from vecu.tools.replay.candumpblocks import CandumpBlocks

            self._reader = CandumpBlocks(self.path, channels=self.channels)
            return iter(self._reader)
        from vecu.tools.inspect.logio import read_log

        self._reader = read_log(self.path)
        return message_blocks(self._reader, self.channels)

    def head(self, n: int) -> FrameBlock:
        """The log's first ``n`` frames (fewer in a shorter log), read once."""
        if self._it is None:
            self._it = self._blocks()
        while sum(b.n for b in self._head) < n:
            b = next(self._it, None)
            if b is None:
                break
            self._head.append(b)
        if not self._head:
            return FrameBlock.empty(0)
        return FrameBlock.concat(self._head).take(slice(0, n))

    def blocks(self) -> Iterator[FrameBlock]:
        """Every frame in file order, in blocks (once)."""
        if self._it is None:
            self._it = self._blocks()
        head, self._head = self._head, []
        yield from head
        yield from self._it

    def messages(self) -> Iterator:
        """Every frame in file order, one by one (python-can's values)."""
        from vecu.tools.inspect.logio import read_log

        if self._it is not None:  # a look at the head read before: its file closed
            self._it.close()
            self._it, self._head = None, []
        self._reader = read_log(self.path, fast=True)
        return iter(self._reader)

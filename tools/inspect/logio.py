"""Log files in and out through python-can's readers and writers (``LogReader``, ``Logger``).

Readable: ``.log`` (candump -L), ``.asc``, ``.blf``, ``.csv``, ``.mf4``, ``.trc``; writable:
``.log``, ``.asc``, ``.blf``, ``.mf4``. MF4 needs asammdf (``pip install vecu[mf4]``). An unknown
suffix, a missing, unreadable or binary-instead-of-text file (``tools.cli.fileio.check_input``)
or a missing asammdf is a ``UserError`` of one sentence. ``line_count`` gives the length of a
text log cheaply (a progress total).

``read_log`` streams the frames (a ``LogFrames``: ``count`` read so far); a file that breaks
while it is read (a bad object, flipped bytes in a compressed BLF container: zlib's error) is
a ``UserError`` naming the frames read before; a file cut short (``logcheck``) is read up to
the cut and ``LogFrames.truncated()`` says why, for the command's warning.
"""

from __future__ import annotations

import importlib.util
import struct
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from vecu.tools.cli.errors import UserError
from vecu.tools.cli.fileio import check_input
from vecu.tools.inspect.logcheck import truncation
from vecu.tools.inspect.mf4gate import lift, mf4_ready

if TYPE_CHECKING:
    import can

# what python-can's readers raise on a file that breaks mid-way (and BLFParseError, ``broken``)
BROKEN_BASE = (ValueError, OSError, EOFError, zlib.error, struct.error)

READ_SUFFIXES = (".log", ".asc", ".blf", ".csv", ".mf4", ".trc")
TEXT_SUFFIXES = (".log", ".asc", ".csv", ".trc")
WRITE_SUFFIXES = (".log", ".asc", ".blf", ".mf4")
MF4_HINT = "MF4 needs asammdf: pip install asammdf (or the project's extra: pip install vecu[mf4])"


def _suffix(path: Path) -> str:
    return path.suffix.lower()


def _need_asammdf() -> None:
    lift()  # a deferred asammdf (``mf4gate``) is found again
    if importlib.util.find_spec("asammdf") is None:
        raise UserError(MF4_HINT)
    mf4_ready()  # python-can's MF4 module may have been loaded without it (``mf4gate``)


def broken() -> tuple[type[BaseException], ...]:
    """What python-can's readers raise on a file that breaks mid-way (imports python-can)."""
    from can.io.blf import BLFParseError

    return (*BROKEN_BASE, BLFParseError)


def check_readable(path: str | Path, option: str | None = None) -> Path:
    """The path of a log python-can can read; ``UserError`` otherwise (``option``: the
    command-line name of the argument, for the message)."""
    path = Path(path)
    suffix = _suffix(path)
    if suffix not in READ_SUFFIXES:
        raise UserError(
            f"{path} is not a log format python-can reads (got {suffix or 'no suffix'!r}); "
            f"use one of {', '.join(READ_SUFFIXES)}"
        )
    check_input(path, option or "log file", text=suffix in TEXT_SUFFIXES)
    if suffix == ".mf4":
        _need_asammdf()
    return path


def line_count(path: str | Path) -> int | None:
    """Lines of a text log (an upper bound of its frames), None for a binary format."""
    path = Path(path)
    if _suffix(path) not in TEXT_SUFFIXES:
        return None
    n = 0
    with path.open("rb") as fh:
        while chunk := fh.read(1 << 20):
            n += chunk.count(b"\n")
    return n


class LogFrames:
    """The frames of a log file in file order, read lazily (the file is opened on the first
    ``next`` and closed when the iteration ends or on ``close()``); ``count``: frames read.

    ``fast``: a candump ``.log`` is read by ``candumpread`` (light ``Frame`` objects with
    python-can's values, for readers that only look at them: the replay), any other format
    by python-can."""

    def __init__(self, path: Path, fast: bool = False) -> None:
        self.path = path
        self.fast = fast and _suffix(path) == ".log"
        self.count = 0
        self.ended = False  # read to its end
        self._gen = self._frames()

    def __iter__(self) -> Iterator[can.Message]:
        return self

    def __next__(self) -> can.Message:
        return next(self._gen)

    def close(self) -> None:
        self._gen.close()

    def truncated(self) -> str | None:
        """Why the file looks cut short (``logcheck.truncation``), or None."""
        return truncation(self.path)

    def _frames(self) -> Iterator[can.Message]:
        import can

        path = self.path
        try:
            reader = _FastReader(path) if self.fast else can.LogReader(str(path))
        except Exception as exc:  # python-can's readers raise several types on a broken file
            raise UserError(f"cannot read the log {path} ({_first_line(exc)})") from None
        try:
            for msg in reader:
                self.count += 1
                yield msg
            self.ended = True
        except broken() as exc:
            raise UserError(
                f"the log {path} is broken after {self.count} frames ({_first_line(exc)})"
            ) from None
        finally:
            stop = getattr(reader, "stop", None)
            if stop is not None:
                stop()


class _FastReader:
    """``candumpread.read_candump`` with the reader interface ``LogFrames`` uses."""

    def __init__(self, path: Path) -> None:
        from vecu.tools.inspect.candumpread import read_candump

        self._frames = read_candump(path)

    def __iter__(self) -> Iterator:
        return self._frames

    def stop(self) -> None:
        self._frames.close()


def read_log(path: str | Path, fast: bool = False) -> LogFrames:
    """The frames of a log file, in file order (``LogFrames``, a lazy iterator; ``fast``: see
    ``LogFrames``)."""
    return LogFrames(check_readable(path), fast=fast)


def check_writable_format(path: str | Path, option: str = "--log") -> None:
    """``UserError`` (naming ``option``) unless python-can (and what is installed) can write
    ``path``'s suffix."""
    suffix = _suffix(Path(path))
    if suffix not in WRITE_SUFFIXES:
        kinds = ", ".join(WRITE_SUFFIXES)
        raise UserError(
            f"{option}: cannot write a log as {suffix or 'no suffix'!r}; use one of {kinds}"
        )
    if suffix == ".mf4":
        _need_asammdf()


def open_writer(path: str | Path) -> can.Listener:
    """A python-can writer for ``path`` by suffix (check the path first with
    ``tools.cli.fileio.check_output_file``); call ``.stop()`` to flush and close it."""
    path = Path(path)
    suffix = _suffix(path)
    if suffix not in WRITE_SUFFIXES:
        kinds = ", ".join(WRITE_SUFFIXES)
        raise UserError(f"cannot write a log as {suffix or 'no suffix'!r}; use one of {kinds}")
    if suffix == ".mf4":
        _need_asammdf()
    import can

    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        return can.Logger(str(path))
    except OSError as exc:
        raise UserError(f"cannot write the log {path} ({_first_line(exc)})") from None


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__

"""Log files in and out through python-can's readers and writers (``LogReader``, ``Logger``).

Readable: ``.log`` (candump -L), ``.asc``, ``.blf``, ``.csv``, ``.mf4``, ``.trc``; writable:
``.log``, ``.asc``, ``.blf``, ``.mf4``. MF4 needs asammdf (``pip install vecu[mf4]``). An unknown
suffix, a missing file or a missing asammdf is a ``UserError`` of one sentence.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Iterator
from pathlib import Path

import can

from tools.errors import UserError

READ_SUFFIXES = (".log", ".asc", ".blf", ".csv", ".mf4", ".trc")
WRITE_SUFFIXES = (".log", ".asc", ".blf", ".mf4")
MF4_HINT = "MF4 needs asammdf: pip install asammdf (or the project's extra: pip install vecu[mf4])"


def _suffix(path: Path) -> str:
    return path.suffix.lower()


def _need_asammdf() -> None:
    if importlib.util.find_spec("asammdf") is None:
        raise UserError(MF4_HINT)


def check_readable(path: str | Path) -> Path:
    """The path of a log python-can can read; ``UserError`` otherwise."""
    path = Path(path)
    suffix = _suffix(path)
    if suffix not in READ_SUFFIXES:
        raise UserError(
            f"{path} is not a log format python-can reads (got {suffix or 'no suffix'!r}); "
            f"use one of {', '.join(READ_SUFFIXES)}"
        )
    if not path.is_file():
        raise UserError(f"log file {path} does not exist")
    if suffix == ".mf4":
        _need_asammdf()
    return path


def read_log(path: str | Path) -> Iterator[can.Message]:
    """The frames of a log file, in file order (a lazy iterator: the file is opened on the
    first ``next`` and closed when the iterator ends or is closed)."""
    return _frames(check_readable(path))


def _frames(path: Path) -> Iterator[can.Message]:
    try:
        reader = can.LogReader(str(path))
    except Exception as exc:  # python-can's readers raise several types on a broken file
        raise UserError(f"cannot read the log {path} ({_first_line(exc)})") from None
    try:
        yield from reader
    except (ValueError, OSError, EOFError) as exc:
        raise UserError(f"the log {path} is broken ({_first_line(exc)})") from None
    finally:
        stop = getattr(reader, "stop", None)
        if stop is not None:
            stop()


def open_writer(path: str | Path) -> can.Listener:
    """A python-can writer for ``path`` by suffix; call ``.stop()`` to flush and close it."""
    path = Path(path)
    suffix = _suffix(path)
    if suffix not in WRITE_SUFFIXES:
        kinds = ", ".join(WRITE_SUFFIXES)
        raise UserError(f"cannot write a log as {suffix or 'no suffix'!r}; use one of {kinds}")
    if suffix == ".mf4":
        _need_asammdf()
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        return can.Logger(str(path))
    except OSError as exc:
        raise UserError(f"cannot write the log {path} ({_first_line(exc)})") from None


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__

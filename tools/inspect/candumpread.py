"""A fast reader of candump -L logs (``.log``) with python-can's reading of every line.

python-can's ``CanutilsLogReader`` parses a line with a dozen string operations and builds a
``can.Message`` (keyword checks, a ``bytearray`` filled byte by byte): about 10 us a frame,
the largest cost of a replay. ``read_candump`` reads the file in blocks of lines and parses
the usual line, ``(TIMESTAMP) CHANNEL ID#HEXDATA`` with an optional `` R``/`` T`` direction,
with a few C-level calls into a ``Frame`` (the attributes of ``can.Message`` the readers of
a log use, in slots). Any other line (CAN FD ``##``, remote ``R``, an error frame, an odd
number of hex digits, anything malformed) is handed to python-can's own reader, so every
frame has exactly the fields python-can gives it and a broken line raises what python-can
raises (``ValueError``, read as "broken" by ``tools.inspect.logio``).
"""

from __future__ import annotations

import io
from collections.abc import Iterator
from pathlib import Path

CAN_ERR_FLAG = 0x20000000  # python-can's canutils constants
CAN_ERR_BUSERROR = 0x00000080
BLOCK_BYTES = 1 << 20  # [bytes] read at a time
_DIRECTIONS = frozenset(("R", "r", "T", "t"))


class Frame:
    """A classic CAN data frame of a log: the ``can.Message`` attributes a reader uses."""

    __slots__ = ("arbitration_id", "channel", "data", "dlc", "is_extended_id", "is_rx",
                 "timestamp")  # fmt: skip
    is_error_frame = is_remote_frame = is_fd = False
    bitrate_switch = error_state_indicator = False

    def __init__(self, timestamp, channel, arbitration_id, is_extended_id, data, is_rx) -> None:
        self.timestamp = timestamp
        self.channel = channel
        self.arbitration_id = arbitration_id
        self.is_extended_id = is_extended_id
        self.data = data
        self.dlc = len(data)
        self.is_rx = is_rx

    def __len__(self) -> int:
        return self.dlc


def _python_can(line: str):
    """The frame python-can reads from ``line`` (None for a blank one)."""
    from can.io.canutils import CanutilsLogReader

    return next(iter(CanutilsLogReader(io.StringIO(line))), None)


def parse_line(line: str):
    """One line as python-can reads it: a ``Frame`` for the usual one, else python-can's own
    ``can.Message`` (None for a blank line). The timestamp, ID and channel are computed with
    python-can's own expressions; what they cannot take goes to python-can."""
    parts = line.split()
    n = len(parts)
    is_rx = True
    if n == 4 and parts[3] in _DIRECTIONS:
        is_rx = parts[3] in ("R", "r")
    elif n != 3:
        return _python_can(line) if n else None
    can_id, sep, data = parts[2].partition("#")
    try:
        if not sep:
            raise ValueError
        fid = int(can_id, 16)
        # FD ("##"), remote ("R"), an odd number of digits: not hex pairs, python-can's
        payload = bytearray.fromhex(data)
        ts = float(parts[0][1:-1])
    except ValueError:
        return _python_can(line)  # python-can's reading, or its error
    if fid & CAN_ERR_FLAG and fid & CAN_ERR_BUSERROR:
        return _python_can(line)  # an error frame
    channel = parts[1]
    ch = int(channel) if channel.isdigit() else channel
    return Frame(ts, ch, fid & 0x1FFFFFFF, len(can_id) > 3, payload, is_rx)


def read_candump(path: str | Path) -> Iterator:
    """The frames of a candump -L file, in file order (see the module docstring)."""
    with open(path, encoding="utf-8", errors="strict", newline=None) as fh:
        rest = ""
        while block := fh.read(BLOCK_BYTES):
            lines = (rest + block).split("\n")
            rest = lines.pop()
            for line in lines:
                msg = parse_line(line)
                if msg is not None:
                    yield msg
        if rest:
            msg = parse_line(rest)
            if msg is not None:
                yield msg

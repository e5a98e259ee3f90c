"""Whether a log file on disk was cut short (a logger killed, a copy interrupted).

``truncation(path)`` looks at the file's end only (cheap, whatever its length) and says why it
is truncated, or None:

- ``.blf``: an object (a container of frames) runs past the end of the file, or the file is
  shorter than its header's ``file_size`` (python-can's reader stops silently at a cut);
- ``.asc``: no ``End TriggerBlock`` line at its end (every writer closes the block with it);
- ``.log``, ``.csv``, ``.trc``: the last line has no newline (it was cut mid-frame).
"""

from __future__ import annotations

import struct
from pathlib import Path

BLF_HEADER = struct.Struct("<4sLBBBBBBBBQQLL8H8H")  # python-can's FILE_HEADER_STRUCT
BLF_OBJECT = struct.Struct("<4sHHLL")  # signature, header size, version, object size, type
ASC_END = b"End TriggerBlock"
TAIL_BYTES = 256
LINE_SUFFIXES = (".log", ".csv", ".trc")


def truncation(path: str | Path) -> str | None:
    """Why the log at ``path`` looks cut short, or None (see the module docstring)."""
    path = Path(path)
    suffix = path.suffix.lower()
    try:
        size = path.stat().st_size
        with path.open("rb") as fh:
            if suffix == ".blf":
                return _blf(fh, size)
            if size == 0:
                return None
            fh.seek(max(0, size - TAIL_BYTES))
            tail = fh.read()
    except OSError:
        return None  # the reader has said what is wrong with the file
    if suffix == ".asc" and ASC_END not in tail:
        return f"no '{ASC_END.decode()}' line at its end"
    if suffix in LINE_SUFFIXES and not tail.endswith(b"\n"):
        return "its last line is cut"
    return None


def _blf(fh, size: int) -> str | None:
    head = fh.read(BLF_HEADER.size)
    if len(head) < BLF_HEADER.size or head[:4] != b"LOGG":
        return None  # not a BLF file: the reader refuses it
    fields = BLF_HEADER.unpack(head)
    header_size, file_size = fields[1], fields[10]
    pos = header_size
    while pos + BLF_OBJECT.size <= size:
        fh.seek(pos)
        sig, _hs, _v, obj_size, _t = BLF_OBJECT.unpack(fh.read(BLF_OBJECT.size))
        if sig != b"LOBJ" or obj_size < BLF_OBJECT.size:
            return None  # broken, not cut: the reader says so
        pos += obj_size + obj_size % 4
        if pos > size + 3:
            return f"its last object ends {pos - size} bytes past the end of the file"
    if pos < size and size - pos < BLF_OBJECT.size:
        return "its last object header is cut"
    if file_size > size:
        return f"it holds {size} of the {file_size} bytes its header announces"
    return None

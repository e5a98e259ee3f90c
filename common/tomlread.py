"""TOML text to a dict, with one error type for everything a user's file can do wrong.

``read_toml(text)`` is ``tomllib.loads`` except that a document nested deeper than the parser's
recursion allows (a table or array inside thousands of others: Python's RecursionError, 3000
lines of traceback) is a ``tomllib.TOMLDecodeError`` like any other malformed file, so each
caller's one-sentence handling of bad TOML covers it.

``read_toml_file(path)`` reads the file first, the same way: a file that is not UTF-8 text (a
binary file, another encoding) or larger than ``MAX_TOML_BYTES`` is a ``TOMLDecodeError``
too, never a UnicodeDecodeError (``tools.cli.fileio.read_text`` is the tools' reader; ``ecu/``
and ``plant/`` do not import ``tools/``).
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path
from typing import Any

MAX_TOML_BYTES = 64 * 1024 * 1024  # [bytes] largest TOML file read (tools.cli.fileio's limit)


def read_toml(text: str) -> dict[str, Any]:
    try:
        return tomllib.loads(text)
    except RecursionError:
        raise tomllib.TOMLDecodeError(
            "nested too deep to read: arrays or tables inside thousands of others"
        ) from None


def read_toml_file(path: str | Path) -> dict[str, Any]:
    """``read_toml`` of the UTF-8 text of ``path`` (a leading BOM dropped); OSError as
    ``open`` raises it."""
    with open(path, "rb") as fh:
        # read(n) allocates n bytes first: ask for the file's size (+1: it grew), not the limit
        size = os.fstat(fh.fileno()).st_size
        data = fh.read(min(size, MAX_TOML_BYTES) + 1 if size else MAX_TOML_BYTES + 1)
        if size and len(data) > size:  # it grew meanwhile: up to the limit
            data += fh.read(max(MAX_TOML_BYTES + 1 - len(data), 0))
    if len(data) > MAX_TOML_BYTES:
        raise tomllib.TOMLDecodeError(f"larger than {MAX_TOML_BYTES // 2**20} MiB; is it the file?")
    if b"\0" in data:
        raise tomllib.TOMLDecodeError("a binary file, not a text file")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise tomllib.TOMLDecodeError(
            f"not UTF-8 text (byte {exc.start}); save it as UTF-8"
        ) from None
    return read_toml(text)

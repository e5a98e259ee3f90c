"""DBC files parsed once per process: the ECU's codecs and the plant's encoders share them.

``load_dbc(paths)`` parses one or more DBC files into one cantools database (in order, as
``Database.add_dbc_file`` would) and keeps it: the next call with the same files, unchanged
(same resolved path, modification time in ns and size), returns the same database without
parsing. A campaign worker builds plant and ECU for every run (four DBC parses, about half of
a run's construction time); with the cache it parses each DBC once. A file changed on disk is
parsed again; a missing or broken file is a ``ConfigError`` of one sentence (never cached).

The database returned is shared: read it, never change it (nothing in vecu does; a loader
that changes messages, like replay's lenient one for another car's DBC, does not use this).
At most ``MAX_ENTRIES`` sets of files are kept, the oldest dropped first.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import cantools

from common.errors import ConfigError

MAX_ENTRIES = 32
_cache: dict[tuple, cantools.database.can.Database] = {}


def _key(p: Path) -> tuple[str, int, int]:
    if not p.is_file():
        raise ConfigError(f"DBC file {p} does not exist; give the path of a .dbc file")
    st = p.stat()
    return str(p.resolve()), st.st_mtime_ns, st.st_size


def load_dbc(paths: str | Path | Iterable[str | Path]) -> cantools.database.can.Database:
    """One database of ``paths`` (parsed once while the files are unchanged; read-only)."""
    if isinstance(paths, str | Path):
        paths = [paths]
    files = [Path(p) for p in paths]
    key = tuple(_key(p) for p in files)
    db = _cache.get(key)
    if db is not None:
        return db
    db = cantools.database.can.Database()
    for p in files:
        try:
            db.add_dbc_file(str(p))
        except Exception as exc:  # cantools raises several types for a broken file
            text = str(exc).strip()
            first = text.splitlines()[0] if text else type(exc).__name__
            raise ConfigError(f"DBC file {p} cannot be parsed ({first}); fix the file") from None
    while len(_cache) >= MAX_ENTRIES:
        _cache.pop(next(iter(_cache)))
    _cache[key] = db
    return db


def clear() -> None:
    """Forget every parsed database (tests)."""
    _cache.clear()

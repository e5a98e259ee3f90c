"""DBC files parsed once per process: the ECU's codecs and the plant's encoders share a parse.

``load_dbc(paths)`` parses one or more DBC files into one cantools database (in order, as
``Database.add_dbc_file`` would) and keeps it as pickled bytes: the next call with the same
files, unchanged (same resolved path, modification time in ns and size), unpickles a fresh
copy instead of parsing (about 0.3-0.7 ms instead of 3-9 ms a file). A campaign worker
builds plant and ECU for every run (four DBC parses, most of a run's construction time);
with the cache it parses each DBC once. Every call returns a database of its own (a caller
may change it). A file changed on disk is parsed again; a missing or broken file is a
``ConfigError`` of one sentence (never kept). At most ``MAX_ENTRIES`` sets of files are
kept, the oldest dropped first.

``with uncached():`` parses afresh and keeps nothing: the FMU's slave (``tools.fmu.slave``)
builds its codecs so. pythonfmu 0.7 releases some of an instance's references twice when a
call fails (the slave balances the ones it knows of); objects made inside an FMU call that
outlive the instance (a cache entry) turned that into a crash in a later garbage collection
of the process hosting the FMU (tests/fmu/test_fmu_errors.py), so inside an FMU nothing is
kept, as before the cache.
"""

from __future__ import annotations

import pickle
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

import cantools

from common.errors import ConfigError

MAX_ENTRIES = 32
_cache: dict[tuple, bytes] = {}
_uncached = 0  # > 0 inside ``uncached()``


def _key(p: Path) -> tuple[str, int, int]:
    if not p.is_file():
        raise ConfigError(f"DBC file {p} does not exist; give the path of a .dbc file")
    st = p.stat()
    return str(p.resolve()), st.st_mtime_ns, st.st_size


def load_dbc(paths: str | Path | Iterable[str | Path]) -> cantools.database.can.Database:
    """A database of ``paths`` of its own (parsed once while the files are unchanged)."""
    if isinstance(paths, str | Path):
        paths = [paths]
    files = [Path(p) for p in paths]
    key = tuple(_key(p) for p in files)
    kept = _cache.get(key) if not _uncached else None
    if kept is not None:
        return pickle.loads(kept)
    db = cantools.database.can.Database()
    for p in files:
        try:
            db.add_dbc_file(str(p))
        except Exception as exc:  # cantools raises several types for a broken file
            text = str(exc).strip()
            first = text.splitlines()[0] if text else type(exc).__name__
            raise ConfigError(f"DBC file {p} cannot be parsed ({first}); fix the file") from None
    if _uncached:
        return db
    try:
        data = pickle.dumps(db, protocol=pickle.HIGHEST_PROTOCOL)
    except (pickle.PicklingError, TypeError, AttributeError):  # not kept: parsed every time
        return db
    while len(_cache) >= MAX_ENTRIES:
        _cache.pop(next(iter(_cache)))
    _cache[key] = data
    return db


@contextmanager
def uncached() -> Iterator[None]:
    """Inside: every load parses afresh and nothing is kept (see the module docstring)."""
    global _uncached
    _uncached += 1
    try:
        yield
    finally:
        _uncached -= 1


def clear() -> None:
    """Forget every parsed database (tests)."""
    _cache.clear()

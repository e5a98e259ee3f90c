"""DBC files parsed once per process: the ECU's codecs and the plant's encoders share a parse.

``load_dbc(paths)`` parses one or more DBC files into one cantools database (in order, as
``Database.add_dbc_file`` would) and keeps it as pickled bytes: the next call with the same
files, unchanged (same resolved path, modification time in ns and size), unpickles a fresh
copy instead of parsing (about 0.3-0.7 ms instead of 3-9 ms a file). A campaign worker
builds plant and ECU for every run (four DBC parses, most of a run's construction time);
with the cache it parses each DBC once. Every call returns a database of its own (a caller
may change it). A file changed on disk is parsed again; a missing or broken file is a
``ConfigError`` of one sentence (never kept), quoting at most an excerpt of the file
(``parse_error``); a file given twice is read once, and messages a file defines twice are one
warning in the log instead of cantools' two lines per message (``add_files``). At most
``MAX_ENTRIES`` sets of files are kept, the oldest dropped first.

``with uncached():`` parses afresh and keeps nothing: the FMU's slave (``tools.fmu.slave``)
builds its codecs so. pythonfmu 0.7 releases some of an instance's references twice when a
call fails (the slave balances the ones it knows of); objects made inside an FMU call that
outlive the instance (a cache entry) turned that into a crash in a later garbage collection
of the process hosting the FMU (tests/fmu/test_fmu_errors.py), so inside an FMU nothing is
kept, as before the cache.
"""

from __future__ import annotations

import logging
import pickle
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

import cantools

from vecu.common.errors import EXCERPT_CHARS, ConfigError, excerpt, printable

log = logging.getLogger(__name__)
MAX_ENTRIES = 32
MARK = ">>!<<"  # where cantools' (textparser's) syntax error points in the quoted line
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
    add_files(db, files)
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


def add_files(db: cantools.database.can.Database, files: Iterable[Path]) -> None:
    """Parse ``files`` into ``db``: a broken file is a ``ConfigError`` (``parse_error``), a
    file given twice is read once, messages defined twice are one warning (``duplicates``)
    instead of cantools' two log lines per message."""
    unique: dict[Path, Path] = {}
    for p in files:
        unique.setdefault(p.resolve(), p)
    files = list(unique.values())
    with _quiet_overwrites():
        for p in files:
            try:
                db.add_dbc_file(str(p))
            except Exception as exc:  # cantools raises several types for a broken file
                raise ConfigError(parse_error(p, exc)) from None
    twice = duplicates(db)
    if twice:
        shown = ", ".join(twice[:5]) + (f" and {len(twice) - 5} more" if len(twice) > 5 else "")
        log.warning(
            "DBC file %s defines %s more than once; the last definition is used",
            " + ".join(str(p) for p in files),
            shown,
        )


def duplicates(db: cantools.database.can.Database) -> list[str]:
    """The messages ``db`` holds twice (the same name or frame ID), e.g. "WHEEL_SPEEDS (0x1A0)"."""
    names: dict[str, int] = {}
    ids: dict[tuple[int, bool], int] = {}
    for m in db.messages:
        names[m.name] = names.get(m.name, 0) + 1
        key = (m.frame_id, bool(m.is_extended_frame))
        ids[key] = ids.get(key, 0) + 1
    out = []
    for m in db.messages:
        label = f"{printable(m.name)} (0x{m.frame_id:X})"
        twice = names[m.name] > 1 or ids[(m.frame_id, bool(m.is_extended_frame))] > 1
        if twice and label not in out:
            out.append(label)
    return out


class _NoOverwrite(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        return not str(record.msg).startswith("Overwriting message")


@contextmanager
def _quiet_overwrites() -> Iterator[None]:
    """cantools' "Overwriting message ..." log lines left out (``add_files`` says it once)."""
    quiet = _NoOverwrite()
    cantools_log = logging.getLogger("cantools.database.can.database")
    cantools_log.addFilter(quiet)
    try:
        yield
    finally:
        cantools_log.removeFilter(quiet)


def parse_error(path: str | Path, exc: BaseException) -> str:
    """The sentence for a DBC file cantools could not parse: its first line, the file's text
    it quotes cut to an excerpt around the place it points at (a binary file's bytes or a
    line of 50 MB are never repeated whole)."""
    text = str(exc).strip()
    first = text.split("\n", 1)[0].strip() if text else type(exc).__name__
    head, quote, rest = first.partition(': "')
    if quote and MARK in rest:  # 'Invalid syntax at line 5, column 9: "BA_ >>!<<xyz..."'
        before, _, after = rest.removesuffix('"').partition(MARK)
        n = EXCERPT_CHARS // 2
        what = f'{excerpt(head)}: "{excerpt(before, n, end=True)}{MARK}{excerpt(after, n)}"'
    else:
        what = excerpt(first, 2 * EXCERPT_CHARS)
    return f"DBC file {path} cannot be parsed ({what}); fix the file"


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

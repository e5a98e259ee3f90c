"""DBC files -> one cantools database, for the plant's side of the contract."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import cantools

from vecu.common.dbcfiles import load_dbc


def load(paths: str | Path | Iterable[str | Path]) -> cantools.database.can.Database:
    """Parse one or more DBC files into one database; a missing or broken file is a
    ``ConfigError`` of one sentence. Parsed once per process while the files are unchanged
    (``common.dbcfiles``); each call gets a database of its own."""
    return load_dbc(paths)


def attribute(obj, name: str, default=None):
    """A DBC attribute (``BA_``) of a cantools message or signal, or ``default``."""
    attrs = getattr(getattr(obj, "dbc", None), "attributes", None) or {}
    return attrs[name].value if name in attrs else default

"""Another car's DBC, loaded leniently: only the messages a mapping reads must be sound.

Real DBCs carry defects in messages nobody uses (overlapping signals, signals that do not
fit in the frame). ``load_foreign_dbc`` parses with cantools' ``strict=False``; then
``check_used`` re-checks the messages a mapping reads strictly (``Message.refresh(strict=
True)``): a defect there is a ``ConfigError`` naming the message, a defect elsewhere is one
warning (``broken_messages``) listing them, and the replay goes on.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import cantools

from vecu.common.dbcfiles import add_files
from vecu.common.errors import ConfigError, excerpt
from vecu.tools.cli.fileio import check_dbc, require_messages


def load_foreign_dbc(path: str | Path, option: str = "--dbc") -> cantools.database.can.Database:
    """Parse a DBC file without the strict layout checks. The file goes through the input
    boundary first (``tools.cli.fileio.check_dbc``: missing, a folder, binary, not UTF-8 are one
    sentence naming ``option``); a broken file is a ``ConfigError`` quoting an excerpt of it,
    a file that defines no message (not a DBC, or an empty one) a ``UserError``."""
    p = check_dbc(path, option)
    db = cantools.database.can.Database(strict=False)
    add_files(db, [p])  # a broken file: one sentence quoting an excerpt of it
    require_messages(db, p, option)
    return db


def message_defect(msg) -> str | None:
    """cantools' strict complaint about ``msg`` (overlapping or oversized signals), or None."""
    try:
        msg.refresh(strict=True)
    except Exception as exc:  # cantools.database.errors.Error and friends
        text = str(exc).strip()
        return excerpt(text.split("\n", 1)[0], 160) if text else type(exc).__name__
    finally:
        msg.refresh(strict=False)
    return None


def check_used(db, used: Iterable[str], where: str = "the DBC") -> None:
    """``ConfigError`` if a message the mapping reads has a layout defect."""
    for name in sorted(set(used)):
        defect = message_defect(db.get_message_by_name(name))
        if defect is not None:
            raise ConfigError(
                f"{where}: message {name}, which the mapping reads, is broken in the DBC "
                f"({defect.rstrip('.')}); fix its signals in the DBC"
            )


def broken_messages(db, used: Iterable[str] = ()) -> dict[str, str]:
    """The messages outside ``used`` that a strict load would refuse, with the reason."""
    skip = set(used)
    out = {}
    for msg in db.messages:
        if msg.name in skip:
            continue
        defect = message_defect(msg)
        if defect is not None:
            out[msg.name] = defect
    return out

"""The foreign side of a replay set up from the command line: DBC, mapping, parameters.

``load_foreign(mapping, dbc, params)`` loads the car's DBC leniently (``dbcload``), the
mapping against it (``file.load_mapping``, with ``params`` overriding the mapping's), and
collects the warnings the run can go on with (broken messages the mapping does not read; a
``scale`` that looks like a unit conversion on an entry whose unit is converted already,
``scale_warnings``: the factor would apply twice).
None when neither --mapping nor --dbc is given (a log of our own bus).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from vecu.tools.cli.errors import UserError
from vecu.tools.mapping.dbcload import broken_messages, load_foreign_dbc
from vecu.tools.mapping.file import Mapping, load_mapping
from vecu.tools.mapping.units import scale_as_unit, to_si

BROKEN_LISTED = 8


@dataclass
class Foreign:
    db: object
    mapping: Mapping
    warnings: list[str] = field(default_factory=list)


def load_foreign(mapping: str | None, dbc: Path | None, params: str | None) -> Foreign | None:
    if mapping is None and dbc is None:
        return None
    if dbc is None:
        raise UserError("--mapping needs the car's DBC: add --dbc FILE")
    if mapping is None:
        raise UserError("--dbc is the other car's DBC and needs --mapping FILE as well")
    db = load_foreign_dbc(dbc)
    m = load_mapping(mapping, db, params=params)
    warnings = []
    broken = broken_messages(db, m.messages())
    if broken:
        names = sorted(broken)
        shown = ", ".join(names[:BROKEN_LISTED]) + (
            f" and {len(names) - BROKEN_LISTED} more" if len(names) > BROKEN_LISTED else ""
        )
        first = broken[names[0]].rstrip(".")
        warnings.append(
            f"the DBC {dbc.name} has {len(names)} broken message{'s' if len(names) > 1 else ''} "
            f"the mapping does not read, ignored: {shown} ({first})"
        )
    return Foreign(db, m, warnings + scale_warnings(m))


def scale_warnings(m: Mapping) -> list[str]:
    """One warning per entry whose scale repeats a unit conversion its unit already makes."""
    out = []
    for table, sources in (("inputs", m.inputs), ("reference", m.reference)):
        for name, src in sources.items():
            looks = scale_as_unit(src.scale)
            if not looks or not src.unit or to_si(src.unit) == 1.0:
                continue
            key = m.keys.get(name, name) if table == "inputs" else name
            out.append(
                f"{m.path.name}:{src.line}: {table}.{key} has scale = {src.scale:g}, a {looks} "
                f"factor, on top of its unit {src.unit!r}, which is converted to {src.si_unit} "
                f"already: the factor applies twice; remove scale unless the signal needs it"
            )
    return out

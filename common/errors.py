"""Errors a user can fix: bad configuration, DBC or parameter files.

Entry points print ``str(error)`` as one sentence and exit non-zero; no traceback.

A message that quotes a user's file quotes ``excerpt(text)``: at most ``EXCERPT_CHARS``
characters, every non-printable one escaped (a binary file's bytes, a terminal's escape
sequences, a line of 50 MB never reach stderr whole); ``printable(text)`` escapes only.
"""

from __future__ import annotations

EXCERPT_CHARS = 80  # [characters] of a user's file quoted in a message


class ConfigError(ValueError):
    """A configuration, parameter file or DBC that the ECU cannot run with.

    The message is one sentence that says what is wrong and how to fix it.
    """


def _shown(c: str) -> str:
    return c if c.isprintable() else c.encode("unicode_escape", "backslashreplace").decode()


def printable(text: str) -> str:
    """``text`` with every non-printable character escaped (``\\n``, ``\\x1b``, ``\\udcff``)."""
    return text if text.isprintable() else "".join(map(_shown, text))


def excerpt(text: str, limit: int = EXCERPT_CHARS, *, end: bool = False) -> str:
    """At most ``limit`` printable characters of ``text``, its start (``end``: its end);
    "..." marks the cut."""
    if len(text) <= limit and text.isprintable():
        return text
    chars = reversed(text) if end else iter(text)
    parts: list[str] = []
    size = 0
    for c in chars:
        piece = _shown(c)
        if size + len(piece) > limit - 3:
            parts.append("...")
            break
        parts.append(piece)
        size += len(piece)
    return "".join(reversed(parts) if end else parts)

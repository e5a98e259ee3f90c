"""TOML text to a dict, with one error type for everything a user's file can do wrong.

``read_toml(text)`` is ``tomllib.loads`` except that a document nested deeper than the parser's
recursion allows (a table or array inside thousands of others: Python's RecursionError, 3000
lines of traceback) is a ``tomllib.TOMLDecodeError`` like any other malformed file, so each
caller's one-sentence handling of bad TOML covers it.
"""

from __future__ import annotations

import tomllib
from typing import Any


def read_toml(text: str) -> dict[str, Any]:
    try:
        return tomllib.loads(text)
    except RecursionError:
        raise tomllib.TOMLDecodeError(
            "nested too deep to read: arrays or tables inside thousands of others"
        ) from None

"""User-facing errors of the command line."""

from __future__ import annotations


class UserError(Exception):
    """A mistake the user can fix (bad option, missing file, unreachable bus).

    ``vecu`` prints the message as one line and exits with status 2.
    """

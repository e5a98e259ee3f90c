"""The command line: the ``vecu`` entry point, its subcommands and the plumbing they share.

    entry          the ``vecu`` parser and ``main`` (one-line errors, exit statuses, Ctrl-C)
    commands/      the table of subcommands and one module per subcommand
    argtypes       ``type=`` functions for numbers (finite, in range)
    busopts        ``--interface/--channel/...``: the bus a command opens
    plantopts      the plant's options (scenario, model, sensors); ``vary``: ``--vary``
    modes          ``--mode`` of the commands that run the ECU
    errors         ``UserError``: a mistake the user can fix (one line, exit 2)
    fileio         reading the user's files and writing outputs, the same safe way everywhere
    outdir         an output folder owned by one command at a time
    progress       progress on stderr; ``compilewatch``: numba's cold compile announced
    shutdown       SIGINT and SIGTERM for long-running commands
    summary        the exit summary of a run; ``verdict``: its exit status

``main`` imports ``entry`` when called, so a module that needs only the plumbing (``errors``,
``fileio``, ...) does not load the parser.
"""

from __future__ import annotations

from collections.abc import Sequence


def main(argv: Sequence[str] | None = None) -> int:
    """The ``vecu`` console script: ``tools.cli.entry.main``."""
    from vecu.tools.cli.entry import main as entry_main

    return entry_main(argv)

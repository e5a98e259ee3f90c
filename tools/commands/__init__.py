"""One module per ``vecu`` subcommand.

Each module exports ``NAME`` (the subcommand), ``HELP`` (one line),
``add_arguments(parser)`` and ``run(args) -> int``. Register new modules in
``COMMANDS`` (the order is the order of ``vecu --help``).
"""

from __future__ import annotations

COMMANDS: list[str] = [
    "run",
    "plant",
    "ecu",
    "dump",
    "replay",
    "report",
    "bench",
    "hil_check",
    "tirefit",
    "dbc_doc",
]

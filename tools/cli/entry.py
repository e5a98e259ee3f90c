"""The ``vecu`` entry point: the parser and ``main``; one module per subcommand (``commands``).

The parser is built from the light table ``tools.cli.commands.COMMANDS``: ``vecu --help``
imports no subcommand module (so no numba, plant or ECU), and ``vecu NAME ...`` imports
NAME's module alone, which adds its full options and description; a subcommand's module
imports at its top only what its options need (its work's modules inside ``run``), so
``vecu NAME --help`` loads no numba, python-can or plant either. python-can is loaded
without asammdf (``tools.inspect.mf4gate``) until an MF4 file needs it.

A user's mistake (a wrong option or number, ``UserError``, ``ConfigError``, a missing
or unreadable file, a bus that cannot be opened, a scenario the plant cannot simulate) is
printed as one sentence on stderr with exit status 2, never a traceback (argparse's usage
text is left out: ``vecu CMD --help`` has it); the sentence is one printable line of at
most ``MAX_MESSAGE_CHARS`` (``one_line``: what it quotes of an argument or a file cannot
break the line or flood the terminal); Ctrl-C (SIGINT) and SIGTERM, during start-up
imports too, print "interrupted" and exit with 130 and 143 (``tools.cli.shutdown``). Exit
status 1 is the command's own verdict (a run with no valid estimate or figures that cannot
be computed, a failed HIL check), stated on stderr;
``vecu mapping check`` exits 3 when nothing failed but some checks could not run (the log
lacks the motion: the mapping is not confirmed).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Sequence
from typing import NoReturn

from vecu.common.errors import ConfigError, excerpt, printable
from vecu.tools.cli.commands import COMMANDS
from vecu.tools.cli.errors import UserError
from vecu.tools.cli.shutdown import EXIT_SIGINT, EXIT_SIGTERM, SignalGuard, Terminated
from vecu.tools.inspect.mf4gate import defer_asammdf

DESCRIPTION = """\
vecu: a virtual ECU on CAN running a software sensor: an extended Kalman filter
(ekf, the default for a calibrated vehicle file) or the Ouahi & Saka unknown-input
observer it grew from (paper).

From four ABS wheel speeds, the steering angle and the IMU it estimates the
vehicle speeds, the per-wheel tire forces and the per-wheel torques, with a
quality per estimate, and sends them as CAN frames defined in the shipped DBC files.

Start with:  vecu run            (plant + ECU on the embedded virtual bus)
Then:        vecu <command> --help
"""

LOG_LEVELS = (logging.WARNING, logging.INFO, logging.DEBUG)


MAX_MESSAGE_CHARS = 1000  # [characters] of an error sentence on stderr


def one_line(text: str, limit: int = MAX_MESSAGE_CHARS) -> str:
    """An error message as one printable line of at most ``limit`` characters: newlines and
    other control characters escaped (``common.errors.printable``); a longer one keeps its
    start (the option it names) and its end (the fix), "... ..." between them."""
    text = text.strip()
    shown = printable(text) if len(text) <= limit else ""
    if shown and len(shown) <= limit:
        return shown
    return f"{excerpt(text, limit * 2 // 3)} {excerpt(text, limit // 3 - 1, end=True)}"


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one sentence (no usage block) and exit 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, one_line(f"{self.prog}: error: {message}; see {self.prog} --help") + "\n")


def command_in(argv: Sequence[str]) -> str | None:
    """The subcommand named in ``argv``: its first word that is not a global option."""
    for word in argv:
        if word == "--":
            return None
        if not word.startswith("-"):
            return word
    return None


def verbosity_in(argv: Sequence[str]) -> int:
    """The count of ``-v`` / ``--verbose`` before the subcommand (argparse checks the rest)."""
    count = 0
    for word in argv:
        if word == "--verbose":
            count += 1
        elif word.startswith("-v") and set(word[1:]) == {"v"}:
            count += len(word) - 1
        elif not word.startswith("-"):
            break
    return count


def build_parser(load: str | None = None) -> argparse.ArgumentParser:
    """The ``vecu`` parser; only the subcommand ``load`` (if any) has its module imported.

    The other subcommands are listed with their one-line help from the table.
    """
    parser = OneLineParser(
        prog="vecu",
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, row in COMMANDS.items():
        if name != load:
            sub.add_parser(name, help=row.help, description=row.help)
            continue
        mod = importlib.import_module(f"vecu.tools.cli.commands.{row.module}")
        p = sub.add_parser(
            name,
            help=row.help,
            description=getattr(mod, "DESCRIPTION", row.help),
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def _model_range_error(exc: BaseException) -> bool:
    """Whether ``exc`` is the plant's ModelRangeError (without importing the plant)."""
    base = sys.modules.get("vecu.plant.models.base")  # loaded if it raised
    cls = getattr(base, "ModelRangeError", None)
    return cls is not None and isinstance(exc, cls)


def _error(message: str) -> int:
    """A user's mistake: ``message`` as one line on stderr (``one_line``), exit status 2."""
    print(one_line(message), file=sys.stderr)
    return 2


def _user_error(prefix: str, exc: Exception) -> str | None:
    """The sentence for ``exc`` if it is a user's mistake (module docstring), else None."""
    if isinstance(exc, (UserError, ConfigError)):
        return f"{prefix}: error: {exc}"
    if isinstance(exc, FileNotFoundError):
        return f"{prefix}: error: file not found: {exc.filename or exc}"
    if isinstance(exc, (IsADirectoryError, NotADirectoryError, PermissionError)):
        # a last net: the commands check their paths first and name the option
        return f"{prefix}: error: cannot use {exc.filename!r} ({exc.strerror})"
    if _model_range_error(exc):  # a scenario that drives the model out of its range
        return (f"{prefix}: error: {exc}; make the scenario milder (it must end above ~3 m/s "
                "without a spin)")  # fmt: skip
    return None


def _interrupted(prefix: str, signal_name: str | None) -> int:
    """Say "interrupted" on stderr; 130 after SIGINT, 143 after SIGTERM."""
    term = signal_name == "SIGTERM"
    print(f"{prefix}: interrupted{' by SIGTERM' if term else ''}", file=sys.stderr)
    # CPython's ``python -m`` ends the process by SIGINT (exit -2, whatever main returns)
    # when a KeyboardInterrupt has once left code run from a string, even one caught later
    # (Py_RunMain's unhandled-interrupt flag; scipy's array_api_compat runs
    # ``exec("from numpy import *")`` while it is imported): seen in 9 of 30 Ctrl-C within
    # the first second of ``vecu identify``. Running code from a string clears the flag.
    exec("None")
    return EXIT_SIGTERM if term else EXIT_SIGINT


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    name = command_in(argv)
    prefix = f"vecu {name}" if name in COMMANDS else "vecu"
    with SignalGuard() as guard:
        return _main(argv, prefix, name, guard)


def _main(argv: list[str], prefix: str, name: str | None, guard: SignalGuard) -> int:
    # python-can without asammdf (1 s of imports) unless an MF4 file needs it (mf4gate)
    lift = defer_asammdf()
    try:
        # logging is set up before the subcommand's imports: their warnings (e.g. an
        # unwritable numba cache) are formatted like every other
        logging.basicConfig(
            level=LOG_LEVELS[min(verbosity_in(argv), 2)],
            format="%(levelname)s %(name)s: %(message)s",
        )
        parser = build_parser(name if name in COMMANDS else None)
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:  # a usage error (2, already printed) is returned
            if exc.code in (0, None):  # --help: argparse's own exit
                raise
            return exc.code if isinstance(exc.code, int) else 2
        if not getattr(args, "_run", None):
            parser.print_help()
            return 0
        return int(args._run(args) or 0)
    except KeyboardInterrupt as exc:
        return _interrupted(prefix, "SIGTERM" if isinstance(exc, Terminated) else "SIGINT")
    except Exception as exc:
        if guard.signal_name is not None:
            # the signal came out as another error (an extension module's ImportError):
            # it is the interruption that is reported (tools.cli.shutdown)
            return _interrupted(prefix, guard.signal_name)
        message = _user_error(prefix, exc)
        if message is None:
            raise
        return _error(message)
    finally:
        lift()

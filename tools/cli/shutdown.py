"""Clean shutdown on SIGINT and SIGTERM for long-running commands.

    with StopFlag() as stop:
        while not stop():
            ...
A signal only sets the flag; the loop finishes its cycle, then the command flushes
its logs, shuts the bus down, prints its summary (saying "interrupted") and exits with
``stop.exit_status`` (130 after SIGINT, 143 after SIGTERM: 128 + the signal's number, as a
shell reports a process the signal ended). A second signal of the same kind restores the
previous behaviour (so a stuck program can still be interrupted).

Outside such loops ``vecu`` turns SIGTERM into ``Terminated`` (``raise_on_sigterm``), a
``KeyboardInterrupt`` as Ctrl-C raises: every command's cleanup (temporary files removed,
locks released, the bus shut down) runs for both, and the command line exits 130 or 143.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable

EXIT_SIGINT = 128 + signal.SIGINT  # 130
EXIT_SIGTERM = 128 + signal.SIGTERM  # 143


class Terminated(KeyboardInterrupt):
    """SIGTERM as an exception, raised where Ctrl-C raises ``KeyboardInterrupt``."""


def _raise_terminated(_signum, _frame) -> None:
    raise Terminated()


def raise_on_sigterm() -> Callable[[], None]:
    """Make SIGTERM raise ``Terminated`` (main thread only); returns a function restoring
    the previous handler."""
    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    old = signal.signal(signal.SIGTERM, _raise_terminated)
    return lambda: signal.signal(signal.SIGTERM, old)


def exit_status(signal_name: str | None) -> int:
    """128 + the signal's number (130 for SIGINT, the default, 143 for SIGTERM)."""
    if signal_name is None or signal_name not in signal.Signals.__members__:
        return EXIT_SIGINT
    return 128 + signal.Signals[signal_name].value


class StopFlag:
    """A flag set by SIGINT or SIGTERM while in its ``with`` block (module docstring)."""

    def __init__(self) -> None:
        self._event = threading.Event()
        self.signal_name: str | None = None
        self._old: dict[int, object] = {}

    def __call__(self) -> bool:
        return self._event.is_set()

    @property
    def exit_status(self) -> int | None:
        """130 / 143 after SIGINT / SIGTERM (130 after ``set()``), None before a stop."""
        return exit_status(self.signal_name) if self() else None

    def set(self, name: str = "request") -> None:
        self.signal_name = name
        self._event.set()

    def _handler(self, signum, _frame) -> None:
        self.set(signal.Signals(signum).name)
        signal.signal(signum, self._old.get(signum, signal.SIG_DFL))

    def __enter__(self) -> StopFlag:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handler)
        return self

    def __exit__(self, *exc) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)
        self._old.clear()

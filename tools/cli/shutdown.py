"""Clean shutdown on SIGINT and SIGTERM for long-running commands.

    with StopFlag() as stop:
        while not stop():
            ...
A signal only sets the flag; the loop finishes its cycle, then the command flushes
its logs, shuts the bus down, prints its summary (saying "interrupted") and exits with
``stop.exit_status`` (130 after SIGINT, 143 after SIGTERM: 128 + the signal's number, as a
shell reports a process the signal ended). A second signal of the same kind restores the
previous behaviour (so a stuck program can still be interrupted).

Outside such loops ``vecu`` raises ``KeyboardInterrupt`` on SIGINT and ``Terminated`` on
SIGTERM (``SignalGuard``): every command's cleanup (temporary files removed, locks released,
the bus shut down) runs for both, and the command line exits 130 or 143. The guard remembers
the signal, so that a signal is never lost or mistaken for another error, wherever it lands:
- raised inside a ctypes callback (llvmlite's object-cache notice while numba compiles), the
  exception is printed as "ignored" and dropped: the guard raises it again in the main
  thread RAISE_AGAIN_S later (``sys.unraisablehook``; seen: Ctrl-C within 1 s of ``vecu
  identify``, 3 of 60 tries, which then ran on to its end);
- raised while a C extension initialises (numba, scipy), it comes out as an ImportError
  ("numba._devicearray failed to import", "scipy is not installed"): the command line reports
  the interruption, not the error (``SignalGuard.signal_name``).
A signal ignored when ``vecu`` started (SIG_IGN: ``nohup``, a background job of a
non-interactive shell) stays ignored.
"""

from __future__ import annotations

import _thread
import signal
import sys
import threading
from collections.abc import Callable

EXIT_SIGINT = 128 + signal.SIGINT  # 130
EXIT_SIGTERM = 128 + signal.SIGTERM  # 143
RAISE_AGAIN_S = 0.02  # [s] from a dropped interrupt to raising it again (SignalGuard)


class Terminated(KeyboardInterrupt):
    """SIGTERM as an exception, raised where Ctrl-C raises ``KeyboardInterrupt``."""


class SignalGuard:
    """SIGINT raises ``KeyboardInterrupt``, SIGTERM ``Terminated``, and the first one is kept
    in ``signal_name`` (module docstring); main thread only (elsewhere it does nothing)."""

    def __init__(self) -> None:
        self.signal_name: str | None = None
        self._old: dict[int, object] = {}
        self._old_hook: Callable | None = None

    def _handler(self, signum, _frame) -> None:
        if self.signal_name is None:
            self.signal_name = signal.Signals(signum).name
        raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()

    def _unraisable(self, info) -> None:
        # an interrupt dropped where Python cannot raise (a ctypes callback, a __del__):
        # raised again in the main thread RAISE_AGAIN_S later, from another thread (raised
        # from here, it would land in this hook and be dropped again)
        if isinstance(info.exc_value, KeyboardInterrupt) and self.signal_name is not None:
            signum = signal.Signals[self.signal_name].value
            again = threading.Timer(RAISE_AGAIN_S, _thread.interrupt_main, (signum,))
            again.daemon = True
            again.start()
            return
        (self._old_hook or sys.__unraisablehook__)(info)

    def __enter__(self) -> SignalGuard:
        if threading.current_thread() is not threading.main_thread():
            return self
        for sig in (signal.SIGINT, signal.SIGTERM):
            if signal.getsignal(sig) is not signal.SIG_IGN:
                self._old[sig] = signal.signal(sig, self._handler)
        self._old_hook, sys.unraisablehook = sys.unraisablehook, self._unraisable
        return self

    def __exit__(self, *exc) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)
        self._old.clear()
        if self._old_hook is not None:
            sys.unraisablehook, self._old_hook = self._old_hook, None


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

"""Clean shutdown on SIGINT and SIGTERM for long-running commands.

    with StopFlag() as stop:
        while not stop():
            ...
A signal only sets the flag; the loop finishes its cycle, then the command flushes
its logs, shuts the bus down and prints its summary. A second signal of the same kind
restores the default behaviour (so a stuck program can still be interrupted).
"""

from __future__ import annotations

import signal
import threading


class StopFlag:
    def __init__(self) -> None:
        self._event = threading.Event()
        self.signal_name: str | None = None
        self._old: dict[int, object] = {}

    def __call__(self) -> bool:
        return self._event.is_set()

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

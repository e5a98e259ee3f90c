"""While numba compiles on a cold cache: the notice, a line every 10 s, and the real duration.

``tools.cli.progress.compile_notice`` starts a ``CompileWatch`` when the kernels a command needs
have no cached machine code (``progress.kernels_cold``). The compile itself runs where the
command first calls a kernel (numba compiles on the first call, in that thread); the watch is
a daemon thread beside it that
  - says how long the compile took the last time on this machine (``TIMES_FILE`` in the
    cache root, per command: a measured figure, not a guess; before any: 45 s on a quiet box,
    140 s under load, the figures measured here for vecu run);
  - prints ``<prefix>: still compiling (N s)`` every ``every_s`` seconds, so that a redirected
    stderr shows the process is alive;
  - sees the compile end by the cache itself (every kernel's index file written), prints
    ``<prefix>: compiled in N s`` and records N for the next time.
It never outlives the process (a daemon), and gives up after ``MAX_WATCH_S``.
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import IO

TIMES_FILE = "compile_times.json"  # in common.jit.cache_root(): {prefix: seconds}
POLL_S = 0.5  # [s] how often the cache is looked at
EVERY_S = 10.0  # [s] between "still compiling" lines
MAX_WATCH_S = 900.0  # [s] the watch stops after this (a compile that never ends is not ours)
FIRST_TIME = "about 45 s on a quiet 2-core box, up to 3x that under load"


def _times_path() -> Path:
    from vecu.common.jit import cache_root

    return cache_root() / TIMES_FILE


def last_duration(prefix: str) -> float | None:
    """[s] the compile of ``prefix``'s kernels measured last time on this machine."""
    try:
        v = json.loads(_times_path().read_text(encoding="utf-8")).get(prefix)
    except (OSError, ValueError, AttributeError):
        return None
    return float(v) if isinstance(v, int | float) and v > 0 else None


def _record(prefix: str, seconds: float) -> None:
    path = _times_path()
    try:
        data = json.loads(path.read_text(encoding="utf-8")) if path.exists() else {}
        if not isinstance(data, dict):
            data = {}
        data[prefix] = round(seconds, 1)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
        tmp.replace(path)
    except (OSError, ValueError):
        pass  # a cache that cannot be written costs only the next estimate


def estimate_text(prefix: str) -> str:
    last = last_duration(prefix)
    if last is None:
        return FIRST_TIME
    return f"{last:.0f} s the last time on this machine"


class CompileWatch:
    """The daemon thread of the module docstring; ``stop()`` ends it early (tests)."""

    def __init__(
        self,
        prefix: str,
        kernels: Iterable[str],
        stream: IO[str],
        cold: Callable[[Iterable[str]], bool],
        every_s: float = EVERY_S,
    ) -> None:
        self.prefix = prefix
        self.kernels = tuple(kernels)
        self.stream = stream
        self.cold = cold
        self.every_s = every_s
        self.seconds: float | None = None  # the compile's duration once seen to end
        self._t0 = time.monotonic()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._watch, name="vecu-compile-watch", daemon=True)
        self._thread.start()

    def _say(self, text: str) -> None:
        try:
            self.stream.write(f"{self.prefix}: {text}\n")
            self.stream.flush()
        except (OSError, ValueError):  # a closed stream: the process is ending
            self._stop.set()

    def _watch(self) -> None:
        next_line = self._t0 + self.every_s
        while not self._stop.wait(POLL_S):
            now = time.monotonic()
            if not self.cold(self.kernels):
                self.seconds = now - self._t0
                self._say(f"compiled in {self.seconds:.0f} s (cached for later starts)")
                _record(self.prefix, self.seconds)
                return
            if now - self._t0 > MAX_WATCH_S:
                return
            if now >= next_line:
                self._say(f"still compiling ({now - self._t0:.0f} s)")
                next_line += self.every_s

    def stop(self, timeout: float = 5.0) -> None:
        self._stop.set()
        self._thread.join(timeout)

    def join(self, timeout: float) -> None:
        self._thread.join(timeout)

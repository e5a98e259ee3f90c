"""The end of a replay's process without the interpreter's last walks over numba's objects.

When Python exits it clears every module and runs its cycle collector over whatever is left;
after a replay that is numba's and llvmlite's many objects (typing and lowering registries,
compiled libraries). ``freeze_at_exit()`` registers, once, an exit handler that freezes the
heap (``gc.freeze``: the collector ignores every object alive then), so that those walks find
nothing to do. Measured on the 2-core box (shared, load 3-4), ``vecu replay`` in a fresh
process after a warmup, 15 runs each way, alternating: the 90 s Subaru log 2.89 -> 2.58 s
wall (median; CPU 1.97 -> 1.68 s), a 60 s log of our bus 3.42 -> 2.60 s (CPU 2.34 -> 2.05 s).

Why it is safe: a frozen object is never collected, so only a finalizer of an object in a
reference cycle is skipped at exit (objects freed by their reference count are finalized as
always, and ``atexit``/``weakref.finalize`` callbacks are called, not collected). Nothing a
replay leaves depends on one: its files are written, flushed, closed and renamed into place
before the command returns (``CandumpWriter.stop``, ``CsvSink.close``, ``OutputDir.commit``;
after a failure ``OutputDir``'s ``with`` removes what was staged, and its lock), the bus is
shut down in a ``finally`` (``--realtime``), numba writes its cache when it compiles, not at
exit, and ``logging``'s own exit handler (registered earlier, so called later) flushes its
handlers by explicit calls. Only ``tools.cli.commands.replay.run``, the command of a process of
its own, registers it (``vecu warmup`` replays through ``replay_log``, without it).
"""

from __future__ import annotations

import atexit
import gc

_registered = False


def freeze_at_exit() -> None:
    """At the interpreter's exit, freeze the heap first (see the module docstring)."""
    global _registered
    if not _registered:
        atexit.register(gc.freeze)
        _registered = True

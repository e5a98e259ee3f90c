"""The end of a replay's process without the interpreter's last walks over numba's objects.

When Python exits it clears every module and runs its cycle collector over whatever is left;
after a replay that is numba's and llvmlite's many objects (typing and lowering registries,
compiled libraries): 0.3-0.6 s of a 1.5 s ``vecu replay`` on the 2-core box, measured, more
than its ECU loop. ``freeze_at_exit()`` registers, once, an exit handler that freezes the
heap (``gc.freeze``: the collector ignores every object alive then), so that those walks
find nothing to do. It runs after the command's work, when its files are written, closed
and renamed (the replay closes what it writes; nothing of it waits for a collection), and
before ``logging``'s own exit handler (registered earlier, run later), which still flushes.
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

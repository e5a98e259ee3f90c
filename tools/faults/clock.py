"""A clock with injected jumps, for the ECU's ``now_ns``.

The bus cannot move the ECU's time: the ECU stamps every frame with the time of its own
cycle (``ObserverEcu.step(now_ns)``) and ignores bus timestamps, and its ages count
cycles. A jumping clock is therefore a ``now_ns`` sequence with jumps:

    clock = JumpingClock(base=LockstepClock(), jumps={50: 10**12, 60: -10**10, 70: 0})
    ecu.step(clock())        # call k returns base() + the sum of the jumps up to call k

``jumps`` maps a call number (0-based) to a step [ns] added from that call on; a jump
of ``-period`` repeats the previous time (dt = 0). Use it with ``run_realtime(clock=...)``
or a lockstep loop.
"""

from __future__ import annotations

from collections.abc import Callable


class JumpingClock:
    """``base()`` plus the jumps scheduled up to this call [ns]."""

    def __init__(self, base: Callable[[], int], jumps: dict[int, int]) -> None:
        self.base = base
        self.jumps = dict(jumps)
        self.calls = 0
        self.offset_ns = 0

    def __call__(self) -> int:
        self.offset_ns += self.jumps.get(self.calls, 0)
        self.calls += 1
        return int(self.base()) + self.offset_ns

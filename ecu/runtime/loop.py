"""The ECU's real-time loop: one ``ObserverEcu.step`` per 10 ms tick on the monotonic clock.

``run_realtime`` keeps absolute deadlines (``RateKeeper``); a missed deadline is
counted in the ECU's counters (status frame DEADLINE_MISSES) and the loop goes on at
its period. It stops when ``should_stop()`` turns true (a signal handler sets it) or
after ``max_cycles``; it never raises for a bus error (the ECU counts and survives them).
"""

from __future__ import annotations

import time
from collections.abc import Callable

from ecu.runtime import slots as s
from ecu.runtime.clock import ECU_CYCLE_NS, RateKeeper
from ecu.runtime.ecu import ObserverEcu


def run_realtime(
    ecu: ObserverEcu,
    should_stop: Callable[[], bool],
    max_cycles: int | None = None,
    period_ns: int = ECU_CYCLE_NS,
    clock: Callable[[], int] = time.monotonic_ns,
    on_cycle: Callable[[ObserverEcu], None] | None = None,
) -> RateKeeper:
    """Run until ``should_stop()`` or ``max_cycles``; returns the rate keeper (statistics)."""
    keeper = RateKeeper(period_ns, clock=clock)
    n = 0
    while not should_stop() and (max_cycles is None or n < max_cycles):
        if keeper.wait():
            ecu.c[s.C_DEADLINE_MISSES] += 1
        ecu.step(clock())
        if on_cycle is not None:
            on_cycle(ecu)
        n += 1
    return keeper

"""The ECU's real-time loop: one ``ObserverEcu.step`` per 10 ms tick on the monotonic clock.

``run_realtime`` keeps absolute deadlines (``RateKeeper``); a missed deadline is
counted in the ECU's counters (status frame DEADLINE_MISSES) and the loop goes on at
its period. It stops when ``should_stop()`` turns true (a signal handler sets it) or
after ``max_cycles``; it never raises for a bus error (the ECU counts and survives them).

The deadline after the senders' bursts: while the ECU learns the input streams' phases
(``ObserverEcu.rx_phase``, the first 16 frames of each) the loop receives every ``POLL_NS``
between its deadlines, so that each frame is stamped within ``POLL_NS`` of its arrival on
the ECU's own clock (what an RX interrupt's time stamp gives a real ECU). Once
(provisionally) learnt, the keeper's grid is moved so that the deadlines fall at
``ecu.cycle_phase_ns`` (modulo 10 ms): after the wheel speeds and the frames that follow
them within the cycle, by ``guard_ns`` (``REALTIME_GUARD_NS``, the OS's wake-up jitter)
beyond their jitter bound; from then on one drain per cycle as before. The phases are
learnt once: a sender whose clock drifts against the ECU's (two boards; not two processes
on one clock) moves through the deadline over time.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from vecu.ecu.runtime import slots as s
from vecu.ecu.runtime.clock import ECU_CYCLE_NS, REALTIME_GUARD_NS, RateKeeper
from vecu.ecu.runtime.ecu import ObserverEcu

POLL_NS = 250_000  # [ns] receive period while learning the senders' phases


def run_realtime(
    ecu: ObserverEcu,
    should_stop: Callable[[], bool],
    max_cycles: int | None = None,
    period_ns: int = ECU_CYCLE_NS,
    clock: Callable[[], int] = time.monotonic_ns,
    on_cycle: Callable[[ObserverEcu], None] | None = None,
    guard_ns: int = REALTIME_GUARD_NS,
    sleep: Callable[[float], None] = time.sleep,
) -> RateKeeper:
    """Run until ``should_stop()`` or ``max_cycles``; returns the rate keeper (statistics)."""
    keeper = RateKeeper(period_ns, clock=clock, sleep=sleep)
    ecu.rx_phase.guard_ns = int(guard_ns)
    placed = ecu.cycle_phase_ns  # the deadline phase the keeper's grid is on
    n = 0
    while not should_stop() and (max_cycles is None or n < max_cycles):
        if ecu.rx_phase.learning:
            _poll_until(ecu, keeper, clock, sleep)
            placed = ecu.cycle_phase_ns
        if keeper.wait():
            ecu.c[s.C_DEADLINE_MISSES] += 1
        ecu.step(clock())
        if placed != ecu.cycle_phase_ns:  # (provisionally) learnt: the grid moves there
            placed = ecu.cycle_phase_ns
            if placed is not None:
                keeper.shift_to_phase(placed)
        if on_cycle is not None:
            on_cycle(ecu)
        n += 1
    return keeper


def _poll_until(ecu: ObserverEcu, keeper: RateKeeper, clock, sleep) -> None:
    """Receive every POLL_NS until the keeper's spin margin before its next deadline."""
    end = keeper.deadline_ns - keeper.spin_ns - POLL_NS
    while (now := clock()) < end:
        ecu.receive(now)
        sleep(POLL_NS / 1e9)

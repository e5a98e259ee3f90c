"""The one timing module: rate constants, a real-time rate keeper, a lockstep clock.

All times are integer nanoseconds on ``time.monotonic_ns`` (never wall clock).

``RateKeeper`` keeps absolute deadlines: the k-th tick is due at start + k * period,
so lateness in one cycle does not shift the next ones. ``wait`` sleeps until shortly
before the deadline and spins the rest (sleep granularity on Linux is ~50-100 us, the
spin makes the wake-up precise). The spin margin adapts: a sleep that overshoots into
the margin widens it to 1.5 x that overshoot (at most half a period), and it shrinks
back by 0.2 % of the excess per tick. On a virtual machine whose timer wake-ups are
late by several hundred microseconds now and then, this keeps the p99 wake-up jitter
at ~10 us where a fixed 200 us margin gives ~900 us (measured on the 2-core CI VM).
A tick whose deadline has already passed when ``wait`` is called is a deadline miss;
if the loop is more than a whole period behind, the missed ticks are skipped (counted,
not run back to back).
Wake-up jitter (actual wake - deadline) goes into a preallocated ring for statistics.

``LockstepClock`` is simulated time for deterministic runs: the caller advances it.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

NS_PER_S = 1_000_000_000
NS_PER_MS = 1_000_000
OBSERVER_STEP_NS = 1 * NS_PER_MS  # [ns] observer base step (SPEC section 2)
ECU_CYCLE_NS = 10 * NS_PER_MS  # [ns] input and output period (100 Hz)
SUBSTEPS_PER_CYCLE = ECU_CYCLE_NS // OBSERVER_STEP_NS  # 10 observer steps per input frame
DEFAULT_SPIN_NS = 200_000  # [ns] busy-wait before a deadline


class RateKeeper:
    """Absolute-deadline rate keeper on a monotonic clock."""

    def __init__(
        self,
        period_ns: int,
        spin_ns: int = DEFAULT_SPIN_NS,
        clock: Callable[[], int] = time.monotonic_ns,
        jitter_capacity: int = 1 << 16,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if period_ns <= 0:
            raise ValueError("period_ns must be positive")
        self.period_ns = int(period_ns)
        self.spin_min_ns = int(spin_ns)
        self.spin_max_ns = max(self.spin_min_ns, self.period_ns // 2)
        self.spin_ns = int(spin_ns)
        self._clock = clock
        self._sleep = sleep
        self.start_ns = clock()
        self.deadline_ns = self.start_ns + self.period_ns
        self.cycles = 0
        self.misses = 0
        self.skipped = 0
        self.worst_late_ns = 0
        self.jitter_ns = np.zeros(jitter_capacity, dtype=np.int64)
        self._n_jitter = 0

    def wait(self) -> bool:
        """Wait for the next deadline; returns True if it had already been missed."""
        now = self._clock()
        deadline = self.deadline_ns
        missed = now > deadline
        if missed:
            self.misses += 1
            late = now - deadline
            if late > self.worst_late_ns:
                self.worst_late_ns = late
            if late >= self.period_ns:  # more than a period behind: skip, do not burst
                skip = late // self.period_ns
                self.skipped += skip
                deadline += skip * self.period_ns
        else:
            wake = deadline - self.spin_ns
            if wake > now:
                self._sleep((wake - now) / NS_PER_S)
                now = self._clock()
                self._adapt_spin(now - wake)
            while now < deadline:
                now = self._clock()
        k = self._n_jitter
        if k < self.jitter_ns.size:
            self.jitter_ns[k] = now - deadline
            self._n_jitter = k + 1
        self.deadline_ns = deadline + self.period_ns
        self.cycles += 1
        return missed

    def _adapt_spin(self, overshoot_ns: int) -> None:
        """Widen the spin margin after a late sleep, let it shrink back slowly."""
        if overshoot_ns * 4 > self.spin_ns * 3:  # the sleep ate most of the margin
            self.spin_ns = min(self.spin_max_ns, max(self.spin_ns, overshoot_ns * 3 // 2))
        elif self.spin_ns > self.spin_min_ns:
            self.spin_ns -= (self.spin_ns - self.spin_min_ns) // 500 + 1

    @property
    def jitter(self) -> np.ndarray:
        """Wake-up lateness of every recorded tick [ns] (view)."""
        return self.jitter_ns[: self._n_jitter]

    def summary(self) -> dict[str, float]:
        j = self.jitter
        return {
            "cycles": self.cycles,
            "deadline_misses": self.misses,
            "miss_rate": self.misses / self.cycles if self.cycles else 0.0,
            "skipped_ticks": self.skipped,
            "jitter_p50_us": float(np.percentile(j, 50)) / 1e3 if j.size else 0.0,
            "jitter_p99_us": float(np.percentile(j, 99)) / 1e3 if j.size else 0.0,
            "jitter_max_us": float(j.max()) / 1e3 if j.size else 0.0,
        }


class LockstepClock:
    """Simulated time: advances only when told to (deterministic runs)."""

    def __init__(self, start_ns: int = 0) -> None:
        self.now_ns = int(start_ns)

    def __call__(self) -> int:
        return self.now_ns

    def advance(self, dt_ns: int) -> int:
        self.now_ns += int(dt_ns)
        return self.now_ns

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

``BurstPhase`` places the ECU's cycle deadline after the senders' bursts (below).
"""

from __future__ import annotations

import cmath
import math
import time
from collections.abc import Callable, Sequence

import numpy as np

from vecu.common.jit import kernel

NS_PER_S = 1_000_000_000
NS_PER_MS = 1_000_000
OBSERVER_STEP_NS = 1 * NS_PER_MS  # [ns] observer base step (SPEC section 2)
ECU_CYCLE_NS = 10 * NS_PER_MS  # [ns] input and output period (100 Hz)
SUBSTEPS_PER_CYCLE = ECU_CYCLE_NS // OBSERVER_STEP_NS  # 10 observer steps per input frame
DEFAULT_SPIN_NS = 200_000  # [ns] busy-wait before a deadline
REALTIME_GUARD_NS = 300_000  # [ns] deadline after the burst's last frame, real time (OS jitter)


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

    def shift_to_phase(self, phase_ns: int) -> None:
        """Move the deadline grid so that deadlines fall at ``phase_ns`` modulo the period
        (on the keeper's clock); the next deadline is the first such instant after now."""
        now, p = self._clock(), self.period_ns
        self.deadline_ns = now + (int(phase_ns) - now) % p
        if self.deadline_ns <= now:
            self.deadline_ns += p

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


# --- the cycle's deadline after the senders' bursts -----------------------------------------
LEARN_FRAMES = 16  # arrival times kept per input stream (0.16 s at 100 Hz)
MIN_FRAMES = 10  # of a stream, for its phase
PROVISIONAL_FRAMES = 3  # of every stream seen: a provisional deadline while learning goes on
LEARN_CYCLES = 50  # cycles with input frames after which the phases are solved with what was seen
# a stream's jitter bound from few frames: the larger of its largest deviation seen times
# SPREAD_MARGIN (n uniform draws reach (n-1)/(n+1) of their bound: 0.88 at 16) and
# BOUND_SIGMAS standard deviations (a Gaussian's 3 sigma; a uniform's bound is 1.73 sigma)
SPREAD_MARGIN = 1.25
BOUND_SIGMAS = 3.0
STEADY = 0.8  # [-] resultant length of a stream's phases below which it has no steady phase


@kernel
def note_arrivals(st_ids, st_t, n, id2stream, period_ns, t_buf, counts) -> int:
    """Each staged input frame's arrival time modulo the period into its stream's row of
    ``t_buf`` (while the row has room; ``counts`` per stream); returns the input frames."""
    seen = 0
    for j in range(n):
        fid = st_ids[j]
        if fid < 0 or fid >= id2stream.size:
            continue
        m = id2stream[fid]
        if m < 0:
            continue
        seen += 1
        k = counts[m]
        if k < t_buf.shape[1]:
            t_buf[m, k] = st_t[j] % period_ns
            counts[m] = k + 1
    return seen


def circular_phase(t_mod: np.ndarray, period_ns: int) -> tuple[int, float, int]:
    """(mean phase [ns] in [0, P), resultant length R [-], jitter bound [ns]) of arrival
    times modulo the period P; the bound is max(SPREAD_MARGIN x the largest deviation from
    the mean, BOUND_SIGMAS x the circular standard deviation sqrt(-2 ln R) P / 2 pi), 0 for
    frames that all came at one instant."""
    z = complex(np.mean(np.exp(2j * np.pi * t_mod / period_ns)))
    r = min(abs(z), 1.0)
    phase = round(cmath.phase(z) / (2.0 * math.pi) * period_ns) % period_ns
    dev = (t_mod - phase + period_ns // 2) % period_ns - period_ns // 2
    widest = int(np.abs(dev).max())
    if widest == 0:
        return int(phase), r, 0
    sigma = math.sqrt(-2.0 * math.log(r)) * period_ns / (2.0 * math.pi) if r > 0 else period_ns
    return int(phase), r, round(max(SPREAD_MARGIN * widest, BOUND_SIGMAS * sigma))


def burst_deadline(
    phases: dict[int, tuple[int, int]],
    anchors: Sequence[int],
    period_ns: int,
    guard_ns: int = 0,
) -> int | None:
    """Where the cycle's deadline goes [ns, modulo P], from each stream's (phase, jitter
    bound) [ns] (the bound: ``spread`` below).

    The anchor streams (the wheel speeds: the observer's measured state, the cadence of the
    paper's 100 Hz inputs) open an instant: the first of them (the other one within half a
    period after it) is the burst's start a. Every other stream's frame of that instant comes
    0 .. P after it (its offset d = phase - a modulo P; a stream within its and the anchor's
    spread before a counts as at a, negative). The burst ends at L = max(d + spread), the
    next one starts at E = min(P + d - spread) (its earliest frame); the deadline goes at
    a + min(L + guard, (L + E) / 2): after the last frame by the guard, never past the middle
    of the free gap. None: no anchor stream with a phase, or no free
    gap (the bursts of two instants overlap; the caller keeps its deadline). With every
    frame at one instant and no jitter the deadline is that instant plus the guard.
    """
    P = period_ns
    anchored = [m for m in anchors if m in phases]
    if not anchored:
        return None
    a = phases[anchored[0]][0]
    for m in anchored[1:]:  # the earliest of the anchor streams
        if (a - phases[m][0]) % P < P // 2:
            a = phases[m][0]
    e_a = max(phases[m][1] for m in anchored)
    late, early = 0, P
    for ph, spread in phases.values():
        d = (ph - a) % P
        if d > P - (spread + e_a) - 1:  # a frame of the instant just before the anchor's
            d -= P
        late = max(late, d + spread)
        early = min(early, P + d - spread)
    if late >= early:
        return None
    d_line = min(late + guard_ns, (late + early) // 2)
    return (a + d_line) % P


class BurstPhase:
    """Learns each input stream's arrival phase from the first frames, then where the ECU's
    cycle deadline goes (``burst_deadline``) so that one cycle takes the frames of one instant.

    On a real bus every sender has its own phase: the IMU's and the steering sensor's frames
    of an instant come 1-9 ms after the ABS frame of that instant. A cycle whose deadline is
    at the wheel frames takes the others one cycle (10 ms) late. A real ECU can measure when
    each frame arrives (its receive stamp on its own clock: ``ObserverEcu.receive`` stamps
    every frame staged with the time it is called) and move its task's deadline; it cannot
    know which senders' frames belong together beyond that. The rule stated here: the wheel
    speeds open an instant, whatever arrives 0 .. P after them is of that instant (a sender
    whose frames of an instant come *before* the wheel frames of that instant, by more than
    the jitter, is taken with the previous instant).

    ``note(stage)`` (while ``learning``) records the staged input frames' arrival times
    modulo P [ns] (``LEARN_FRAMES`` per stream, compiled, no allocation); when every stream
    has them, or after ``LEARN_CYCLES`` cycles with input frames (streams with fewer than
    ``MIN_FRAMES`` or without a steady phase, resultant length below ``STEADY``, are left
    out), ``deadline_ns`` becomes the deadline's phase modulo P on the stamps' clock; a
    round that places nothing (no steady wheel-speed stream yet, or no free gap: a sender
    starting up) starts over, the caller keeping its grid meanwhile (and always with
    ``enabled`` False). From ``PROVISIONAL_FRAMES`` of every stream on it is placed
    provisionally after each cycle (the observer's first valid output comes about 10 cycles
    after the first frames: the late frames of the first cycles then do not shift its
    open-loop yaw angle). ``guard_ns``: the deadline's distance after the burst's last
    frame beyond its jitter bound (0 in lockstep, where the senders of an instant come
    before the ECU's step at that instant; ``REALTIME_GUARD_NS`` on a real bus).
    """

    def __init__(
        self,
        id2stream: np.ndarray,
        n_streams: int,
        anchors: Sequence[int],
        period_ns: int = ECU_CYCLE_NS,
        guard_ns: int = 0,
        enabled: bool = True,
    ) -> None:
        self.id2stream = id2stream
        self.enabled = enabled  # False: never learns, the caller's grid is kept
        self.anchors = tuple(anchors)
        self.period_ns = int(period_ns)
        self.guard_ns = int(guard_ns)
        self.t_mod = np.zeros((n_streams, LEARN_FRAMES), dtype=np.int64)
        self.counts = np.zeros(n_streams, dtype=np.int64)
        self.reset()

    def reset(self) -> None:
        self.counts[:] = 0
        self.cycles = 0  # cycles with input frames seen while learning
        self.attempts = 0  # learning rounds that placed nothing (started over)
        self.learning = self.enabled
        self.deadline_ns: int | None = None  # [ns] mod P, once learnt
        self.phases: dict[int, tuple[int, int]] = {}  # stream -> (phase, jitter bound) [ns]

    def warm_up(self, ids: np.ndarray, t_ns: np.ndarray) -> None:
        """Compile (or load) ``note_arrivals`` before the first real-time deadline."""
        note_arrivals(ids, t_ns, 0, self.id2stream, self.period_ns, self.t_mod, self.counts)

    def note(self, ids: np.ndarray, t_ns: np.ndarray, n: int) -> bool:
        """Record ``n`` staged frames (IDs, arrival stamps [ns]); True when learning ended."""
        if not self.learning or n == 0:
            return False
        if not note_arrivals(ids, t_ns, n, self.id2stream, self.period_ns, self.t_mod,
                             self.counts):  # fmt: skip
            return False  # no input frame (an echo of our own, another node's): not counted
        self.cycles += 1
        lowest = int(self.counts.min())
        if lowest >= LEARN_FRAMES or self.cycles >= LEARN_CYCLES:
            self._solve(MIN_FRAMES)
            if self.deadline_ns is None:  # nothing steady yet (a sender starting up): again
                self.attempts += 1
                self.counts[:] = 0
                self.cycles = 0
                return False
            self.learning = False
            return True
        if lowest >= PROVISIONAL_FRAMES:  # placed early: before the observer's first output
            self._solve(PROVISIONAL_FRAMES)
        return False

    def _solve(self, min_frames: int) -> None:
        self.phases = {}
        for m in range(self.counts.size):
            k = int(self.counts[m])
            if k < min_frames:
                continue
            phase, steady, bound = circular_phase(self.t_mod[m, :k], self.period_ns)
            if steady >= STEADY:
                self.phases[m] = (phase, bound)
        self.deadline_ns = burst_deadline(self.phases, self.anchors, self.period_ns,
                                          self.guard_ns)  # fmt: skip

    def doc(self) -> dict:
        """What was learnt, in ms (for summaries)."""
        return {
            "learning": self.learning,
            "attempts": self.attempts,
            "deadline_ms": None if self.deadline_ns is None else self.deadline_ns / 1e6,
            "stream_phases_ms": {m: ph / 1e6 for m, (ph, _) in self.phases.items()},
            "stream_jitter_bounds_ms": {m: sp / 1e6 for m, (_, sp) in self.phases.items()},
        }

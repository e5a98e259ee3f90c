"""The rate keeper on a simulated clock: absolute deadlines, misses, skips, adaptive spin."""

from __future__ import annotations

from vecu.ecu.runtime.clock import NS_PER_MS, LockstepClock, RateKeeper


class FakeTime:
    """A monotonic clock whose sleeps overshoot by a programmable amount."""

    def __init__(self) -> None:
        self.now = 1_000_000_000
        self.overshoot_ns = 0
        self.reads = 0

    def clock(self) -> int:
        self.reads += 1
        self.now += 1_000  # every read costs 1 us: the spin loop terminates
        return self.now

    def sleep(self, s: float) -> None:
        self.now += int(s * 1e9) + self.overshoot_ns


def test_deadlines_are_absolute_and_lateness_does_not_accumulate():
    ft = FakeTime()
    k = RateKeeper(NS_PER_MS, clock=ft.clock, sleep=ft.sleep)
    start = k.start_ns
    wakes = []
    for i in range(20):
        k.wait()
        wakes.append(ft.now)
        ft.now += 300_000 if i % 2 else 50_000  # uneven work in each tick
    for i, w in enumerate(wakes):
        assert 0 <= w - (start + (i + 1) * NS_PER_MS) <= 2_000
    assert k.misses == 0 and k.cycles == 20


def test_a_late_tick_is_a_miss_and_a_long_stall_skips_ticks():
    ft = FakeTime()
    k = RateKeeper(NS_PER_MS, clock=ft.clock, sleep=ft.sleep)
    k.wait()
    ft.now += 1_500_000  # work overran the next deadline by 0.5 ms
    assert k.wait() is True
    assert k.misses == 1 and k.skipped == 0
    ft.now += 5_200_000  # a 5 ms stall: five deadlines pass; one tick is served late, the
    assert k.wait() is True  # other four are skipped, not run in a burst
    assert k.skipped == 4
    assert k.wait() is False  # back on the grid
    assert (k.deadline_ns - k.start_ns) % NS_PER_MS == 0


def test_spin_margin_widens_after_late_sleeps_and_shrinks_back():
    ft = FakeTime()
    k = RateKeeper(NS_PER_MS, spin_ns=200_000, clock=ft.clock, sleep=ft.sleep)
    ft.overshoot_ns = 300_000  # the OS wakes us 300 us late
    k.wait()
    assert k.spin_ns >= 450_000  # 1.5 x the overshoot
    assert k.spin_ns <= NS_PER_MS // 2
    for _ in range(10):
        k.wait()
    assert k.misses <= 1  # the widened margin absorbs the late wake-ups
    ft.overshoot_ns = 0
    for _ in range(3000):
        k.wait()
    assert k.spin_ns < 260_000


def test_lockstep_clock():
    c = LockstepClock(5)
    assert c() == 5
    assert c.advance(10) == 15 and c() == 15

"""Steady-state ECU cycles allocate nothing in our code (SPEC section 5, hot loop)."""

from __future__ import annotations

from ecu.runtime import slots as s
from ecu.runtime.ecu import ObserverEcu
from tools.bench.allocs import net_growth
from tools.bench.ringbus import RingBus

N_CYCLES = 100_000


def test_steady_state_cycles_do_not_allocate(inputs):
    frames = [inputs.cycle() for _ in range(15)]
    bus = RingBus(frames)
    ecu = ObserverEcu(bus, publish_timing=False)
    t = [0]

    def cycle():
        ecu.step(t[0])
        t[0] += 10_000_000

    try:
        res = net_growth(cycle, N_CYCLES, warmup=2000)
    finally:
        bus.shutdown()
    assert ecu.c[s.C_OUTPUTS_VALID] == 1  # the loop really ran the observer
    assert ecu.c[s.C_FRAMES_TAKEN] >= 4 * N_CYCLES
    # a few hundred bytes / blocks of interpreter noise are tolerated; one leaked object
    # per cycle would be >= 1e5 blocks
    assert res["traced_bytes"] < 4096, res
    assert abs(res["allocated_blocks"]) < 200, res

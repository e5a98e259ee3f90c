"""ECU benchmarks: cycle time on the virtual bus, real-time jitter, allocations per cycle.

- ``ecu_cycle``: one 10 ms ECU cycle on python-can's virtual bus (drain 4 input frames,
  validate, 10 observer substeps, encode and send the 7 output frames), median / p99 /
  max over many cycles; also the compiled part alone (``ecu_compute``) to show what the
  python-can calls cost. Target: <= 100 us median (SPEC section 5).
- ``realtime_1ms``: the rate keeper at a 1 ms tick, each tick doing one observer step,
  deadline-miss rate and wake-up jitter (targets: misses < 1e-3, p99 < 200 us), with and
  without SCHED_FIFO where the OS allows it (run in a child process so the scheduler
  change does not outlive it).
- ``allocations``: net growth over many cycles and allocator calls per cycle, ours alone
  (a bus double that allocates nothing) and with the virtual bus (python-can's share).

    python3 -m vecu.tools.bench.ecu_bench OUT.json [--quick]
"""

from __future__ import annotations

import json
import multiprocessing as mp
import sys
import time
from pathlib import Path

import can
import numpy as np

from vecu.ecu.observer import new_input, new_output, new_state, observer_init, observer_step
from vecu.ecu.runtime.clock import NS_PER_MS, RateKeeper
from vecu.ecu.runtime.ecu import ObserverEcu
from vecu.ecu.runtime.slots import INPUT_MESSAGES
from vecu.tools.bench.allocs import allocator_calls_per_call, net_growth
from vecu.tools.bench.timing import stats
from vecu.tools.bench.virtual_rig import virtual_rig
from vecu.tools.buses.ring import RingBus
from vecu.tools.rig.inputframes import InputFrames


def ecu_cycle(cycles: int = 3000) -> dict:
    with virtual_rig("bench") as rig:
        ecu = rig.ecu
        full = np.empty(cycles, dtype=np.int64)
        compute = np.empty(cycles, dtype=np.int64)
        clock = time.perf_counter_ns
        for k in range(cycles):
            rig.frames.send(rig.plant)
            ecu.step(k * 10 * NS_PER_MS)
            full[k] = ecu.last_step_ns
            rig.drain()  # what the ECU sent, off the clock
        for k in range(cycles):
            t0 = clock()
            ecu.compute((cycles + k) * 10 * NS_PER_MS)
            compute[k] = clock() - t0
        return {
            "ecu_cycle": stats(full[100:]),
            "ecu_compute": stats(compute[100:]),
            "target_median_us": 100.0,
        }


def _rt_child(ticks: int, priority: int | None, q) -> None:
    from vecu.tools.rig.rtsetup import prepare_realtime

    setup = prepare_realtime(priority=priority)
    x, u, y = new_state(), new_input(), new_output()
    from vecu.ecu.observer import load_params

    p = load_params("cr_vehicle2").to_array()
    observer_init(x, p, 20.0)
    for k in range(4):
        u[k] = 20.0 / p[29 + k]
    observer_step(x, u, p, 1e-3, 0, y)
    keeper = RateKeeper(NS_PER_MS)
    for _ in range(ticks):
        keeper.wait()
        observer_step(x, u, p, 1e-3, 0, y)
    q.put({"setup": setup, **keeper.summary()})


def realtime_1ms(ticks: int = 20_000, priority: int | None = None) -> dict:
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    proc = ctx.Process(target=_rt_child, args=(ticks, priority, q))
    proc.start()
    res = q.get(timeout=ticks / 1000 * 3 + 120)
    proc.join(30)
    res["targets"] = {"miss_rate": 1e-3, "jitter_p99_us": 200.0}
    return res


def _input_cycles(n: int = 15) -> list[list[can.Message]]:
    """15 cycles of input frames: one per E2E counter value, replayed forever by RingBus."""
    frames = InputFrames()
    return [frames.cycle() for _ in range(n)]


def allocation_figures(cycles: int = 20_000) -> dict:
    """Net growth and allocator calls per cycle: ours alone, then with the virtual bus."""
    ring = RingBus(_input_cycles())
    ecu = ObserverEcu(ring, publish_timing=False)
    ecu.warm_up()
    t = [0]

    def step():
        ecu.step(t[0])
        t[0] += 10 * NS_PER_MS

    res = {
        "ours_net": net_growth(step, cycles, warmup=500),
        "ours_allocator_calls_per_cycle": allocator_calls_per_call(step, cycles // 4),
    }
    ring.shutdown()
    with virtual_rig("bench-alloc", publish_timing=False) as rig:

        def vstep():
            rig.frames.send(rig.plant)
            rig.ecu.step(t[0])
            t[0] += 10 * NS_PER_MS
            rig.drain()

        calls = allocator_calls_per_call(vstep, cycles // 4)
        res["virtual_bus_allocator_calls_per_cycle"] = calls
        res["python_can_allocator_calls_per_frame"] = (
            calls - res["ours_allocator_calls_per_cycle"]
        ) / (2 * (len(INPUT_MESSAGES) + 7))
        res["note"] = (
            "python-can's share counts the plant's sends and drains too: per frame "
            "= (virtual - ours) / (2 x 11 frames a cycle, each sent and received)"
        )
    return res


def run(out_path: str | Path | None = None, quick: bool = False) -> dict:
    res = {"ecu": ecu_cycle(1000 if quick else 3000)}
    res["realtime_1ms"] = realtime_1ms(3000 if quick else 20_000)
    res["realtime_1ms_fifo"] = realtime_1ms(3000 if quick else 20_000, priority=50)
    res["allocations"] = allocation_figures(5000 if quick else 20_000)
    if out_path:
        Path(out_path).write_text(json.dumps(res, indent=2))
    return res


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    print(json.dumps(run(args[0] if args else None, quick="--quick" in sys.argv), indent=2))

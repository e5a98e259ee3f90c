"""The ECU cycle allocates nothing in compiled code and nothing net in Python (SPEC 5, hot loop).

Three views:
- numba's allocator statistics (NRT, ``tools.bench.allocs.nrt_allocations``):
  ``ObserverEcu.compute`` (the compiled ``ecu_cycle`` through its one-bundle entry point
  ``run_cycle``) makes NRT_COMPUTE allocations, for 1 and for 200 staged frames, and one
  compiled call that runs 100 cycles makes as many as one that runs 1;
- the Python heap (tracemalloc, what was allocated under the cycles' calls: not another
  thread's, ``tools.bench.allocs.net_growth``) is flat over N_NET cycles;
- the transient CPython allocator calls of one whole ``ObserverEcu.step`` (drain, compute,
  transmit) are counted with ``tools.bench.allocs``'s C counter (in a subprocess, so the
  counting allocator does not outlive the test) and bounded by STEP_CALLS_MAX.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import cantools
import pytest
from numba import njit

from vecu import dbc
from vecu.ecu.runtime import slots as s
from vecu.ecu.runtime.cycle import run_cycle
from vecu.ecu.runtime.ecu import ObserverEcu
from vecu.tools.bench.allocs import net_growth, nrt_allocations
from vecu.tools.buses.ring import RingBus

# output frames per ECU cycle: one per message of the output DBC
N_OUT = len(cantools.database.load_file(str(dbc.path(dbc.OUTPUTS))).messages)

ROOT = Path(__file__).resolve().parents[2]
NRT_COMPUTE = 0  # the cycle's arrays are one bundle: nothing is wrapped at the call
N_NET = 20_000
TRACED_TOL = 16_384  # [bytes] one leaked block per cycle would be >= 16 * N_NET bytes
BLOCKS_TOL = 400  # [blocks] one leaked block per cycle would be N_NET blocks
# [CPython allocator calls per step]; measured 8 / 41 / 404 (CPython 3.11, python-can 4.6)
STEP_CALLS_MAX = {"no_bus": 12, "ours": 52, "virtual_bus": 560}  # 9 output frames a step


def _nrt_of(fn) -> tuple[int, int]:
    """(NRT allocator calls, allocations left alive) of one call of ``fn``."""
    calls0, alive0 = nrt_allocations()
    fn()
    calls1, alive1 = nrt_allocations()
    return calls1 - calls0, alive1 - alive0


def _stage(ecu: ObserverEcu, frames: list) -> None:
    ecu.stage.clear()
    for msg in frames:
        ecu.stage.put(msg, 0)


@njit
def _cycles(k, t0_ns, n, arrays):
    """``k`` ECU cycles 10 ms apart in one compiled call (the test's batch)."""
    for i in range(k):
        run_cycle(t0_ns + i * 10_000_000, n, arrays)


def test_compute_allocates_nothing_for_1_or_200_frames(inputs):
    # every staged frame decoded (no babbling cut-off), so 200 frames are 200 decodes
    ecu = ObserverEcu(None, publish_timing=False, G_MAX_RX_PER_CYCLE=1000.0)
    ecu.warm_up()
    one = inputs.cycle()[:1]
    many = [m for _ in range(50) for m in inputs.cycle()]
    _stage(ecu, one)
    ecu.compute(0)
    nrt_allocations()
    n1 = _nrt_of(lambda: ecu.compute(10_000_000))
    _stage(ecu, many)
    n200 = _nrt_of(lambda: ecu.compute(20_000_000))
    assert n1 == n200 == (NRT_COMPUTE, 0), (n1, n200)
    assert ecu.c[s.C_FRAMES_TAKEN] >= 150  # the frames really went through the decoder
    assert ecu.c[s.C_OBSERVER_RUN] >= 1  # ... and the observer ran on them


def test_a_batch_of_cycles_allocates_like_one_cycle(inputs):
    ecu = ObserverEcu(None, publish_timing=False, G_MAX_RX_PER_CYCLE=1000.0)
    ecu.warm_up()
    _stage(ecu, [m for _ in range(3) for m in inputs.cycle()])
    ecu.compute(0)  # inputs valid: the batch's first cycles observe, then coast, then freeze
    ecu.stage.clear()
    _cycles(1, 10_000_000, 0, ecu.arrays)
    nrt_allocations()
    once = _nrt_of(lambda: _cycles(1, 20_000_000, 0, ecu.arrays))
    batch = _nrt_of(lambda: _cycles(100, 30_000_000, 0, ecu.arrays))
    assert once == batch == (NRT_COMPUTE, 0), (once, batch)
    assert ecu.c[s.C_CYCLES] == 103
    assert ecu.c[s.C_OBSERVER_RUN] >= 2 and ecu.c[s.C_COASTED] >= 1 and ecu.c[s.C_FROZEN] >= 1


def test_steady_state_cycles_leave_the_python_heap_flat(inputs):
    frames = [inputs.cycle() for _ in range(15)]
    bus = RingBus(frames)
    ecu = ObserverEcu(bus, publish_timing=False)
    t = [0]

    def cycle():
        ecu.step(t[0])
        t[0] += 10_000_000

    try:
        res = net_growth(cycle, N_NET, warmup=2000)
    finally:
        bus.shutdown()
    assert ecu.c[s.C_OUTPUTS_VALID] == 1  # the loop really ran the observer
    assert ecu.c[s.C_FRAMES_TAKEN] >= 4 * N_NET
    assert res["traced_bytes"] < TRACED_TOL, res
    assert abs(res["traced_blocks"]) < BLOCKS_TOL, res


STEP_CALLS = textwrap.dedent(
    """
    import json
    from vecu.ecu.runtime import slots as s
    from vecu.ecu.runtime.ecu import ObserverEcu
    from vecu.tools.bench.allocs import allocator_calls_per_call
    from vecu.tools.buses.ring import RingBus
    from vecu.tools.bench.virtual_rig import virtual_rig
    from vecu.tools.rig.inputframes import InputFrames

    t = [0]
    def stepper(ecu):
        def step():
            ecu.step(t[0])
            t[0] += 10_000_000
        return step

    frames = InputFrames()
    out = {}
    ecu = ObserverEcu(None, publish_timing=False)
    ecu.warm_up()
    out["no_bus"] = allocator_calls_per_call(stepper(ecu), 2000)
    ring = RingBus([frames.cycle() for _ in range(15)])
    ecu = ObserverEcu(ring, publish_timing=False)
    ecu.warm_up()
    out["ours"] = allocator_calls_per_call(stepper(ecu), 2000)
    out["ours_taken"] = int(ecu.c[s.C_FRAMES_TAKEN])
    ring.shutdown()
    with virtual_rig("alloc-test", publish_timing=False) as rig:
        def feed():  # the plant's frames in, the ECU's frames out: not counted
            rig.drain()
            rig.frames.send(rig.plant)
        out["virtual_bus"] = allocator_calls_per_call(stepper(rig.ecu), 1000, between=feed)
        out["virtual_sent"] = int(rig.ecu.c[s.C_TX_FRAMES])
    print(json.dumps(out))
    """
)


@pytest.mark.skipif(
    not (shutil.which("gcc") or shutil.which("cc")), reason="no C compiler for the counter"
)
def test_transient_allocator_calls_per_step_are_bounded():
    res = subprocess.run(
        [sys.executable, "-c", STEP_CALLS],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr
    calls = json.loads(res.stdout.strip().splitlines()[-1])
    print("allocator calls per step:", calls)
    assert calls["ours_taken"] >= 4 * 2000 and calls["virtual_sent"] >= N_OUT * 1000
    for k, limit in STEP_CALLS_MAX.items():
        assert 0 <= calls[k] <= limit, (k, calls[k], limit)

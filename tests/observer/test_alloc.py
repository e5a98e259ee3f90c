"""The compiled step is allocation-free in steady state.

Three views: numba's own allocator statistics (NRT: the count of allocations of one call is the
same for 1 and 1e5 steps, i.e. only the call boundary's wrapping of the 4 array arguments, and
nothing stays allocated), and the Python heap, what tracemalloc traced under the steps' calls
(``tools.bench.allocs.net_growth``: not what another thread allocated meanwhile), flat within a
small fixed tolerance for interpreter noise (``TRACED_TOL`` bytes, ``BLOCKS_TOL`` blocks), over
1e5 observer steps run as the
ECU runs them (1e4 calls of 10 substeps) and as one call of 1e5 steps.
"""

from __future__ import annotations

import gc

import numpy as np
from numba.core.runtime import _nrt_python, rtsys

from vecu.ecu.observer import (
    MODE_EXTENDED,
    MODE_PAPER,
    load_params,
    new_input,
    new_output,
    new_state,
    observer_init,
    observer_substeps,
    open_loop_step,
    steering_to_road_wheel,
)
from vecu.ecu.observer import slots as S
from vecu.tools.bench.allocs import net_growth

TRACED_TOL = 2048  # [bytes] tracemalloc noise allowed (a few interpreter-internal objects)
BLOCKS_TOL = 16  # [blocks] traced blocks' noise allowed


def _nrt() -> tuple[int, int]:
    """(allocator calls so far, allocations still alive) of numba's runtime."""
    _nrt_python.memsys_enable_stats()  # off by default (NUMBA_NRT_STATS); counting is cheap
    st = rtsys.get_allocation_stats()
    return st.alloc + st.mi_alloc, (st.alloc - st.free) + (st.mi_alloc - st.mi_free)


def test_observer_substeps_do_not_allocate():
    p = load_params("cr_vehicle2").to_array()
    x, u, y = new_state(), new_input(), new_output()
    observer_init(x, p, 19.4)
    steering_to_road_wheel(0.4, p, u)
    u[S.OMEGA : S.OMEGA + 4] = 19.4 / 0.344
    u[S.AY] = 3.0
    tq = np.array([-100.0, -100.0, -50.0, -50.0])
    _nrt()
    for mode in (MODE_PAPER, MODE_EXTENDED):  # warm up: compile and first-call caches
        observer_substeps(x, u, p, 1e-3, 10, mode, y)
    open_loop_step(x.copy(), tq, u.copy(), p, 1e-3, y.copy())

    def steps() -> None:
        for i in range(10_000):
            observer_substeps(x, u, p, 1e-3, 10, i & 1, y)
        observer_substeps(x, u, p, 1e-3, 100_000, MODE_PAPER, y)
        for _ in range(1000):
            open_loop_step(x, tq, u, p, 1e-3, y)

    gc.collect()
    gc.disable()
    try:
        nrt0 = _nrt()
        heap = net_growth(steps, 1, warmup=0)  # what the steps allocated, not another thread
        nrt1 = _nrt()
        calls_a = _nrt()[0]
        observer_substeps(x, u, p, 1e-3, 1, MODE_PAPER, y)
        calls_b = _nrt()[0]
        observer_substeps(x, u, p, 1e-3, 100_000, MODE_EXTENDED, y)
        calls_c = _nrt()[0]
    finally:
        gc.enable()
    # Only the call boundary allocates (numba wraps each array argument), never the steps.
    assert calls_c - calls_b == calls_b - calls_a <= 8  # 4 arrays x (meminfo + data)
    assert nrt1[1] == nrt0[1], "numba memory left allocated"
    assert heap["traced_bytes"] <= TRACED_TOL, heap
    assert heap["traced_blocks"] <= BLOCKS_TOL, heap
    assert np.all(np.isfinite(x)) and np.all(np.isfinite(y))

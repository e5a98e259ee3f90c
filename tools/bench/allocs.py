"""Allocation accounting for the hot loop: net growth and transient allocator calls.

``net_growth(fn, n)``: tracemalloc's traced bytes and ``sys.getallocatedblocks()`` before
and after ``n`` calls (flat means zero net allocations); ``traced_bytes`` and ``traced_blocks``
count only what was allocated under those calls (a traced frame at ``_calls``' call line, up to
``FRAMES`` deep): not what another thread allocated meanwhile (a pytest-xdist worker's
execnet thread receives the next tests' ids while a test runs: 18 kB once, in a suite run
beside two CPU hogs), nor the snapshots' bookkeeping. ``allocated_blocks`` is the whole
process's.

``AllocatorCallCounter``: counts every CPython allocator call (malloc, calloc, realloc in
the RAW, MEM and OBJ domains, freed or not) by installing a counting wrapper written in C
(``alloc_counter.c``, built on demand with the system compiler). This is the "transient
allocator calls per cycle" figure; ``available()`` is False where no compiler exists.
``allocator_calls_per_call(fn, n, between=g)`` counts ``fn`` only, with ``g`` run between
the calls outside the count (e.g. the plant's sends and drains around an ECU step).

``nrt_allocations()``: numba's own allocator statistics (NRT), as (allocations so far,
allocations alive); the compiled kernels' allocations, which the CPython counters above
do not see.
"""

from __future__ import annotations

import ctypes
import inspect
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import tracemalloc
from collections.abc import Callable
from pathlib import Path

_SRC = Path(__file__).with_name("alloc_counter.c")
_lib = None


FRAMES = 32  # [frames] of each traced allocation, innermost first: enough to reach ``_calls``
# from what fn allocates (an ECU cycle runs at most 4 Python frames below its caller, measured)


def _calls(fn: Callable[[], object], n: int) -> None:
    for _ in range(n):
        fn()  # (``_CALL_LINE``: what is allocated under this line is fn's)


def _call_line() -> int:
    """The line of ``fn()`` in ``_calls``, read from its source (a filter on a wrong line would
    match nothing, and every heap-flat test would pass)."""
    lines, first = inspect.getsourcelines(_calls)
    return next(first + i for i, line in enumerate(lines) if line.strip().startswith("fn()"))


_CALL_LINE = _call_line()


def net_growth(fn: Callable[[], object], n: int, warmup: int = 1000) -> dict[str, int]:
    _calls(fn, warmup)
    tracemalloc.start(FRAMES)
    snap0 = tracemalloc.take_snapshot()
    blocks0 = sys.getallocatedblocks()
    _calls(fn, n)
    blocks1 = sys.getallocatedblocks()
    snap1 = tracemalloc.take_snapshot()
    tracemalloc.stop()
    under = [tracemalloc.Filter(True, __file__, _CALL_LINE, all_frames=True)]
    diff = snap1.filter_traces(under).compare_to(snap0.filter_traces(under), "filename")
    return {
        "calls": n,
        "traced_bytes": int(sum(st.size_diff for st in diff)),
        "traced_blocks": int(sum(st.count_diff for st in diff)),
        "allocated_blocks": blocks1 - blocks0,
    }


def _build():
    global _lib
    if _lib is not None:
        return _lib
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        return None
    out = Path(tempfile.mkdtemp(prefix="vecu-alloc-")) / "alloc_counter.so"
    inc = sysconfig.get_paths()["include"]
    res = subprocess.run(
        [cc, "-O2", "-shared", "-fPIC", f"-I{inc}", str(_SRC), "-o", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    if res.returncode != 0:
        return None
    _lib = ctypes.PyDLL(str(out))
    _lib.vecu_alloc_calls.restype = ctypes.c_ulonglong
    _lib.vecu_alloc_install.restype = ctypes.c_int
    _lib.vecu_alloc_install()
    return _lib


def available() -> bool:
    return _build() is not None


def allocator_calls_per_call(
    fn: Callable[[], object],
    n: int,
    warmup: int = 100,
    between: Callable[[], object] | None = None,
) -> float:
    """Mean CPython allocator calls per call of ``fn`` (NaN without a compiler).

    ``between``, if given, runs before each call of ``fn`` and is not counted.
    """
    lib = _build()
    if lib is None:
        return float("nan")
    calls = lib.vecu_alloc_calls

    def count(f):
        for _ in range(warmup):
            if between is not None:
                between()
            f()
        total = 0
        if between is None:
            c0 = calls()
            for _ in range(n):
                f()
            return (calls() - c0) / n
        for _ in range(n):
            between()
            c0 = calls()
            f()
            total += calls() - c0
        return total / n

    # the measuring loop itself allocates (ints past the small-int cache): subtract it
    return max(count(fn) - count(_noop), 0.0)


def nrt_allocations() -> tuple[int, int]:
    """numba's runtime: (allocator calls so far, allocations still alive).

    Counting is off by default (``NUMBA_NRT_STATS``); the first call switches it on, so
    compare two readings taken after one call.
    """
    from numba.core.runtime import _nrt_python, rtsys

    _nrt_python.memsys_enable_stats()
    st = rtsys.get_allocation_stats()
    return st.alloc + st.mi_alloc, (st.alloc - st.free) + (st.mi_alloc - st.mi_free)


def _noop() -> None:
    return None

"""Steady-state encode and decode allocate nothing (tracemalloc and allocated blocks flat)."""

from __future__ import annotations

import sys
import tracemalloc

import dbc
from ecu.com.codec import Codec

N = 100_000


def _measure(fn, n):
    for _ in range(1000):  # warm-up: compile, caches
        fn()
    tracemalloc.start()
    blocks0 = sys.getallocatedblocks()
    snap0 = tracemalloc.take_snapshot()
    for _ in range(n):
        fn()
    snap1 = tracemalloc.take_snapshot()
    blocks1 = sys.getallocatedblocks()
    tracemalloc.stop()
    traced = sum(
        s.size_diff
        for s in snap1.compare_to(snap0, "filename")
        if "tracemalloc" not in str(s.traceback)
    )
    return traced, blocks1 - blocks0


def test_encode_and_decode_do_not_allocate():
    tx = Codec.from_dbc(dbc.path(dbc.INPUTS))
    rx = Codec.from_dbc(dbc.path(dbc.INPUTS))
    mi = tx.message_index("IMU_ACCEL_YAW")
    tx.set_values(mi, {"AX": 1.25, "AY": -0.5, "YAW_RATE": 0.02})
    data = tx.encode(mi)  # the same preallocated bytearray every time

    def cycle():
        tx.encode(mi)
        rx.decode(mi, data)

    traced, blocks = _measure(cycle, N)
    # Tolerance: a few hundred bytes / blocks of interpreter noise (snapshot bookkeeping),
    # far below one allocation per call (1e5 calls would be >= 1e5 blocks).
    assert traced < 2048, traced
    assert abs(blocks) < 64, blocks
    assert rx.rx[mi, 14] >= N  # every frame was taken

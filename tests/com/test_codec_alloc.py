"""The codec's compiled calls allocate nothing per frame, and nothing stays allocated.

numba's own allocator statistics (NRT, ``tools.bench.allocs.nrt_allocations``) count every
allocation made by compiled code, including the call boundary's wrapping of each array
argument (a MemInfo: two NRT allocator calls per array). So a call allocates exactly that,
whatever the work:
    ``Codec.decode_staged``  NRT_DECODE_STAGED (its 12 arrays), for 1 and for 200 frames
    ``Codec.encode``         NRT_ENCODE (its 8 arrays) for every message, and one compiled
                             call that encodes every message 1 or 100 times the same
    ``Codec.decode``         NRT_DECODE (its 7 arrays, the frame's buffer included)
and the Python heap stays flat over N_NET calls (tracemalloc, what the calls allocated:
``tools.bench.allocs.net_growth``).
(The codec keeps its arrays as separate arguments: a bundle, as the ECU cycle uses, makes
numba's typing of the call ~0.4 us slower, more than wrapping 7 to 12 arrays costs.)
"""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from vecu import dbc
from vecu.ecu.com import kernels
from vecu.ecu.com.codec import Codec
from vecu.ecu.com.crc import CRC8_TABLE
from vecu.ecu.com.rxstage import RxStage
from vecu.tools.bench.allocs import net_growth, nrt_allocations
from vecu.tools.rig.inputframes import InputFrames

NRT_DECODE_STAGED = 24  # 12 arrays, each wrapped in a MemInfo (two NRT allocator calls)
NRT_ENCODE = 16  # 8 arrays
NRT_DECODE = 14  # 7 arrays
N_NET = 20_000
TRACED_TOL = 32_768  # [bytes] one leaked block per call would be >= 16 * N_NET bytes
BLOCKS_TOL = 512  # [blocks] one leaked block per call would be N_NET blocks


def _nrt_of(fn) -> tuple[int, int]:
    """(NRT allocator calls, allocations left alive) of one call of ``fn``."""
    calls0, alive0 = nrt_allocations()
    fn()
    calls1, alive1 = nrt_allocations()
    return calls1 - calls0, alive1 - alive0


def _staged(frames: InputFrames, n: int) -> RxStage:
    stage = RxStage(256)
    while stage.n < n:
        for msg in frames.cycle():
            if stage.n < n:
                stage.put(msg, 10_000_000 * stage.n)
    return stage


def test_decode_staged_allocates_the_same_for_1_and_200_frames():
    frames = InputFrames()
    rx = Codec.from_dbc(dbc.path(dbc.INPUTS))
    one, many = _staged(frames, 1), _staged(frames, 200)
    rx.decode_staged(one)  # compile / load the cache
    rx.decode_staged(many)
    nrt_allocations()
    n1 = _nrt_of(lambda: rx.decode_staged(one))
    n200 = _nrt_of(lambda: rx.decode_staged(many))
    assert n1 == n200 == (NRT_DECODE_STAGED, 0), (n1, n200)
    # the frames really were decoded (not all rejected before the decode kernel)
    assert np.count_nonzero(many.results[:200] == 0) >= 150


@njit
def _encode_rounds(rounds, rows, values, tx_counter, msg_i, sig_i, sig_f, saturations, table):
    """Every message encoded ``rounds`` times in one compiled call (8 arrays wrapped)."""
    n = 0
    for _ in range(rounds):
        for mi in range(rows.shape[0]):
            n += kernels.encode_frame(mi, values, rows[mi], tx_counter, msg_i, sig_i, sig_f,
                                      saturations, table)  # fmt: skip
    return n


@pytest.mark.parametrize("name", [dbc.INPUTS, dbc.OUTPUTS, dbc.TRUTH])
def test_encode_allocates_only_at_the_boundary(name):
    tx = Codec.from_dbc(dbc.path(name))
    n_msg = len(tx.message_names)
    for mi in range(n_msg):
        tx.encode(mi)
    nrt_allocations()
    per_message = [_nrt_of(lambda mi=mi: tx.encode(mi)) for mi in range(n_msg)]
    assert set(per_message) == {(NRT_ENCODE, 0)}, per_message
    rows = np.zeros((n_msg, 8), dtype=np.uint8)
    lay = tx.layout
    arrays = (tx.values, tx.tx_counter, lay.msg_i, lay.sig_i, lay.sig_f, tx.saturations, CRC8_TABLE)
    _encode_rounds(1, rows, *arrays)
    once = _nrt_of(lambda: _encode_rounds(1, rows, *arrays))
    hundred = _nrt_of(lambda: _encode_rounds(100, rows, *arrays))
    assert once == hundred == (NRT_ENCODE, 0), (once, hundred)


def test_single_frame_decode_allocates_only_at_the_boundary():
    tx = Codec.from_dbc(dbc.path(dbc.INPUTS))
    rx = Codec.from_dbc(dbc.path(dbc.INPUTS))
    mi = tx.message_index("IMU_ACCEL_YAW")
    data = tx.encode(mi)
    rx.decode(mi, data)
    nrt_allocations()
    assert _nrt_of(lambda: rx.decode(mi, data)) == (NRT_DECODE, 0)


def test_encode_and_decode_leave_the_python_heap_flat():
    tx = Codec.from_dbc(dbc.path(dbc.INPUTS))
    rx = Codec.from_dbc(dbc.path(dbc.INPUTS))
    mi = tx.message_index("IMU_ACCEL_YAW")
    tx.set_values(mi, {"AX": 1.25, "AY": -0.5, "YAW_RATE": 0.02})
    data = tx.encode(mi)  # the same preallocated bytearray every time

    def cycle():
        tx.encode(mi)
        rx.decode(mi, data)

    res = net_growth(cycle, N_NET)
    traced, blocks = res["traced_bytes"], res["traced_blocks"]
    # interpreter noise only (snapshot bookkeeping, the type attribute cache's name strings)
    assert traced < TRACED_TOL, traced
    assert abs(blocks) < BLOCKS_TOL, blocks
    assert rx.rx[mi, 14] >= N_NET  # every frame was taken

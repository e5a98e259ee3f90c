"""The ECU cycle's arrays as one bundle (``ecu.runtime.bundle``).

``ecu_cycle`` (``ecu.runtime.cycle``) runs on 26 arrays; were they its arguments, numba would
wrap each of them at a call from Python (52 NRT allocator calls per cycle), and their list
would be written out again in every kernel that passes them on. ``ObserverEcu`` builds a
``CycleArrays`` bundle once and calls ``cycle.run_cycle`` (= ``ecu_cycle``) with it: the
call wraps nothing, and the kernels read the arrays from the bundle (``b.x``, ``b.c``).

Fields (``CYCLE_FIELDS``, the one list of them): the receive stage (``st_*``), the input
codec (``in_*``), the output codec and TX rows (``out_*``), the CRC table, the I/O map and
the observer's and runtime's arrays. An array added here is passed by ``ObserverEcu`` (by
keyword) and read by the kernel that needs it; nothing else changes.
"""

from __future__ import annotations

from numba.experimental import structref

from vecu.common.jit import kernel
from vecu.ecu.runtime import bundle

CYCLE_FIELDS = (
    "st_ids", "st_len", "st_data", "st_res",
    "in_id2msg", "in_msg", "in_sig", "in_sigf", "in_val", "in_rx",
    "out_id2msg", "out_msg", "out_sig", "out_sigf", "out_val", "out_bytes", "out_ctr", "out_sat",
    "crc", "io", "x", "u", "p", "y", "c", "cfg",
)  # fmt: skip


@structref.register
class CycleArraysType(bundle.BundleType):
    """numba type of a ``CycleArrays`` bundle."""


class CycleArrays(bundle.Bundle):
    """The arrays of one ECU (``CYCLE_FIELDS``), held by reference."""


structref.define_proxy(CycleArrays, CycleArraysType, CYCLE_FIELDS)


@kernel
def _new_cycle_arrays(*arrays):
    """The bundle of ``arrays`` (``CYCLE_FIELDS`` order; numba's cache: no compile at start)."""
    return CycleArrays(*arrays)


def cycle_arrays(**arrays) -> CycleArrays:
    """The bundle of one ECU's arrays (keyword per ``CYCLE_FIELDS`` name)."""
    return bundle.make(_new_cycle_arrays, CYCLE_FIELDS, arrays)

"""The fault bus itself: spec and TOML agree, it is deterministic, each fault does what it says.

Pass criteria: a spec string and the equivalent TOML give the same configuration; the
same seed and frames give the same faulted stream (a different seed a different one);
delay delivers a frame N cycles late before that cycle's frames, reorder after them,
corrupt flips exactly ``bits`` bits, truncate shortens, duplicate repeats, windows hold.
"""

from __future__ import annotations

import os
import sys

import can

from vecu.tools.buses.fault import FaultBus
from vecu.tools.faults import load_faults, parse_spec

sys.path.insert(0, os.path.dirname(__file__))
from ecu_harness import ListBus


def _frames(cycle: int) -> list[can.Message]:
    return [
        can.Message(
            arbitration_id=fid, is_extended_id=False, data=bytes([cycle % 256, fid % 256]) * 4
        )
        for fid in (0xA0, 0xA1, 0xB0, 0xC0)
    ]


def _stream(spec: str, cycles: int = 200, seed: int | None = None) -> list[list[tuple]]:
    inner = ListBus()
    bus = FaultBus(inner, spec, seed=seed)
    out = []
    for k in range(cycles):
        inner.queue.extend(_frames(k))
        got = []
        while (m := bus.recv(0.0)) is not None:
            got.append((m.arbitration_id, bytes(m.data), m.is_error_frame))
        out.append(got)
    return out


def test_spec_and_toml_agree(tmp_path):
    text = "seed=3; drop=0.1:ids=0xA0/0xB0; flood:id=0x123,count=7,stop=2.5"
    toml = tmp_path / "f.toml"
    toml.write_text(
        "seed = 3\n[drop]\nrate = 0.1\nids = [0xA0, 0xB0]\n[flood]\nid = 0x123\ncount = 7\n"
        "stop = 2.5\n"
    )
    assert load_faults(str(toml)) == parse_spec(text) == load_faults(text)


def test_deterministic_per_seed():
    spec = "seed=1; drop=0.1; corrupt=0.1; duplicate=0.1; reorder=0.05; delay=0.05:cycles=3"
    assert _stream(spec) == _stream(spec)
    assert _stream(spec) != _stream(spec, seed=2)


def test_delay_reorder_corrupt_truncate_duplicate():
    late = _stream("delay:ids=0xA1,start=0.5,stop=0.51,cycles=3")  # cycle 50's 0xA1 frame
    assert [f[0] for f in late[50]] == [0xA0, 0xB0, 0xC0]
    assert late[53][0] == (0xA1, bytes([50, 0xA1]) * 4, False)  # first in cycle 53
    swapped = _stream("reorder:ids=0xA1,start=0.5,stop=0.51")
    assert swapped[51][-1] == (0xA1, bytes([50, 0xA1]) * 4, False)  # after cycle 51's own
    flipped = _stream("seed=4; corrupt=1.0:bits=3")
    for k, got in enumerate(flipped[:20]):
        for (_fid, data, _), ref in zip(got, _frames(k), strict=True):
            assert sum(bin(a ^ b).count("1") for a, b in zip(data, ref.data, strict=True)) == 3
    short = _stream("seed=5; truncate=1.0", cycles=20)
    assert all(len(d) < 8 for got in short for _, d, _ in got)
    dup = _stream("duplicate:ids=0xC0,start=0,stop=0.1", cycles=20)
    assert [len(g) for g in dup] == [5] * 10 + [4] * 10


def test_injections_and_bus_errors_are_counted():
    inner = ListBus()
    bus = FaultBus(inner, "flood:id=0x7DF,count=3; error:count=2; rxerror:start=0.1,stop=0.12")
    n_err = 0
    for k in range(20):
        inner.queue.extend(_frames(k))
        try:
            while bus.recv(0.0) is not None:
                pass
        except can.CanOperationError:
            n_err += 1
    assert n_err == bus.injected["rxerror"] == 2
    assert bus.injected["flood"] == 3 * 18 and bus.injected["error"] == 2 * 18
    assert bus.frames_in == 4 * 20  # the frames held back by the bus errors came later

"""The lockstep bus hands the same frames as python-can's virtual bus: same estimates."""

from __future__ import annotations

import can
import numpy as np
import pytest

from vecu.tools.buses.fault import bus_wrapper
from vecu.tools.buses.lockstep import lockstep_pair
from vecu.tools.rig.embedded import EmbeddedRun


def test_pair_hands_frames_by_reference_in_order():
    a, b = lockstep_pair()
    msgs = [can.Message(arbitration_id=i, data=[i]) for i in range(3)]
    for m in msgs:
        a.send(m)
    assert [b.recv(0.0) for _ in range(4)] == [*msgs, None]
    assert b.recv(0.0) is None and a.recv(0.0) is None
    b.send(msgs[0])
    assert a.recv(0.0) is msgs[0]
    a.shutdown()
    with pytest.raises(can.CanOperationError):
        b.send(msgs[0])
    b.shutdown()


@pytest.mark.parametrize("faults", [None, "seed=2; drop=0.02; corrupt=0.02; delay=0.02"])
def test_estimates_bit_identical_to_the_virtual_bus(faults):
    runs = {}
    for bus in ("virtual", "lockstep"):
        wrap = bus_wrapper(faults) if faults else None
        r = EmbeddedRun("sine_with_dwell", model="twotrack", seed=3, duration=1.5, mode=0,
                        bus=bus, bus_wrapper=wrap)  # fmt: skip
        runs[bus] = r.run()
    v, s = runs["virtual"], runs["lockstep"]
    assert v.frames == s.frames
    for k in v.est:
        assert np.array_equal(v.est[k], s.est[k], equal_nan=True), k
    assert v.counters == s.counters

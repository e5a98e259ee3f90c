"""E2E faults through the whole ECU: bit flips, counter repeats and jumps.

Pass criteria:
  * every single-bit flip of every input message (4 messages x 64 bits, each flipped in a
    frame that would otherwise be the next good one) is rejected as ERROR by
    ``ObserverEcu.step``, counted in RX_N_ERROR, and leaves the input values and the
    observer state exactly as a cycle without that frame;
  * a counter step d = 0 is REPEATED, d = 1 OK, d = 2..3 OKSOMELOST, d = 4..14
    WRONGSEQUENCE (data not taken, the next +1 frame OK again), counter 15 ERROR;
  * through the fault bus: every injected duplicate is counted as REPEATED, and a burst
    of >= 3 frames lost on the bus is classified WRONGSEQUENCE on the next frame.
"""

from __future__ import annotations

import os
import sys

import can
import numpy as np
import pytest

from vecu.ecu.com import e2e
from vecu.ecu.runtime import slots as s
from vecu.tools.buses.fault import FaultBus

sys.path.insert(0, os.path.dirname(__file__))
from ecu_harness import (
    INPUT_NAMES,
    PERIOD_NS,
    Inputs,
    ListBus,
    ready_ecu,
    restore,
    snapshot,
)


@pytest.fixture(scope="module")
def ready():
    ecu, bus, inputs, t0 = ready_ecu()
    yield ecu, bus, inputs, t0
    bus.shutdown()


def _next_frames(inputs: Inputs) -> list[can.Message]:
    """The four frames that would come next, without advancing the source's counters."""
    saved = inputs.codec.tx_counter.copy()
    frames = inputs.cycle()
    inputs.codec.tx_counter[:] = saved
    return frames


def test_every_single_bit_flip_of_every_input_is_rejected(ready):
    ecu, bus, inputs, t0 = ready
    base = snapshot(ecu)
    good = _next_frames(inputs)
    rejected = 0
    flips = 0
    for k, frame in enumerate(good):
        mi = ecu.inputs.index_of_id(frame.arbitration_id)
        others = [g for g in good if g is not frame]
        restore(ecu, base)
        bus.queue.clear()
        bus.queue.extend(others)
        ecu.step(t0)
        ref_values, ref_x = ecu.inputs.values.copy(), ecu.x.copy()
        for bit in range(8 * len(frame.data)):
            data = bytearray(frame.data)
            data[bit // 8] ^= 1 << (bit % 8)
            restore(ecu, base)
            bus.queue.clear()
            bus.queue.extend(
                [can.Message(arbitration_id=frame.arbitration_id, data=data, is_extended_id=False)]
            )
            bus.queue.extend(others)
            ecu.step(t0)
            flips += 1
            verdict = int(ecu.stage.results[0])
            assert verdict == e2e.ERROR, (INPUT_NAMES[k], bit)
            assert ecu.inputs.rx[mi, e2e.RX_N_ERROR] == base["rx"][mi, e2e.RX_N_ERROR] + 1
            assert np.array_equal(ecu.inputs.values, ref_values, equal_nan=True)
            assert np.array_equal(ecu.x, ref_x)
            rejected += 1
    assert flips == rejected == 4 * 64
    restore(ecu, base)


@pytest.mark.parametrize(
    ("delta", "verdict"),
    [(0, e2e.REPEATED), (1, e2e.OK), (2, e2e.OKSOMELOST), (3, e2e.OKSOMELOST)]
    + [(d, e2e.WRONGSEQUENCE) for d in range(4, 15)],
)
def test_counter_steps_are_classified(ready, delta, verdict):
    ecu, bus, inputs, t0 = ready
    base = snapshot(ecu)
    fid = inputs.frame_id("IMU_ACCEL_YAW")
    mi = ecu.inputs.index_of_id(fid)
    last = int(ecu.inputs.rx[mi, e2e.RX_LAST_COUNTER])
    template = inputs.frame("IMU_ACCEL_YAW").data
    did = int(ecu.inputs.data_id[mi])

    def frame(counter):
        return can.Message(
            arbitration_id=fid, data=e2e.protect_bytes(template, did, counter), is_extended_id=False
        )

    bus.queue.append(frame((last + delta) % 15))
    before = ecu.inputs.rx[mi].copy()
    ecu.step(t0)
    assert int(ecu.stage.results[0]) == verdict
    taken = ecu.inputs.rx[mi, e2e.RX_N_ACCEPTED] - before[e2e.RX_N_ACCEPTED]
    assert taken == (1 if verdict in (e2e.OK, e2e.OKSOMELOST) else 0)
    if verdict == e2e.WRONGSEQUENCE:  # resynchronised: the next frame is OK again
        bus.queue.append(frame((last + delta + 1) % 15))
        ecu.step(t0 + PERIOD_NS)
        assert int(ecu.stage.results[0]) == e2e.OK
    restore(ecu, base)


def test_counter_value_15_is_an_error(ready):
    ecu, bus, inputs, t0 = ready
    base = snapshot(ecu)
    fid = inputs.frame_id("STEERING_ANGLE")
    mi = ecu.inputs.index_of_id(fid)
    data = e2e.protect_bytes(inputs.frame("STEERING_ANGLE").data, int(ecu.inputs.data_id[mi]), 15)
    bus.queue.append(can.Message(arbitration_id=fid, data=data, is_extended_id=False))
    ecu.step(t0)
    assert int(ecu.stage.results[0]) == e2e.ERROR
    restore(ecu, base)


def _run_faulted(spec: str, cycles: int):
    inner = ListBus()
    bus = FaultBus(inner, spec)
    from vecu.ecu.runtime.ecu import ObserverEcu

    ecu = ObserverEcu(bus, publish_timing=False)
    inputs = Inputs()
    for k in range(cycles):
        inner.queue.extend(inputs.cycle())
        ecu.step(k * PERIOD_NS)
    bus.shutdown()
    return ecu, bus


def test_duplicates_are_counted_as_repeated():
    ecu, bus = _run_faulted("seed=4; duplicate=0.05", 2000)
    repeated = int(ecu.inputs.rx[:, e2e.RX_N_REPEATED].sum())
    assert bus.injected["duplicate"] > 300
    assert repeated == bus.injected["duplicate"]
    assert ecu.inputs.rx[:, e2e.RX_N_ERROR].sum() == 0
    assert ecu.c[s.C_OUTPUTS_VALID] == 1


def test_a_burst_of_lost_frames_is_a_wrong_sequence():
    # the wheel-speed front frames of cycles 100, 101, 102 are lost on the bus (30 ms)
    ecu, bus = _run_faulted("drop:ids=0xA0,start=1.0,stop=1.03", 200)
    mi = ecu.inputs.index_of_id(0xA0)
    assert bus.injected["drop"] == 3
    assert ecu.inputs.rx[mi, e2e.RX_N_WRONGSEQUENCE] == 1
    assert ecu.inputs.rx[mi, e2e.RX_N_OKSOMELOST] == 0
    assert ecu.c[s.C_TIMEOUTS + s.IN_WSF] == 1  # 4 cycles without data taken: timed out
    assert ecu.c[s.C_OUTPUTS_VALID] == 1  # recovered long before cycle 200

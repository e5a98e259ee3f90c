"""Clock jumps, dt <= 0 and bus-timestamp jumps: no false timeouts, no NaN or inf (SPEC 6).

The ECU stamps frames with its own cycle time and counts ages in cycles, so a jumping
clock (``tools.faults.JumpingClock``) changes nothing but the clock-jump counter, and bus
timestamps are not read at all.

Pass criteria:
  * ``now_ns`` jumping +1000 s, -10 s, dt = 0 and dt < 0 several times: every jump counted
    (C_TIME_JUMPS), no timeout, estimates valid every cycle, and from the first valid cycle
    on every estimate finite and every sent estimate frame free of invalid raws (the codec
    sends a NaN as its signal's invalid raw, cantools decodes it to "INVALID") and of
    saturation (an inf is saturated and flagged in ECU_STATUS); the estimates are
    bit-identical to a run on a regular clock;
  * every bus timestamp shifted (``timestamp`` fault, +1000 s): estimates bit-identical to
    the clean lockstep run.
"""

from __future__ import annotations

import os
import sys

import cantools
import numpy as np

from vecu import dbc
from vecu.ecu.runtime import slots as s
from vecu.ecu.runtime.clock import LockstepClock
from vecu.ecu.runtime.ecu import ObserverEcu
from vecu.tools.buses.fault import bus_wrapper
from vecu.tools.faults import JumpingClock
from vecu.tools.rig.embedded import EmbeddedRun

sys.path.insert(0, os.path.dirname(__file__))
from ecu_harness import ESTIMATE_MESSAGES, PERIOD_NS, Inputs, ListBus

# output frames per ECU cycle: one per message of the output DBC
N_OUT = len(cantools.database.load_file(str(dbc.path(dbc.OUTPUTS))).messages)

OUT = cantools.database.load_file(str(dbc.path(dbc.OUTPUTS)))
JUMPS = {60: 10**12, 80: -(10**10), 100: -PERIOD_NS, 101: -PERIOD_NS, 120: -3 * PERIOD_NS}
VALID_FROM = 20  # [cycles] the estimates are valid from here on (recovery hold over)


def _run(clock, cycles=200):
    bus = ListBus(keep=True)
    ecu = ObserverEcu(bus, publish_timing=False)
    inputs = Inputs()
    est, valid, sent_before = [], [], []
    for _ in range(cycles):
        bus.queue.extend(inputs.cycle())
        sent_before.append(len(bus.sent))
        ecu.step(clock())
        clock.base.advance(PERIOD_NS)
        est.append(ecu.outputs.values.copy())
        valid.append(int(ecu.c[s.C_OUTPUTS_VALID]))
    bus.shutdown()
    return ecu, bus.sent[sent_before[VALID_FROM] :], np.array(est), np.array(valid)


def _physical_faults(frames) -> list[str]:
    """Estimate signals sent as their invalid raw, and status frames flagging saturation."""
    est_ids = {OUT.get_message_by_name(n).frame_id for n in ESTIMATE_MESSAGES}
    status_id = OUT.get_message_by_name("ECU_STATUS").frame_id
    found = []
    for m in frames:
        vals = OUT.decode_message(m.arbitration_id, m.data)  # scaled, choices decoded
        if m.arbitration_id in est_ids:
            found += [f"{k}=INVALID" for k, v in vals.items() if str(v) == "INVALID"]
        elif m.arbitration_id == status_id and vals["SATURATED"]:
            found.append("SATURATED")
    return found


def test_clock_jumps_and_non_positive_steps():
    ecu, frames, est, valid = _run(JumpingClock(LockstepClock(), JUMPS))
    _, _, ref_est, _ = _run(JumpingClock(LockstepClock(), {}))
    # +1000 s, -10 s, two dt = 0 and one dt < 0 (a step back of 2 periods)
    assert ecu.c[s.C_TIME_JUMPS] == len(JUMPS)
    assert sum(ecu.c[s.C_TIMEOUTS : s.C_TIMEOUTS + 4]) == 0
    assert valid[VALID_FROM:].all()
    assert np.array_equal(est, ref_est, equal_nan=True)
    assert np.isfinite(est[VALID_FROM:]).all()
    assert len(frames) == N_OUT * (len(est) - VALID_FROM)  # every output message once
    assert _physical_faults(frames) == []
    assert np.isfinite(ecu.x).all()


def test_bus_timestamp_jumps_are_ignored():
    args = dict(scenario="step_steer", model="twotrack", truth=False)
    ref = EmbeddedRun(**args).run()
    wrap = bus_wrapper("timestamp:jump=1000,start=0")
    res = EmbeddedRun(**args, bus_wrapper=wrap).run()
    assert wrap.last.injected["timestamp"] == wrap.last.frames_in > 0
    for k in ref.est:
        assert np.array_equal(ref.est[k], res.est[k], equal_nan=True), k
    assert res.counters["time_jumps"] == 0

"""Send failures, bus errors and error frames: counted, flagged, survived (SPEC 6).

Pass criteria:
  * lockstep, ``txfail`` for 0.5 s: every failed send counted (C_TX_ERRORS = injected),
    no exception, every cycle run; TX_DEGRADED set from the first failure until
    G_FLAG_CYCLES cycles after the last, then cleared (resumed); 7 frames per cycle
    outside the failure window;
  * lockstep, ``rxerror`` and error frames: counted (C_RX_ERRORS, C_ERROR_FRAMES =
    injected), estimates still valid at the end;
  * real time (``run_realtime`` on the monotonic clock, 150 cycles) under txfail, rxerror
    and error frames: the loop completes its cycles without raising; the deadline misses
    are reported (a figure, not asserted: it depends on the machine's load);
  * the schedule: under a mix of every fault kind the ECU never sends more than its 7
    frames in a cycle.
"""

from __future__ import annotations

import os
import sys

import cantools
import numpy as np

from vecu import dbc
from vecu.ecu.runtime import slots as s
from vecu.ecu.runtime.ecu import ObserverEcu
from vecu.ecu.runtime.loop import run_realtime
from vecu.tools.buses.fault import FaultBus, bus_wrapper
from vecu.tools.rig.embedded import EmbeddedRun

sys.path.insert(0, os.path.dirname(__file__))
from ecu_harness import PERIOD_NS, Inputs, ListBus

# output frames per ECU cycle: one per message of the output DBC
N_OUT = len(cantools.database.load_file(str(dbc.path(dbc.OUTPUTS))).messages)

OUT = cantools.database.load_file(str(dbc.path(dbc.OUTPUTS)))
STATUS = OUT.get_message_by_name("ECU_STATUS").frame_id
FIGURES: dict[str, float] = {}


def _lockstep(spec: str, cycles: int):
    inner = ListBus(keep=True)
    bus = FaultBus(inner, spec)
    ecu = ObserverEcu(bus, publish_timing=False)
    inputs = Inputs()
    status = []
    for k in range(cycles):
        inner.queue.extend(inputs.cycle())
        n0 = len(inner.sent)
        ecu.step(k * PERIOD_NS)
        sent = inner.sent[n0:]
        st = [m for m in sent if m.arbitration_id == STATUS]
        status.append(OUT.decode_message(STATUS, st[0].data)["TX_DEGRADED"] if st else None)
    bus.shutdown()
    return ecu, bus, status


def test_send_failures_degrade_then_resume():
    ecu, bus, status = _lockstep("txfail:start=1.0,stop=1.5", 400)
    flag = int(ecu.cfg[s.G_FLAG_CYCLES])
    assert bus.injected["txfail"] == 50 * N_OUT
    assert ecu.c[s.C_TX_ERRORS] == bus.injected["txfail"]
    assert ecu.c[s.C_CYCLES] == 400
    assert status[100:150] == [None] * 50  # nothing got through during the window
    assert all(v == 1 for v in status[150 : 150 + flag])  # degraded for G_FLAG_CYCLES...
    assert all(v == 0 for v in status[150 + flag :])  # ... then resumed
    assert bus.tx_per_cycle == {N_OUT: 350, 0: 50}
    assert ecu.c[s.C_OUTPUTS_VALID] == 1


def test_bus_errors_and_error_frames_are_counted():
    ecu, bus, _ = _lockstep("seed=9; rxerror=0.02; error=0.1:count=3", 600)
    assert bus.injected["rxerror"] > 5 and bus.injected["error"] > 100
    assert ecu.c[s.C_RX_ERRORS] == bus.injected["rxerror"]
    assert ecu.c[s.C_ERROR_FRAMES] == bus.injected["error"]
    assert ecu.c[s.C_CYCLES] == 600
    assert ecu.c[s.C_OUTPUTS_VALID] == 1
    assert np.isfinite(ecu.x).all()


def test_real_time_loop_survives_bus_errors():
    inner = ListBus()
    bus = FaultBus(inner, "seed=3; txfail=0.2; rxerror=0.05; error=0.2:count=5")
    ecu = ObserverEcu(bus)
    ecu.warm_up()
    inputs = Inputs()
    keeper = run_realtime(
        ecu, lambda: False, max_cycles=150, on_cycle=lambda e: inner.queue.extend(inputs.cycle())
    )
    bus.shutdown()
    assert keeper.cycles == ecu.c[s.C_CYCLES] == 150
    assert ecu.c[s.C_TX_ERRORS] == bus.injected["txfail"] > 0
    assert ecu.c[s.C_RX_ERRORS] == bus.injected["rxerror"] > 0
    FIGURES.update(keeper.summary())
    print(f"real time under bus faults: {keeper.summary()}")


EVERY_FAULT = (
    "seed=11; drop=0.02; delay=0.02:cycles=2; duplicate=0.02; reorder=0.02; corrupt=0.02; "
    "truncate=0.02; timestamp=0.05; flood:id=0x0B0,count=5,data=replay,where=mixed; "
    "flood:id=0x555,count=20,where=mixed; spoof=0.1; error=0.1; rxerror=0.01; txfail=0.01"
)


def test_never_more_than_the_schedule_under_every_fault():
    wrap = bus_wrapper(EVERY_FAULT)
    result = EmbeddedRun(
        "paper_braking_in_turn", model="twotrack", truth=False, bus_wrapper=wrap
    ).run()
    fb = wrap.last
    assert all(v > 0 for v in fb.injected.values()), fb.injected
    assert max(fb.tx_per_cycle) == N_OUT
    c = result.counters
    assert c["tx_frames"] + c["tx_errors"] == N_OUT * c["cycles"]
    assert c["nonfinite"] == 0 and c["quant_violations"] == 0
    finite = np.concatenate([v[result.valid == 1] for v in result.est.values()])
    assert np.isfinite(finite).all()

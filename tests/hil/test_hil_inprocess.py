"""The hil-check rig and checks against an ECU thread on python-can's virtual bus.

No namespace or second process needed (this runs where the udp_multicast tests skip): the
ECU's real-time loop runs in a thread of the test process. The GIL makes both sides'
timing noisier than two processes, so only the checks that do not judge timing jitter are
asserted here; tests/hil/test_hil_check.py covers the whole contract across processes.
"""

from __future__ import annotations

import sys
import threading
import uuid
from pathlib import Path

import can
import pytest

from ecu.runtime.ecu import ObserverEcu
from ecu.runtime.loop import run_realtime
from tools.hil import tolerances
from tools.hil.checks import run_checks
from tools.hil.faulty_ecu import FaultyEcu
from tools.hil.rig import HilRig

VM = Path(__file__).parent.parent / "data" / "hil" / "vm_tolerances.toml"
ROBUST = ("ecu_present", "e2e_crc.", "e2e_counter.", "timeout_reaction.", "timeout_independent.",
          "recovery.", "values.", "response_latency")  # fmt: skip


def _session(make_ecu):
    ch = f"vecu-hil-{uuid.uuid4().hex[:8]}"
    bench_bus = can.Bus(interface="virtual", channel=ch)
    ecu_bus = can.Bus(interface="virtual", channel=ch)
    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-4)  # the ECU thread spins before each deadline
    stop = threading.Event()
    try:
        ecu = make_ecu(ecu_bus)
        ecu.warm_up()
        th = threading.Thread(target=run_realtime, args=(ecu, stop.is_set), daemon=True)
        th.start()
        rig = HilRig(bench_bus, model="twotrack", duration_s=4.0, gap_at_s=1.5)
        assert rig.wait_for_ecu(10.0)
        rec = rig.run()
    finally:
        stop.set()
        sys.setswitchinterval(old)
    th.join(timeout=10)
    bench_bus.shutdown()
    ecu_bus.shutdown()
    return {r.name: r for r in run_checks(rec, rig.outputs, tolerances.load(VM))}


@pytest.mark.slow
def test_rig_and_checks_pass_against_our_ecu_in_a_thread():
    res = _session(ObserverEcu)
    judged = {n: r for n, r in res.items() if n.startswith(ROBUST)}
    assert len(judged) >= 25
    failed = {n: r.reason for n, r in judged.items() if not r.passed}
    assert not failed, failed


@pytest.mark.slow
def test_rig_catches_a_missing_timeout_reaction_in_a_thread():
    res = _session(lambda bus: FaultyEcu(bus, "no_timeout"))
    bad = [n for n, r in res.items() if not r.passed and n.startswith("timeout_reaction.")]
    assert len(bad) == 4, {n: r.reason for n, r in res.items() if not r.passed}
    assert "still valid" in res[bad[0]].reason

"""The hil-check rig and checks against an ECU thread on python-can's virtual bus.

No namespace or second process needed (this runs where the udp_multicast tests skip): the
ECU's real-time loop runs in a thread of the test process. Every fault of
``tests/hil/faulty_ecu.py`` is caught here by name, and the clean ECU passes every check that
does not judge timing. No timing is asserted as a pass: the GIL makes both sides' timing
noisy, so the timing checks (cycle_time, response/processing latency, bench_realtime) are
judged only in tests/hil/test_hil_check.py; here they must only fail where a fault makes the
ECU slower or its period wrong (the direction load cannot hide: load only slows an ECU
down, and the median of a 12 ms loop stays 12 ms). The contract for these sessions is
tests/data/hil/inprocess_tolerances.toml (timeout and recovery limits with 6x and 4x margins,
so that they judge the reaction, not its speed; the "late" fault sleeps 9 ms against a
6 ms limit on the fastest response).
"""

from __future__ import annotations

import sys
import threading
import uuid
from pathlib import Path

import can
import cantools
import pytest

from tests.hil.faulty_ecu import FaultyEcu
from vecu import dbc
from vecu.ecu.runtime.clock import ECU_CYCLE_NS
from vecu.ecu.runtime.ecu import ObserverEcu
from vecu.ecu.runtime.loop import run_realtime
from vecu.tools.hil import tolerances
from vecu.tools.hil.checks import run_checks
from vecu.tools.hil.rig import HilRig

# output frames per ECU cycle: one per message of the output DBC
N_OUT = len(cantools.database.load_file(str(dbc.path(dbc.OUTPUTS))).messages)

TOLERANCES = Path(__file__).parent.parent / "data" / "hil" / "inprocess_tolerances.toml"
TIMING = ("bench_realtime", "cycle_time.", "response_latency", "processing_latency")
BEHAVIOUR = ("ecu_present", "e2e_crc.", "e2e_counter.", "timeout_reaction.",
             "timeout_independent.", "recovery.", "values.")  # fmt: skip


def _session(make_ecu):
    """One session; again (once) when the bench itself was starved: a bench that skipped a
    tenth of its periods may not have played the gap or the probes (seen with three CPU-bound
    processes on this 2-core box: 263 of 400 periods skipped), which judges nothing."""
    for _attempt in range(2):
        res, rec = _session_once(make_ecu)
        if rec.skipped_periods * 10 < rec.timeline.periods:
            break
    return res


def _session_once(make_ecu):
    ch = f"vecu-hil-{uuid.uuid4().hex[:8]}"
    bench_bus = can.Bus(interface="virtual", channel=ch)
    ecu_bus = can.Bus(interface="virtual", channel=ch)
    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-4)  # the ECU thread spins before each deadline
    stop = threading.Event()
    th = None
    try:
        ecu = make_ecu(ecu_bus)
        ecu.warm_up()
        period = getattr(ecu, "period_ns", ECU_CYCLE_NS)
        th = threading.Thread(
            target=run_realtime, args=(ecu, stop.is_set), kwargs={"period_ns": period},
            daemon=True,
        )  # fmt: skip
        th.start()
        rig = HilRig(bench_bus, model="twotrack", duration_s=4.0, gap_at_s=1.5)
        assert rig.wait_for_ecu(10.0)
        rec = rig.run()
    finally:
        stop.set()
        sys.setswitchinterval(old)
        if th is not None:
            th.join(timeout=10)
        bench_bus.shutdown()
        ecu_bus.shutdown()
    res = {r.name: r for r in run_checks(rec, rig.outputs, tolerances.load(TOLERANCES))}
    return res, rec


def _failed(res: dict, prefix: str) -> dict[str, str]:
    return {n: r.reason for n, r in res.items() if not r.passed and n.startswith(prefix)}


@pytest.mark.slow
def test_clean_ecu_passes_every_behaviour_check_in_a_thread():
    res = _session(ObserverEcu)
    judged = {n: r for n, r in res.items() if n.startswith(BEHAVIOUR)}
    assert len(judged) >= 30  # 7 e2e_crc, 7 e2e_counter, 4+4 timeout/recovery, 1, 8 values
    failed = {n: r.reason for n, r in judged.items() if not r.passed}
    assert not failed, failed
    assert set(res) - set(judged) == {n for n in res if n.startswith(TIMING)}  # nothing else


@pytest.mark.slow
@pytest.mark.parametrize(
    ("fault", "arg", "caught_by", "because"),
    [
        ("wrong_period", 12.0, "cycle_time.", "median interval"),  # the 12 ms loop's median
        ("bad_crc", 5.0, "e2e_crc.", "fail the CRC"),
        ("late", 9.0, "processing_latency", "fastest response"),  # >= the 9 ms sleep
        ("no_timeout", None, "timeout_reaction.", "still valid"),
    ],
)
def test_each_injected_fault_is_caught_by_name_in_a_thread(fault, arg, caught_by, because):
    res = _session(lambda bus: FaultyEcu(bus, fault, arg))
    hits = _failed(res, caught_by)
    everything = {n: r.reason for n, r in res.items() if not r.passed}
    assert hits, f"{fault} not caught by {caught_by}: failures {everything}"
    assert any(because in why for why in hits.values()), hits
    if fault == "bad_crc":  # every output message gets bad frames (5 and 7 are coprime)
        assert len(hits) == N_OUT
    if fault == "no_timeout":  # every estimate that depends on the wheel speeds
        assert len(hits) == 4

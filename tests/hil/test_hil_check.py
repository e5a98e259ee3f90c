"""``vecu hil-check`` against ``vecu ecu`` in its own process on udp_multicast (network namespace),
and against the deliberately faulty ECU (``tests/hil/faulty_ecu.py``): each fault is caught by name.

Both processes run with a SCHED_FIFO priority where the OS allows it (``chrt``), as a HIL rig
would, each in a process group of its own that the test ends whatever happens
(``tests/runtime/procgroup.py``). The sessions use ``tests/data/hil/vm_tolerances.toml``:
the shipped contract with the limits on the speed of a reaction (timeout, recovery) wide
enough that only a missing reaction fails them.

No timing of this shared box is a pass/fail here: whether a timing check (bench_realtime,
cycle_time, response_latency, processing_latency) passes depends on the box's load as much as
on the ECU (CI saw bench_realtime fail with 3 bench periods skipped, and the shipped jitter
and 3.5 ms processing limits are a real rig's). What the test judges instead is what the
check reports: every check of the contract present, each with its reason and its figures, and
each timing verdict the one its own figures and the limits give. The faults judge the figures
the injected numbers put in the report, in the direction load cannot hide (load only adds
delay): the wrong_period ECU's 12 ms loop shows as a median interval of 12 ms, every answer of
the late ECU comes after its 6 ms sleep. The verdict logic itself, timing included, is tested
on synthetic recordings with exact arrival times in ``test_hil_parts.py``; timing as such is
the bench's (``vecu bench``).
"""

from __future__ import annotations

import json
import os
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import cantools
import pytest

from tests.hil.faulty_ecu import FAULTS
from tests.runtime.procgroup import Child
from vecu import dbc
from vecu.tools.buses.netns import NetNs, rt_prefix
from vecu.tools.hil.checks import BENCH_LATE_FRACTION

GROUP = "239.74.163.11"
BUS = ["--interface", "udp_multicast", "--channel", GROUP]
VECU = [sys.executable, "-m", "vecu.tools.cli"]
FAULTY = [sys.executable, str(Path(__file__).with_name("faulty_ecu.py"))]
VM_TOLERANCES = Path(__file__).resolve().parents[1] / "data" / "hil" / "vm_tolerances.toml"
HIL = ["hil-check", *BUS, "--model", "twotrack", "--duration", "5", "--gap-at", "1.5",
       "--wait", "60", "--tolerances", str(VM_TOLERANCES)]  # fmt: skip
ENV = {**os.environ, "PYTHONUNBUFFERED": "1"}
# the checks that judge timing (of the ECU and of the bench on this shared box)
TIMING = ("bench_realtime", "cycle_time.", "response_latency", "processing_latency")
OUTPUTS = cantools.database.load_file(str(dbc.path(dbc.OUTPUTS))).messages
# what each group of checks reports (``measured``)
FIGURES = {
    "bench_realtime": {"late_periods", "skipped_periods"},
    "cycle_time": {"frames", "median_ms", "jitter_p99_ms", "max_ms"},
    "e2e_crc": {"frames", "crc_errors", "sequence_errors", "lost"},
    "e2e_counter": {"frames", "crc_errors", "sequence_errors", "lost"},
    "response_latency": {"probes", "answered", "responses_ms"},
    "processing_latency": {"probes", "answered", "responses_ms"},
    "timeout_reaction": {"gap_ms", "frames_in_gap"},
    "recovery": {"recover_ms"},
    "timeout_independent": {"invalid"},
}
LATENCY_FIGURES = {"max_ms", "min_ms", "median_ms"}  # once enough probes were answered


def _session(tmp_path, ecu_cmd: list[str]) -> tuple[int, str, dict, ET.Element]:
    """(exit status, stdout, JSON report, JUnit root) of one hil-check session."""
    junit, js = tmp_path / "hil.xml", tmp_path / "hil.json"
    with NetNs() as ns:
        if not ns.ok:
            pytest.skip(f"no network namespace for the udp_multicast test: {ns.why}")
        ecu_cmd = [*ns.prefix(), *rt_prefix(20), *ecu_cmd, *BUS, "--duration", "60"]
        hil_cmd = [*ns.prefix(), *rt_prefix(10), *VECU, *HIL, "--junit", str(junit),
                   "--json", str(js)]  # fmt: skip
        with Child(ecu_cmd, stdout=False, env=ENV) as ecu, Child(hil_cmd, env=ENV) as hil:
            rc = hil.wait(timeout=150)
            assert ecu.p.poll() is None, ecu.text()[-2000:]  # the ECU ran the whole session
    assert rc in (0, 1), hil.text()
    return rc, "".join(hil.out), json.loads(js.read_text()), ET.parse(junit).getroot()


def _failures(root: ET.Element) -> dict[str, str]:
    return {
        case.get("name"): case.find("failure").get("message")
        for case in root.iter("testcase")
        if case.find("failure") is not None
    }


def _timing_verdict(check: dict, tol: dict, periods: int) -> bool:
    """The verdict the check's own figures give against the limits the report names."""
    m, group = check["measured"], check["name"].split(".", 1)[0]
    if group == "bench_realtime":
        late = m["late_periods"] / max(periods, 1)
        return m["skipped_periods"] == 0 and late <= BENCH_LATE_FRACTION
    if group == "cycle_time":
        period = next(o.cycle_time for o in OUTPUTS if o.name == check["name"].split(".")[1])
        ct = tol["cycle_time"]
        return (
            abs(m["median_ms"] - period) <= ct["period_tol_ms"]
            and m["jitter_p99_ms"] <= ct["jitter_p99_ms"]
            and m["max_ms"] <= ct["max_gap_ms"]
        )
    lat = tol["latency"]
    if m["answered"] < max(lat["min_answered"], 1):
        return False
    if group == "response_latency":
        return m["max_ms"] <= lat["response_max_ms"]
    return m["min_ms"] <= lat["processing_max_ms"]


@pytest.mark.slow
@pytest.mark.netns
def test_hil_check_passes_against_vecu_ecu_in_its_own_process(tmp_path):
    rc, stdout, report, root = _session(tmp_path, [*VECU, "ecu"])
    session = report["sessions"][0]
    checks = {c["name"]: c for c in session["checks"]}
    failed = [f.split(":", 1)[1] for f in report["failed"]]
    # every behaviour check passes (their limits judge the reaction, not its speed)
    behaviour = [n for n in failed if not n.startswith(TIMING)]
    assert not behaviour, stdout
    # every check of the contract is there, with a one-line reason and its figures
    groups = {"ecu_present", "bench_realtime", "response_latency", "processing_latency",
              "timeout_independent.EST_TIRE_FZ", "values.vx", "values.torque"}  # fmt: skip
    for o in OUTPUTS:
        groups |= {f"cycle_time.{o.name}", f"e2e_crc.{o.name}", f"e2e_counter.{o.name}"}
    for msg in ("EST_WHEEL_TORQUE", "EST_TIRE_FX", "EST_TIRE_FY", "EST_VEHICLE_SPEED"):
        groups |= {f"timeout_reaction.{msg}", f"recovery.{msg}"}
    assert groups <= set(checks), groups - set(checks)
    for name, c in checks.items():
        assert c["reason"].strip() and "\n" not in c["reason"], name
        assert FIGURES.get(c["name"].split(".", 1)[0], set()) <= set(c["measured"]), name
    # the timing checks: reported, judged by their own figures (not by this test)
    tol = report["settings"]["tolerances"]
    periods = session["timeline"]["periods"]
    for name, c in checks.items():
        if name.startswith(TIMING):
            enough = max(tol["latency"]["min_answered"], 1)
            if name.endswith("_latency") and c["measured"]["answered"] >= enough:
                assert set(c["measured"]) >= LATENCY_FIGURES, name
            assert c["passed"] == _timing_verdict(c, tol, periods), (name, c)
    # the exit status, the JSON and the JUnit file say the same
    assert rc == (1 if failed else 0), stdout
    assert set(failed) == {n for n, c in checks.items() if not c["passed"]}
    assert set(_failures(root)) == set(failed)
    assert root.get("failures") == str(len(failed)) and int(root.get("tests")) == len(checks)


@pytest.mark.slow
@pytest.mark.netns
@pytest.mark.parametrize(
    ("fault", "caught_by"),
    [
        ("wrong_period", "cycle_time."),
        ("bad_crc", "e2e_crc."),
        ("late", "processing_latency"),
        ("no_timeout", "timeout_reaction."),
    ],
)
def test_hil_check_catches_each_injected_fault_by_name(tmp_path, fault, caught_by):
    rc, stdout, report, root = _session(tmp_path, [*FAULTY, "--fault", fault])
    assert rc == 1, stdout
    failed = _failures(root)
    hits = {n: m for n, m in failed.items() if n.startswith(caught_by)}
    assert hits, f"{fault} not caught by {caught_by}: failures {failed}"
    assert all(m.strip() for m in hits.values())  # each failure has a one-line reason
    assert any(f.split(":", 1)[1].startswith(caught_by) for f in report["failed"])
    checks = {c["name"]: c for c in report["sessions"][0]["checks"]}
    injected = FAULTS[fault]
    if fault == "wrong_period":  # every output message: a 12 ms median (load only lengthens)
        for o in OUTPUTS:
            c = checks[f"cycle_time.{o.name}"]
            assert not c["passed"] and c["measured"]["median_ms"] > injected - 0.5, c
            assert "median interval" in c["reason"], c
    if fault == "late":  # no answer before the injected sleep, however the box ran
        c = checks["processing_latency"]
        assert c["measured"]["responses_ms"], c
        assert min(c["measured"]["responses_ms"]) >= injected, c
    if fault == "bad_crc":  # every output message gets bad frames
        assert len(hits) == len(OUTPUTS), hits

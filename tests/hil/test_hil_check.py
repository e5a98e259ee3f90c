"""``vecu hil-check`` against ``vecu ecu`` in its own process on udp_multicast (network namespace),
and against the deliberately faulty ECU (``tools.hil.faulty_ecu``): each fault is caught by name.

Both processes run with a SCHED_FIFO priority where the OS allows it (``chrt``), as a HIL rig
would: on a loaded 2-core box a normal-priority process can stall for tens of ms, which the
bench itself reports (check ``bench_realtime``) but which would make the verdicts noisy.
For the same reason the sessions use ``tests/data/hil/vm_tolerances.toml``: the default
contract with the longest allowed frame gap and the jitter limit relaxed for this VM.

These are the only tests that run the timing checks across processes, but the clean ECU's
session asserts only its behaviour checks: whether a timing check passes on this shared box
depends on its load as much as on the ECU (CI saw bench_realtime fail with 3 bench periods
skipped), and no rate, latency or jitter of it is a pass/fail. The faults' sessions assert
that timing fails where a fault makes the ECU slower or its period wrong (load cannot hide
that). The limits the checks hold the ECU to, and the margin each leaves over what the ECU
states or needs:
    cycle_time      median interval 10 +- 0.5 ms (the loop keeps absolute deadlines: its
                    median is 10.00 ms; the wrong_period fault runs at 12 ms, 4x the margin);
                    jitter p99 <= 6 ms and longest interval <= 100 ms (VM file: steal time
                    of 30-60 ms is seen on this box; a lost frame shows as 20 ms)
    response        slowest probe answer <= 14 ms: one cycle of phase wait (10 ms) plus
                    processing (~1 ms on this box) plus 3 ms
    processing      fastest probe answer <= 3.5 ms: ~1 ms processing and bus plus the 1 ms
                    sweep step; the late fault adds 6 ms
    timeout         invalid <= 50 ms after the last wheel-speed frame (the ECU states 40 ms:
                    one cycle of slack); valid again <= 150 ms (10 good cycles + E2E re-sync
                    + one cycle of phase slack)
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
import xml.etree.ElementTree as ET

import pytest

from tools.netns import NetNs, rt_prefix

GROUP = "239.74.163.11"
BUS = ["--interface", "udp_multicast", "--channel", GROUP]
VECU = [sys.executable, "-m", "tools.cli"]
FAULTY = [sys.executable, "-m", "tools.hil.faulty_ecu"]
# short sessions: wheel-speed gap at 1.5 s, probes after it, values scored before and after
# the shipped contract, with the two limits that measure this VM relaxed (see the file)
VM_TOLERANCES = os.path.join(os.path.dirname(__file__), "..", "data", "hil", "vm_tolerances.toml")
HIL = [
    "hil-check",
    *BUS,
    "--model",
    "twotrack",
    "--duration",
    "5",
    "--gap-at",
    "1.5",
    "--wait",
    "60",
    "--tolerances",
    VM_TOLERANCES,
]
ENV = {**os.environ, "PYTHONUNBUFFERED": "1"}
# the checks that judge timing (of the ECU and of the bench on this shared box)
TIMING = ("bench_realtime", "cycle_time.", "response_latency", "processing_latency")


def _start(cmd: list[str]) -> tuple[subprocess.Popen, list[str]]:
    proc = subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=ENV
    )
    lines: list[str] = []

    def pump():
        for line in proc.stderr:
            lines.append(line)

    proc.pump = threading.Thread(target=pump, daemon=True)
    proc.pump.start()
    return proc, lines


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout=10)
    proc.pump.join(timeout=10)
    proc.stderr.close()


def _session(tmp_path, ecu_cmd: list[str]) -> tuple[subprocess.CompletedProcess, dict, ET.Element]:
    with NetNs() as ns:
        if not ns.ok:
            pytest.skip(f"no network namespace for the udp_multicast test: {ns.why}")
        ecu, ecu_err = _start([*ns.prefix(), *rt_prefix(20), *ecu_cmd, *BUS, "--duration", "60"])
        try:
            junit, js = tmp_path / "hil.xml", tmp_path / "hil.json"
            res = subprocess.run(
                [
                    *ns.prefix(),
                    *rt_prefix(10),
                    *VECU,
                    *HIL,
                    "--junit",
                    str(junit),
                    "--json",
                    str(js),
                ],
                capture_output=True,
                text=True,
                timeout=150,
                env=ENV,
            )
            time.sleep(0.1)
            assert ecu.poll() is None, "".join(ecu_err)[-2000:]
        finally:
            _stop(ecu)
    assert res.returncode in (0, 1), res.stderr
    return res, json.loads(js.read_text()), ET.parse(junit).getroot()


def _failures(root: ET.Element) -> dict[str, str]:
    return {
        case.get("name"): case.find("failure").get("message")
        for case in root.iter("testcase")
        if case.find("failure") is not None
    }


@pytest.mark.slow
@pytest.mark.netns
def test_hil_check_passes_against_vecu_ecu_in_its_own_process(tmp_path):
    res, report, root = _session(tmp_path, [*VECU, "ecu"])
    # every behaviour check must pass; the timing checks are judged and reported, but this
    # shared box's load decides them as much as the ECU does (a skipped bench period, a
    # stall): not a pass/fail of the suite (CI saw bench_realtime fail with 3 periods skipped)
    failed = [f.split(":", 1)[1] for f in report["failed"]]
    behaviour = [f for f in failed if not f.startswith(TIMING)]
    assert not behaviour, res.stdout
    assert res.returncode == (1 if failed else 0), res.stdout
    names = [c["name"] for c in report["sessions"][0]["checks"]]
    for group in (
        "cycle_time.EST_WHEEL_TORQUE",
        "e2e_crc.ECU_STATUS",
        "e2e_counter.EST_TIRE_FX",
        "response_latency",
        "processing_latency",
        "timeout_reaction.EST_VEHICLE_SPEED",
        "recovery.EST_TIRE_FY",
        "timeout_independent.EST_TIRE_FZ",
        "values.vx",
        "values.torque",
    ):
        assert group in names
    assert root.get("failures") == str(len(failed)) and int(root.get("tests")) == len(names)
    lat = next(c for c in report["sessions"][0]["checks"] if c["name"] == "processing_latency")
    assert lat["measured"]["answered"] >= 6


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
    res, report, root = _session(tmp_path, [*FAULTY, "--fault", fault])
    assert res.returncode == 1, res.stdout
    failed = _failures(root)
    hits = {n: m for n, m in failed.items() if n.startswith(caught_by)}
    assert hits, f"{fault} not caught by {caught_by}: failures {failed}"
    assert all(m.strip() for m in hits.values())  # each failure has a one-line reason
    assert any(f.split(":", 1)[1].startswith(caught_by) for f in report["failed"])

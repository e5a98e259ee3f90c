"""Fast parts of ``vecu hil-check``: tolerances file, reports, option errors, the fault double,
and the checks themselves on synthetic recordings (frames at exact arrival times, encoded by
the plant's encoder): the timing checks pass on the contract's timing and fail off it, which
the in-process tests (threads, real clocks) cannot show without asserting timing."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from tests.hil.faulty_ecu import FaultyEcu
from vecu import dbc
from vecu.common.errors import ConfigError
from vecu.plant.contract.encoder import Encoder
from vecu.tools.cli import main
from vecu.tools.hil import report, tolerances
from vecu.tools.hil.checks import (
    DEPENDENT,
    INDEPENDENT,
    CheckResult,
    Decoded,
    check_cycle_time,
    check_e2e,
    check_latency,
    check_timeout,
)
from vecu.tools.hil.contract import OutputContract
from vecu.tools.hil.rig import N_PROBES, STATUS_MESSAGE, Recording, Timeline


def test_shipped_tolerances_load_and_a_user_file_overrides_single_keys(tmp_path):
    base = tolerances.load()
    assert base.timeout["detect_ms"] == 50.0 and base.quantities["vx"]["max_abs"] > 0
    f = tmp_path / "t.toml"
    f.write_text("[timeout]\ndetect_ms = 45\n[values.fx]\nrms = 100\n")
    tol = tolerances.load(f)
    assert tol.timeout["detect_ms"] == 45.0 and tol.timeout["recover_ms"] == 150.0
    assert tol.quantities["fx"] == {"max_abs": base.quantities["fx"]["max_abs"], "rms": 100.0}


@pytest.mark.parametrize(
    "text",
    [
        "[timeout]\ndetect = 4\n",
        "[bogus]\nx = 1\n",
        "[latency]\nresponse_max_ms = -1\n",
        "[values.vx]\nmean = 1\n",
        "not toml [",
    ],
)
def test_bad_tolerances_are_one_config_error(tmp_path, text):
    f = tmp_path / "t.toml"
    f.write_text(text)
    with pytest.raises(ConfigError) as exc:
        tolerances.load(f)
    assert "\n" not in str(exc.value)


def test_junit_has_one_testcase_per_check_and_failures_carry_the_reason(tmp_path):
    res = [
        CheckResult("cycle_time.ECU_STATUS", True, "median 10.00 ms"),
        CheckResult("e2e_crc.ECU_STATUS", False, "3 of 500 frames fail the CRC"),
    ]
    path = tmp_path / "r.xml"
    report.write_junit(path, [("paper", res, 1.0, {}, {})], {"model": "twotrack"})
    root = ET.parse(path).getroot()
    cases = list(root.iter("testcase"))
    assert [c.get("name") for c in cases] == ["cycle_time.ECU_STATUS", "e2e_crc.ECU_STATUS"]
    assert cases[1].find("failure").get("message") == "3 of 500 frames fail the CRC"
    assert root.get("failures") == "1"
    d = report.report_dict([("paper", res, 1.0, {}, {})], {"x": float("nan")})
    assert d["failed"] == ["paper:e2e_crc.ECU_STATUS"] and d["settings"]["x"] is None


def test_timeline_puts_probes_after_the_gap_and_sweeps_the_cycle():
    tl = Timeline.build(5.0, 1.5, 0.5)
    assert (tl.gap_start, tl.gap_end) == (150, 200)
    assert len(tl.probe_periods) == N_PROBES and tl.probe_periods[0] > tl.gap_end
    assert sorted(o // 1_000_000 for o in tl.probe_offsets_ns) == list(range(10))


def test_hil_check_option_errors_exit_2(capsys):
    assert main(["hil-check", "--duration", "4", "--gap-at", "4"]) == 2
    assert "must end before" in capsys.readouterr().err


def test_faulty_ecu_injects_only_its_fault():
    ok = FaultyEcu(None, "wrong_period")
    assert ok.period_ns == 12_000_000
    nt = FaultyEcu(None, "no_timeout")
    assert nt.cfg[0] == 1e9  # G_TIMEOUT_CYCLES
    with pytest.raises(ValueError):
        FaultyEcu(None, "bogus")


# --- the checks on synthetic recordings: frames at exact times, no clock, no thread ---------
def _recording(frames: list[tuple[int, int, bytes]], probes: list[int] = ()):
    """A Recording of (arrival [ns], frame ID, payload) as if received by the bench."""
    rec = Recording(Timeline.build(5.0, 1.5, 0.5), start_ns=0)
    rec.rx_t = [t for t, _, _ in frames]
    rec.rx_bus_ts = [float("nan")] * len(frames)  # no bus stamps: the arrival times as given
    rec.rx_id = [fid for _, fid, _ in frames]
    rec.rx_data = [d for _, _, d in frames]
    rec.end_ns = max(rec.rx_t) + 1
    rec.probe_ns = list(probes)
    rec.ecu_seen = True
    return rec


def _status_frames(times_ns, imu_valid=lambda t: 1.0, damage=lambda j, d: d):
    """ECU_STATUS frames as the ECU would send them, encoded by the plant's encoder."""
    enc = Encoder.from_dbc(dbc.path(dbc.OUTPUTS))
    mi = enc.message_index(STATUS_MESSAGE)
    out = []
    for j, t in enumerate(times_ns):
        enc.values[enc.signal_slot(STATUS_MESSAGE, "INPUT_VALID_IMU")] = imu_valid(t)
        out.append((t, enc.frame_id[mi], damage(j, bytes(enc.encode(mi)))))
    return out


def _check(fn, rec, with_rec: bool = False):
    """Results of one check function on ``rec`` with the shipped tolerances, by name."""
    dec = Decoded(rec, OutputContract.from_dbc(dbc.path(dbc.OUTPUTS)))
    res = fn(rec, dec, tolerances.load()) if with_rec else fn(dec, tolerances.load())
    return {r.name: r for r in res}


MS = 1_000_000


@pytest.mark.parametrize(
    ("interval_ms", "gap_at", "passed", "why"),
    [(10, None, True, "median 10.00 ms"), (12, None, False, "median interval 12.00 ms"),
     (10, 50, False, "longest interval 40.0 ms")],
)  # fmt: skip
def test_cycle_time_check_on_exact_times(interval_ms, gap_at, passed, why):
    times = [k * interval_ms * MS for k in range(200)]
    if gap_at is not None:  # three frames missing: one interval of 40 ms
        times = times[:gap_at] + times[gap_at + 3 :]
    res = _check(check_cycle_time, _recording(_status_frames(times)))
    r = res[f"cycle_time.{STATUS_MESSAGE}"]
    assert r.passed is passed and why in r.reason, r.reason


@pytest.mark.parametrize(
    ("answer_ms", "passed"),  # the ECU's answer comes this long after each probe
    [(1.0, {"response_latency": True, "processing_latency": True}),
     (7.0, {"response_latency": True, "processing_latency": False}),
     (15.0, {"response_latency": False, "processing_latency": False})],
)  # fmt: skip
def test_latency_checks_on_exact_times(answer_ms, passed):
    probes = [(300 + 50 * j) * MS + 500_000 for j in range(10)]
    answers = {p + round(answer_ms * MS) for p in probes}
    times = sorted({k * 10 * MS for k in range(100)} | answers)
    frames = _status_frames(times, imu_valid=lambda t: 0.0 if t in answers else 1.0)
    res = _check(check_latency, _recording(frames, probes), with_rec=True)
    assert {n: r.passed for n, r in res.items()} == passed, {n: r.reason for n, r in res.items()}
    assert res["processing_latency"].measured["min_ms"] == pytest.approx(answer_ms)


def _flip_crc(j, d):
    return bytes([d[0] ^ 0xFF]) + d[1:] if j == 40 else d


def test_e2e_checks_on_a_recorded_sequence():
    times = [k * 10 * MS for k in range(100)]
    res = _check(check_e2e, _recording(_status_frames(times)))
    assert res[f"e2e_crc.{STATUS_MESSAGE}"].passed and res[f"e2e_counter.{STATUS_MESSAGE}"].passed
    r = _check(check_e2e, _recording(_status_frames(times, damage=_flip_crc)))
    r = r[f"e2e_crc.{STATUS_MESSAGE}"]
    assert not r.passed and "1 of 100 frames fail the CRC (first at frame 40)" in r.reason
    lost2 = _status_frames(times)[:50] + _status_frames(times)[52:]  # two frames lost
    r = _check(check_e2e, _recording(lost2))[f"e2e_counter.{STATUS_MESSAGE}"]
    assert r.passed and r.measured["lost"] == 2
    frames = _status_frames(times)
    repeated = [*frames[:50], frames[49], *frames[50:]]
    r = _check(check_e2e, _recording(repeated))[f"e2e_counter.{STATUS_MESSAGE}"]
    assert not r.passed and r.measured["sequence_errors"] == 1
    jump = frames[:50] + frames[54:]  # four lost: the counter jumps
    r = _check(check_e2e, _recording(jump))[f"e2e_counter.{STATUS_MESSAGE}"]
    assert not r.passed and r.measured["sequence_errors"] == 1


def _outage_recording(bad_ms=(), stall_ms=None, quiet_ms=None):
    """Every dependent and independent message each 10 ms from 0 to 3 s; the wheel speeds
    stopped from 1.0 s to 1.3 s (the dependent estimates invalid from 1.05 s, valid again from
    1.4 s), invalid again over ``bad_ms`` [ms]; the bench's input sends each 10 ms but for
    ``stall_ms`` (start, end) [ms]; the ECU sends nothing over ``quiet_ms`` (start, end)."""
    enc = Encoder.from_dbc(dbc.path(dbc.OUTPUTS))
    frames = []
    for k in range(300):
        t = k * 10 * MS
        bad = 1050 <= k * 10 < 1400 or any(a <= k * 10 < b for a, b in bad_ms)
        if quiet_ms is not None and quiet_ms[0] < k * 10 < quiet_ms[1]:
            continue
        for name in (*DEPENDENT, *INDEPENDENT):
            mi = enc.message_index(name)
            for slot in enc.message_slots(mi):
                enc.values[slot] = float("nan") if bad and name in DEPENDENT else 0.0
            frames.append((t + 100_000, enc.frame_id[mi], bytes(enc.encode(mi))))
    rec = _recording(frames)
    sends = np.arange(300) * 10 * MS
    if stall_ms is not None:
        cut = (sends > stall_ms[0] * MS) & (sends < stall_ms[1] * MS)
        sends[cut] = stall_ms[0] * MS  # nothing sent: the last send carried on
    rec.last_input_ns = sends
    rec.ws_last_before_gap_ns, rec.ws_first_after_gap_ns = 1000 * MS, 1300 * MS
    return rec


@pytest.mark.parametrize(
    ("bad_ms", "stall_ms", "quiet_ms", "passed", "why"),
    [((), None, None, True, "valid again 100 ms"),
     (((2000, 2040),), None, None, False, "invalid again in 4 frames"),
     (((2000, 2040),), (1950, 2000), None, True, "not judged after a stall at +650 ms"),
     (((2000, 2040),), None, (1950, 2000), True, "not judged after a stall at +650 ms"),
     (((1800, 1820), (2000, 2040)), (1950, 2000), None, False, "invalid again in 2 frames")],
)  # fmt: skip
def test_recovery_is_judged_up_to_a_stall_of_either_side(bad_ms, stall_ms, quiet_ms, passed, why):
    """Invalid again after the wheel speeds came back is a failed recovery, unless the bench's
    sends or the ECU stalled first (a new outage for the ECU: seen in the in-process rig under
    load, "invalid again in 4 frames")."""
    rec = _outage_recording(bad_ms, stall_ms, quiet_ms)
    res = _check(check_timeout, rec, with_rec=True)
    for name in DEPENDENT:
        r = res[f"recovery.{name}"]
        assert r.passed is passed and why in r.reason, (name, r.reason)
    assert all(res[f"timeout_independent.{n}"].passed for n in INDEPENDENT)

"""The integrity bench's pure parts (``tools.bench.integrity``, ``tools.bench.valid_metrics``)
on synthetic run results: detection time and blame, figures over VALID samples only, the
verdicts against the fault-free run and the goal, the per-(fault, mode) table and the README
block between its markers. No plant, no ECU."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from vecu.ecu.runtime.iomap import N_QUALITY, QUALITY_ORDER
from vecu.plant.sensors.faults import catalogue
from vecu.tools.bench import integrity as ib
from vecu.tools.bench import integrity_tables as it
from vecu.tools.bench import integrity_verdict as iv
from vecu.tools.bench.valid_metrics import (
    GROUPS,
    KEYS,
    availability,
    detection,
    not_valid_share,
    valid_metrics,
)
from vecu.tools.rig.embedded import DIAG_NAMES
from vecu.tools.rig.metrics import GOALS

DT = 0.01  # [s] one ECU cycle


def _times(n: int) -> np.ndarray:
    return np.arange(n) * 10_000_000 * 1e-9  # as the runner stamps them (k * 10 ms in ns)


def _diag(n: int, **set_from: float) -> np.ndarray:
    d = np.zeros((n, len(DIAG_NAMES)), np.int8)
    t = _times(n)
    for name, t0 in set_from.items():
        d[t >= t0 - 1e-9, DIAG_NAMES.index(name)] = 2
    return d


def test_detection_is_the_first_flag_at_or_after_the_onset():
    n = 500
    t = _times(n)
    sf = np.zeros(n, np.int8)
    sf[(t >= 0.5) & (t < 0.6)] = 1  # a flag before the onset is not the detection
    sf[t >= 2.37 - 1e-9] = 1
    got = detection(t, sf, _diag(n, WS_FAULT_RR=2.4, GYRO_FAULT=3.6), 2.0, ("WS_FAULT_RR",))
    assert got["detect_s"] == pytest.approx(0.37, abs=1e-9)
    # GYRO_FAULT rises 1.23 s after the detection: outside the blame window
    assert got["blamed"] == ["WS_FAULT_RR"] and got["blame_right"] is True
    assert got["blamed_other"] == []


def test_detection_blames_wrong_and_never():
    n = 400
    t = _times(n)
    sf = (t >= 2.0 - 1e-9).astype(np.int8)  # flagged at the onset itself: 0 s
    got = detection(t, sf, _diag(n, STEER_FAULT=2.5), 2.0, ("WS_FAULT_RR",))
    assert got["detect_s"] == pytest.approx(0.0, abs=1e-9)
    assert got["blame_right"] is False and got["blamed_other"] == ["STEER_FAULT"]
    none = detection(t, np.zeros(n, np.int8), _diag(n), 2.0, ("WS_FAULT_RR",))
    assert none["detect_s"] is None and none["blame_right"] is None


def test_every_catalogue_case_has_expected_reasons_in_ecu_diag():
    for name, faults in catalogue().items():
        exp = iv.expected_reasons(faults)
        assert exp and set(exp) <= set(DIAG_NAMES), name
    cat = catalogue()
    assert iv.expected_reasons(cat["wheel_scale_RR_3pct"]) == ("WS_FAULT_RR",)
    assert iv.expected_reasons(cat["wheel_swap_FL_RL"]) == ("WS_FAULT_FL", "WS_FAULT_RL")
    assert iv.expected_reasons(cat["delay_sas_1"]) == ("STEER_FAULT",)
    assert "GYRO_FAULT" in iv.expected_reasons(cat["gyro_stuck"])
    assert "AY_OFFSET_RANGE" in iv.expected_reasons(cat["ay_offset_1"])
    assert "AX_OFFSET_RANGE" not in iv.expected_reasons(cat["ay_sign"])


def _result(n: int, est: dict, truth: dict, quality: np.ndarray) -> SimpleNamespace:
    return SimpleNamespace(t=_times(n), est=est, truth=truth, quality=quality,
                           sensor_fault=np.zeros(n, np.int8))  # fmt: skip


def test_valid_metrics_score_only_valid_samples_and_rereference_the_yaw():
    n = 100
    truth = {k: np.zeros(n) for k in KEYS}
    est = {k: np.zeros(n) for k in KEYS}
    q = np.zeros((n, N_QUALITY), np.int8)
    j_vx, j_yaw = QUALITY_ORDER.index("VX"), QUALITY_ORDER.index("YAW_ANGLE")
    est["vx"][10] = 5.0  # a wrong value sent DEGRADED: not scored
    q[10, j_vx] = 1
    est["vx"][20] = 0.02  # a small error sent VALID: the figure
    est["yaw"][:] = 1.0  # an offset from the start (an open-loop integral's start) ...
    est["yaw"][60:] = 1.0 + math.radians(0.2)  # ... and 0.2 deg gained later
    q[:30, j_yaw] = 2  # the yaw angle VALID from cycle 30 on only
    est["yaw"][:30] = np.nan
    m = valid_metrics(_result(n, est, truth, q))
    assert m["vx_max_abs_err"] == pytest.approx(0.02)
    assert m["yaw_max_abs_err_deg"] == pytest.approx(0.2)
    q[10, j_vx] = 0  # sent VALID: now it counts
    assert valid_metrics(_result(n, est, truth, q))["vx_max_abs_err"] == pytest.approx(5.0)


def test_availability_and_not_valid_share():
    n = 400
    q = np.zeros((n, N_QUALITY), np.int8)
    t = _times(n)
    q[:50, :] = 1  # start-up: not counted as a false alarm
    q[(t >= 3.0 - 1e-9), QUALITY_ORDER.index("T_RR")] = 2  # 1 s of the last 2: one wheel of 4
    q[300:310, QUALITY_ORDER.index("VX")] = 1
    res = _result(n, {}, {}, q)
    av = availability(res, 2.0 - 1e-6)
    assert set(av) == set(GROUPS)
    assert av["T"] == pytest.approx(1 - 0.25 * 100 / 200) and av["FX"] == 1.0
    nv = not_valid_share(res)
    assert nv["vx"] == pytest.approx(10 / 350) and nv["fz_FL"] == 0.0
    assert nv["torque_RR"] == pytest.approx(100 / 350)


@pytest.mark.parametrize(
    ("faulty", "free", "want"),
    [(0.14, 0.1, "OK"), (0.16, 0.1, "MISS"), (0.05, 0.01, "OK"), (None, 0.1, "-"),
     (0.5, None, "MISS"), (0.01, None, "OK")],
)  # fmt: skip
def test_verdict_is_ok_within_tolerance_or_goal(faulty, free, want):
    assert GOALS["vy_max_abs_err"] == 0.10  # 0.05 is under the goal, 0.16 and 0.5 above it
    assert iv.verdict("vy_max_abs_err", faulty, free) == want


def test_ratio_and_compare():
    assert iv.ratio(3.0, 2.0) == 1.5 and iv.ratio(None, 1.0) is None
    assert iv.ratio(0.0, 0.0) == 1.0 and math.isinf(iv.ratio(1.0, 0.0))
    row = {"valid": {"vy_max_abs_err": 0.3, "vx_max_abs_err": 0.01}}
    ref = {"valid": {"vy_max_abs_err": 0.1, "vx_max_abs_err": 0.01}}
    got = iv.compare(row, ref)
    assert got["misses"] == ["vy_max_abs_err"] and got["ratio"]["vy_max_abs_err"] == pytest.approx(
        3.0
    )
    assert got["verdict"]["yaw_max_abs_err_deg"] == "-"


def _row(fault, scenario, vehicle, mode, detect=None, right=None, ratios=None, misses=()):
    ratios = {k: 1.0 for k, _ in iv.FIGURES} | (ratios or {})
    return {"fault": fault, "scenario": scenario, "vehicle": vehicle, "mode": mode,
            "detect_s": detect, "blame_right": right, "blamed": [], "ratio": ratios,
            "misses": list(misses), "availability": {"VX": 1.0}, "error": None,
            "false_alarm_share": 0.0, "not_valid_share": {"vx": 0.0}}  # fmt: skip


def _synthetic() -> dict:
    rows = [
        _row("none", "a", 1, "ekf"),
        _row("none", "b", 1, "ekf") | {"false_alarm_share": 2e-3, "not_valid_share": {"vy": 0.1}},
        _row("gyro_stuck", "a", 1, "ekf", 0.3, True, {"yaw_max_abs_err_deg": 4.0},
             ["yaw_max_abs_err_deg"]),
        _row("gyro_stuck", "b", 1, "ekf", 0.8, False, {"yaw_max_abs_err_deg": 2.0}),
        _row("steer_sign", "a", 1, "ekf"),
        _row("steer_sign", "b", 1, "ekf", 0.1, True),
    ]  # fmt: skip
    settings = {"faults": ["gyro_stuck", "steer_sign"], "modes": ["ekf", "paper"],
                "scenarios": ["a", "b"], "vehicles": [1], "seed": 0, "commit": "abc",
                "dirty": False}  # fmt: skip
    return {"settings": settings, "rows": rows}


def test_summary_table_is_worst_over_cells_per_fault_and_mode():
    lines = it.summary_table(_synthetic()).splitlines()
    assert len(lines) == 2 + 2  # header, rule, one row per (fault, mode) that ran
    cells = {ln.split(" | ")[0].strip("| "): ln.strip("|").split("|") for ln in lines[2:]}
    gs = [c.strip() for c in cells["gyro_stuck"]]
    yaw = 5 + [k for k, _ in iv.FIGURES].index("yaw_max_abs_err_deg")
    assert gs[1:5] == ["ekf", "2/2", "0.80", "1/2"]
    assert gs[yaw] == "**4.00**" and gs[-1] == "yaw 1/2"
    ss = [c.strip() for c in cells["steer_sign"]]
    assert ss[2:5] == ["1/2", "0.10", "1/1"] and ss[-1] == "-"
    ref = it.reference_table(_synthetic()).splitlines()
    assert "| ekf | 2 | 2.0e-03 | 1.0e-01 (vy) |" in ref
    assert "| paper |" not in "".join(ref)  # no fault-free run of that mode: no row
    quiet = _synthetic()
    quiet["rows"] = [_row("none", "a", 1, "ekf")]
    assert it.reference_table(quiet).splitlines()[-1] == "| ekf | 1 | 0 | 0 |"


def test_readme_block_is_replaced_between_the_markers(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text(f"# top\n\nbefore\n{it.BEGIN}\nold table\n{it.END}\nafter\n")
    result = _synthetic()
    it.update_readme(readme, result)
    text = readme.read_text()
    assert text.startswith("# top\n\nbefore\n") and text.endswith(f"{it.END}\nafter\n")
    assert "old table" not in text and it.summary_table(result) in text
    block = it.BEGIN + text.split(it.BEGIN, 1)[1].split(it.END, 1)[0] + it.END
    assert block == it.render_readme(result)
    it.update_readme(readme, result)  # again: the same text, nothing doubled
    assert readme.read_text() == text
    readme.write_text("no markers\n")
    with pytest.raises(ValueError, match="integrity:begin"):
        it.update_readme(readme, result)


def test_main_refuses_bad_options_before_any_run(tmp_path, monkeypatch, capsys):
    def no_run(*a, **k):
        raise AssertionError("the bench started")

    monkeypatch.setattr(ib, "run", no_run)
    (tmp_path / "R.md").write_text("no markers\n")
    out = str(tmp_path / "o.json")
    for argv, needle in (
        ([out, "--faults", "gyro_stuck,nope"], "nope not in the catalogue"),
        ([out, "--readme", str(tmp_path / "R.md")], "integrity:begin"),
        ([out, "--duration", "-1"], "--duration"),
    ):
        assert ib.main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and needle in err[0], err

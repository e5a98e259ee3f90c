"""tools.rig.metrics.paper_metrics on hand-made series with known errors (SPEC section 5)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vecu.tools.rig.metrics import (
    FORCE_FLOOR,
    GOALS,
    PAPER_FIGURES,
    STUDY_FIGURES,
    compare,
    paper_metrics,
)

WHEELS = ("FL", "FR", "RL", "RR")


def _series():
    t = np.linspace(0.0, 1.0, 101)
    truth = {"vx": 20 + t, "vy": 0.1 * t, "yaw": 0.2 * t, "sideslip": 0.01 * t}
    est = {"vx": truth["vx"] + 0.05, "vy": truth["vy"] - 0.2, "yaw": truth["yaw"] + 0.01}
    est["sideslip"] = truth["sideslip"]
    for k, w in enumerate(WHEELS):
        truth[f"fx_{w}"] = -1000.0 * t
        est[f"fx_{w}"] = truth[f"fx_{w}"] + 10.0 * (k + 1)
        truth[f"fy_{w}"] = 2000.0 * np.ones_like(t)
        est[f"fy_{w}"] = truth[f"fy_{w}"] * 1.05
        truth[f"fz_{w}"] = 3000.0 * np.ones_like(t)
        est[f"fz_{w}"] = truth[f"fz_{w}"] + 150.0
        truth[f"torque_{w}"] = np.zeros_like(t)
        est[f"torque_{w}"] = np.where(t < 0.5, 3.0, -3.0)
    return t, truth, est


def test_known_errors():
    t, truth, est = _series()
    m = paper_metrics(truth, est)
    assert m["vx_max_abs_err"] == pytest.approx(0.05)
    assert m["vy_max_abs_err"] == pytest.approx(0.2)
    assert m["yaw_max_abs_err_deg"] == pytest.approx(math.degrees(0.01))
    assert m["sideslip_max_abs_err_deg"] == 0.0
    # Fx: pooled over the wheels, only where |Fx| > 300 N (t > 0.3): RMS error / RMS truth
    above = 1000.0 * t > FORCE_FLOOR
    num = sum((10.0 * (k + 1)) ** 2 for k in range(4)) * above.sum()
    den = 4 * float(np.sum((1000.0 * t[above]) ** 2))
    assert m["fx_rel_rms_err"] == pytest.approx(math.sqrt(num / den))
    assert m["fx_max_abs_err_N"] == pytest.approx(40.0)
    # the peak figure stays, under its own name: max error / peak per wheel, worst wheel
    assert m["fx_peak_rel_err_FL"] == pytest.approx(0.01)
    assert m["fx_peak_rel_err"] == pytest.approx(0.04)
    assert m["fy_rel_rms_err"] == pytest.approx(0.05)
    assert m["fz_max_abs_err_daN"] == pytest.approx(15.0)
    assert m["torque_rms_err_RR"] == pytest.approx(3.0)
    assert m["torque_max_abs_err_FL"] == pytest.approx(3.0)
    assert "yaw_rate_max_abs_err" not in m  # missing keys are skipped
    assert "fx_rel_err" not in m  # the old peak metric under an ambiguous name is gone


def test_a_wheel_in_the_air_carries_no_load():
    """The plant's tire spring goes into tension with a wheel in the air (negative Fz); the
    road carries 0 there, and 0 is the right estimate."""
    t, truth, est = _series()
    lift = (t > 0.4) & (t < 0.6)
    truth["fz_FR"] = np.where(lift, -190.0, 3000.0)
    est["fz_FR"] = np.where(lift, 0.0, 3000.0)
    for w in ("FL", "RL", "RR"):
        est[f"fz_{w}"] = truth[f"fz_{w}"]
    m = paper_metrics(truth, est)
    assert m["fz_max_abs_err_daN_FR"] == 0.0 and m["fz_max_abs_err_daN"] == 0.0
    est["fz_FR"] = np.where(lift, 100.0, 3000.0)  # 100 N where the road carries none
    assert paper_metrics(truth, est)["fz_max_abs_err_daN"] == pytest.approx(10.0)


def test_a_run_below_the_force_floor_reports_the_error_in_newton():
    t, truth, est = _series()
    for w in WHEELS:  # a peak of 14 N: a relative figure would only measure noise
        truth[f"fx_{w}"] = 14.0 * t
        est[f"fx_{w}"] = truth[f"fx_{w}"] + 12.0
    m = paper_metrics(truth, est)
    assert "fx_rel_rms_err" not in m
    assert m["fx_max_abs_err_N"] == pytest.approx(12.0)
    assert m["fy_rel_rms_err"] == pytest.approx(0.05)


def test_one_spike_does_not_decide_the_relative_error():
    _t, truth, est = _series()
    for w in WHEELS:
        est[f"fy_{w}"] = truth[f"fy_{w}"].copy()
    est["fy_FL"][50] += 1000.0  # one sample 1 kN off, of 404
    m = paper_metrics(truth, est)
    assert m["fy_rel_rms_err"] == pytest.approx(math.sqrt(1000.0**2 / (404 * 2000.0**2)))
    assert m["fy_peak_rel_err"] == pytest.approx(0.5)


def test_figures_compare():
    _t, truth, est = _series()
    m = paper_metrics(truth, est)
    rows = {k: met for k, _v, _f, met in compare(m)}
    assert set(rows) == set(PAPER_FIGURES)
    assert rows["vx_max_abs_err"] and not rows["vy_max_abs_err"]
    assert set(GOALS) >= set(PAPER_FIGURES) - {"fx_rel_rms_err"} and "torque_rms_err" in GOALS
    assert STUDY_FIGURES["fz_max_abs_err_daN"] == 25.0 and GOALS["fz_max_abs_err_daN"] == 17.0


def test_shape_mismatch_is_an_error():
    with pytest.raises(ValueError, match="vx"):
        paper_metrics({"vx": np.zeros(3)}, {"vx": np.zeros(4)})


def test_estimates_sent_invalid_are_not_scored():
    _t, truth, est = _series()
    ref = paper_metrics(truth, est)
    est["fy_FL"] = est["fy_FL"].copy()
    est["fy_FL"][10:12] = np.nan  # two cycles sent INVALID by the integrity monitor
    m = paper_metrics(truth, est)
    assert m["fy_rel_rms_err"] == pytest.approx(ref["fy_rel_rms_err"])
    assert all(np.isfinite(v) for v in m.values())

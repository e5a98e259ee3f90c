"""tools.metrics.paper_metrics on hand-made series with known errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tools.metrics import PAPER_TARGETS, compare_to_targets, paper_metrics

WHEELS = ("FL", "FR", "RL", "RR")


def test_known_errors():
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
    m = paper_metrics(truth, est)
    assert m["vx_max_abs_err"] == pytest.approx(0.05)
    assert m["vy_max_abs_err"] == pytest.approx(0.2)
    assert m["yaw_max_abs_err_deg"] == pytest.approx(math.degrees(0.01))
    assert m["sideslip_max_abs_err_deg"] == 0.0
    assert m["fx_rel_err_FL"] == pytest.approx(0.01)
    assert m["fx_rel_err"] == pytest.approx(0.04)
    assert m["fy_rel_err"] == pytest.approx(0.05)
    assert m["fy_rel_rms_err"] == pytest.approx(0.05)
    assert m["fx_rel_rms_err_RR"] == pytest.approx(0.04)
    assert m["fz_max_abs_err_daN"] == pytest.approx(15.0)
    assert m["torque_rms_err_RR"] == pytest.approx(3.0)
    assert m["torque_max_abs_err_FL"] == pytest.approx(3.0)
    assert "yaw_rate_max_abs_err" not in m  # missing keys are skipped
    rows = {k: met for k, _v, _t, met in compare_to_targets(m)}
    assert set(rows) == set(PAPER_TARGETS)
    assert rows["vx_max_abs_err"] and not rows["vy_max_abs_err"] and not rows["fx_rel_err"]


def test_shape_mismatch_is_an_error():
    with pytest.raises(ValueError, match="vx"):
        paper_metrics({"vx": np.zeros(3)}, {"vx": np.zeros(4)})

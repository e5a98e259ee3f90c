"""``RunResult.quality``, ``sensor_fault`` and ``diag``: the codes the ECU sent in each cycle,
aligned with ``est`` (an estimate sent INVALID is NaN in ``est`` in the same row), on a short
two-track run with a wheel 10 % fast from 0.5 s (``catalogue:wheel_scale_RR_10pct@0.5``)."""

from __future__ import annotations

import numpy as np
import pytest

from vecu.ecu.runtime.iomap import N_QUALITY, QUALITY_ORDER
from vecu.ecu.runtime.quality import Q_INVALID, Q_VALID
from vecu.tools.bench.valid_metrics import KEYS
from vecu.tools.cli.plantopts import sensor_config
from vecu.tools.rig.embedded import DIAG_NAMES, EmbeddedRun


@pytest.fixture(scope="module")
def res():
    cfg = sensor_config("catalogue:wheel_scale_RR_10pct@0.5")
    return EmbeddedRun(model="twotrack", sensors=cfg, duration=1.5, bus="lockstep").run()


def test_codes_are_int8_and_aligned_with_the_estimates(res):
    m = res.t.size
    assert res.quality.shape == (m, N_QUALITY) and res.quality.dtype == np.int8
    assert res.sensor_fault.shape == (m,) and res.sensor_fault.dtype == np.int8
    assert res.diag.shape == (m, len(DIAG_NAMES)) and res.diag.dtype == np.int8
    assert set(np.unique(res.quality)) <= {0, 1, 2}
    for j, key in enumerate(KEYS):
        invalid = res.quality[:, j] == Q_INVALID
        assert np.all(np.isnan(res.est[key][invalid])), key
        assert np.all(np.isfinite(res.est[key][res.quality[:, j] == Q_VALID])), key


def test_the_fault_shows_in_the_codes_after_its_onset(res):
    before, after = res.t < 0.5 - 1e-9, res.t >= 0.5 - 1e-9
    ws_rr = res.diag[:, DIAG_NAMES.index("WS_FAULT_RR")]
    assert not ws_rr[before].any() and ws_rr[after].any()
    assert not res.sensor_fault[before].any() and res.sensor_fault[after].any()
    t_rr = res.quality[:, QUALITY_ORDER.index("T_RR")]
    assert (t_rr[after] == Q_INVALID).any()

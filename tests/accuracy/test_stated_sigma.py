"""The ekf's stated 1-sigma covers about 68 % of its errors on runs no fit has seen (issue 21
part 3, issue 24 part 5): multi-body plant, realistic sensors, the TEST scenarios on vehicles
1 and 2, the cycles sent valid, each class of estimate pooled over the runs.

The constants of ``ecu.observer.sigma`` were fitted on TRAINING (``tools.bench.
sigma_calibration --fit``); the band here is issue 24's, 60-80 % (that bench's test-set figures:
0.63-0.74 per class, 0.60-0.74 per estimate; each estimate is held at 0.58 at least, room for a
change of the filter's arithmetic), and it excludes the raw covariance: sqrt(P) covers 0.80-1.00
of the same errors, so a calibration dropped (A = 1) or a slot read from the wrong estimate
fails. What ``vecu run`` writes (estimates.csv's sigma_* columns) is the same sigma.
"""

from __future__ import annotations

import csv

import numpy as np
import pytest

from vecu.ecu.observer import sigma as sg
from vecu.tools.bench import sigma_calibration as bench
from vecu.tools.cli import main
from vecu.tools.identify.sets import TEST

LOW, HIGH = 0.60, 0.80  # [-] share of |error| <= sigma per class, TEST set
LOW_ESTIMATE = 0.58  # [-] the same, each estimate on its own


@pytest.fixture(scope="module")
def test_set():
    return bench.collect(TEST, (1, 2))


def test_stated_sigma_covers_about_68_percent_on_the_test_set(test_set):
    got = bench.score(bench.by_class(test_set))
    out = {c: round(r["within_1_sigma"], 3) for c, r in got.items()}
    print(out)
    assert set(out) == set(sg.CONSTANTS)
    bad = {c: v for c, v in out.items() if not LOW <= v <= HIGH}
    assert not bad, f"stated 1-sigma coverage outside [{LOW}, {HIGH}]: {bad}"
    # within 2 sigma (a normal's 95 %): measured 0.80-0.93, the tails heavier than a normal's
    two = {c: round(r["within_2_sigma"], 3) for c, r in got.items()}
    assert min(two.values()) >= 0.75, two
    each = {k: round(r["within_1_sigma"], 3) for k, r in bench.score(test_set).items()}
    bad = {k: v for k, v in each.items() if not LOW_ESTIMATE <= v <= HIGH}
    assert not bad, f"an estimate's 1-sigma coverage outside [{LOW_ESTIMATE}, {HIGH}]: {bad}"


def test_the_raw_covariance_would_not_pass(test_set):
    """The guard above can fail: sqrt(P) alone is outside the band for most classes."""
    raw = {c: np.mean(d["e"] <= d["sd"]) for c, d in bench.by_class(test_set).items()}
    assert sum(not LOW <= v <= HIGH for v in raw.values()) >= len(raw) - 1, raw


def test_the_ecu_states_the_calibrated_form(test_set):
    """y[SIGMA_*] is sqrt((A sqrt(P))^2 + (B |Fx|)^2) with the shipped constants."""
    by_name = {name: cls for cls, name, *_ in bench._columns()}
    for name, d in test_set.items():
        a, b = sg.CONSTANTS[by_name[name]]
        want = np.sqrt((a * d["sd"]) ** 2 + (b * d["feat"]) ** 2)
        np.testing.assert_allclose(d["sigma"], want, rtol=1e-9, err_msg=name)
        assert (d["sigma"] > 0).all(), name


@pytest.mark.parametrize("mode", ["ekf", "paper"])
def test_vecu_run_writes_the_stated_sigma(tmp_path, mode):
    out = tmp_path / "run"
    rc = main(["run", "--scenario", "step_steer", "--model", "twotrack", "--duration", "1",
               "--mode", mode, "--out", str(out), "--no-report"])  # fmt: skip
    assert rc == 0
    with (out / "estimates.csv").open() as f:
        rows = list(csv.DictReader(f))
    cols = [c for c in rows[0] if c.startswith("sigma_")]
    assert {"sigma_vx", "sigma_vy", "sigma_yaw_rate", "sigma_fy_FL", "sigma_torque_RR"} <= set(cols)
    vals = np.array([[float(r[c]) for c in cols] for r in rows[10:]])
    if mode == "ekf":
        assert np.isfinite(vals).all() and (vals > 0).all()
    else:  # the paper's observer has no covariance: nothing is stated
        assert np.isnan(vals).all()


def test_vecu_replay_writes_the_same_sigma(tmp_path):
    """A replay of a run's log states the same 1-sigma, with its unit in the sidecar."""
    import json

    run, rep = tmp_path / "run", tmp_path / "rep"
    assert main(["run", "--scenario", "step_steer", "--model", "twotrack", "--duration", "1",
                 "--out", str(run), "--no-report"]) == 0  # fmt: skip
    assert main(["replay", str(run / "traffic.log"), "--out", str(rep)]) == 0
    with (run / "estimates.csv").open() as f:
        ran = list(csv.DictReader(f))
    with (rep / "estimates.csv").open() as f:
        replayed = list(csv.DictReader(f))
    units = json.loads((rep / "estimates.units.json").read_text())["columns"]
    assert units["sigma_vx"]["unit"] == "m/s" and units["sigma_fy_FL"]["unit"] == "N"
    for key in ("sigma_vx", "sigma_fy_FL", "sigma_torque_RR"):
        a = np.array([float(r[key]) for r in ran[20:80]])
        b = np.array([float(r[key]) for r in replayed[20:80]])
        assert np.isfinite(b).all() and (b > 0).all(), key
        np.testing.assert_allclose(b, a, rtol=0.05, err_msg=key)

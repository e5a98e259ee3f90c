"""Soak in lockstep: >= 1e6 input frames with 1 % loss and 1 % corruption (SPEC 6).

``tools.bench.fault_soak.run_soak``: two worker processes drive the two-track plant and the
ECU through every shipped scenario, round after round (new sensor seeds), each with its
own fault bus (1 % of the frames dropped, 1 % with one bit flipped). CI size is 1e6
input frames (~2500 s of driving); set VECU_SOAK_FRAMES=2e7 for a nightly run.

Pass criteria:
  * zero crashes: every run completes, no non-finite observer reset, no quantization
    violation;
  * the E2E error counts match the injected faults: CRC errors = corrupted frames, and
    the measured loss and corruption rates within 10 % of the configured 1 %; every gap
    is detected (OKSOMELOST + WRONGSEQUENCE within 10 % of the lost + corrupted frames);
  * resident memory growth after the first round < 5 MB;
  * the estimates, scored where the ECU sent them as valid, within the tolerances below
    in every run (the first valid cycles after an E2E outage during 1 g braking are the
    worst case: ~0.11 m/s in Vx, decaying to the clean error within 10 cycles).
"""

from __future__ import annotations

import json
import os

import pytest

from vecu.tools.bench.fault_soak import run_soak

FRAMES = int(float(os.environ.get("VECU_SOAK_FRAMES", "1e6")))
RATE = 0.01
TOLERANCES = {
    # [m/s]: 0.15 until the hard straight braking (0.78 g, two-track plant here) joined the
    # shipped scenarios; measured 0.199 in its soak with 1 % loss and 1 % corruption (0.074
    # with none): a lost wheel-speed frame at 0.78 g is 0.08 m/s of speed change unseen
    "vx_max_abs_err": 0.25,
    "vy_max_abs_err": 0.2,  # [m/s]
    "yaw_rate_max_abs_err": 0.03,  # [rad/s]
    "sideslip_max_abs_err_deg": 0.5,  # [deg]
    "fz_max_abs_err_daN": 60.0,  # [daN]
    "torque_rms_err": 80.0,  # [N m]
}


@pytest.mark.slow
def test_soak_with_loss_and_corruption(tmp_path):
    r = run_soak(frames=FRAMES, workers=2, loss=RATE, corruption=RATE)
    (tmp_path / "soak.json").write_text(json.dumps(r, indent=2))
    print(json.dumps(r, indent=2))
    n = r["input_frames_in"]
    assert n >= FRAMES
    react = r["reactions"]
    assert react["nonfinite"] == 0 and react["quant_violations"] == 0
    assert react["babbling_cycles"] == 0 and react["stage_overflow"] == 0
    e2e = r["e2e"]
    assert e2e["crc_error"] == r["corrupt"]
    assert abs(r["corrupt_rate"] - RATE) <= 0.1 * RATE
    assert abs(r["drop_rate"] - RATE) <= 0.1 * RATE
    lost = r["drop"] + r["corrupt"]
    gaps = e2e["some_lost"] + e2e["wrong_sequence"]
    assert abs(gaps - lost) <= 0.1 * lost
    assert e2e["bad_length"] == e2e["out_of_range"] == e2e["repeated"] == 0
    assert e2e["accepted"] == n - lost - e2e["wrong_sequence"]
    assert r["rss_growth_bytes"] < 5 * 1024 * 1024
    for key, tol in TOLERANCES.items():
        assert r["worst"][key] <= tol, (key, r["worst"][key])

"""Physics consistency of a replay, from the log itself (tools/replay/consistency.py).

The figures on synthetic cycles whose answer is known, and on a replay of our multi-body
plant's log: a right vehicle file is consistent, one with the rear track 40 % off (the wheels'
yaw rate then disagrees with the gyro's) is flagged in the summary and on stderr.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from vecu.ecu.observer import load_params
from vecu.tools.cli import main
from vecu.tools.replay.consistency import INPUTS, Consistency, line
from vecu.tools.replay.runner import EST_KEYS
from vecu.tools.rig.embedded import EmbeddedRun

PARAMS = Path(__file__).resolve().parents[2] / "ecu" / "observer" / "params" / "cr_vehicle2.toml"
WHEELS = ("FL", "FR", "RL", "RR")


def _cycles(n: int = 500, ax: float = -3.0, yaw_rate: float = 0.2):
    """n cycles of a car braking at ``ax`` in a steady turn, every estimate right and VALID."""
    p = load_params("cr_vehicle2")
    m, g, ay, v = p.mass, p.gravity, 4.0, 20.0
    est = np.zeros((n, len(EST_KEYS)))
    col = {k: i for i, k in enumerate(EST_KEYS)}
    share = (0.3, 0.3, 0.2, 0.2)
    for k, w in enumerate(WHEELS):
        est[:, col[f"fx_{w}"]] = share[k] * m * ax
        est[:, col[f"fy_{w}"]] = 0.25 * m * ay
        est[:, col[f"fz_{w}"]] = 0.25 * m * g
        est[:, col[f"torque_{w}"]] = share[k] * m * ax * 0.3
    est[:, col["yaw_rate"]] = yaw_rate
    inputs = np.zeros((n, len(INPUTS)))
    e = p.half_track_rear
    for k in range(4):
        side = (-1.0 if k % 2 == 0 else 1.0) if k >= 2 else 0.0
        inputs[:, k] = (v + side * yaw_rate * e) / p.rolling_radius[k]
    p_arr = p.to_array()
    from vecu.ecu.observer.ekf_params import P_K_GRAV, P_K_SUSP

    grav = p_arr[P_K_GRAV]
    inputs[:, 4] = ax * (1.0 + g * p_arr[P_K_SUSP + 5] * grav)  # as the IMU reads it
    inputs[:, 5] = ay * (1.0 + g * p_arr[P_K_SUSP + 2] * grav)
    inputs[:, 6] = yaw_rate
    return p, est, np.zeros_like(est, dtype=np.int8), inputs, col


def test_right_estimates_are_consistent():
    p, est, q, inputs, _ = _cycles()
    c = Consistency(p, EST_KEYS)
    c.add(est, q, inputs)
    res = c.result()
    f = res["figures"]
    assert f["sum_fx_rms_g"] < 1e-9 and f["sum_fy_rms_g"] < 1e-9 and abs(f["sum_fz_mean"]) < 1e-9
    assert f["torque_sign_share"] == 1.0
    assert res["fails"] == [], res["fails"]
    assert "consistent" in line(res)


def _break(key: str, est: np.ndarray, inputs: np.ndarray, col: dict[str, int]) -> None:
    """One error of the kind ``key``'s law catches."""
    if key == "sum_fx_rms_g":
        est[:, col["fx_FL"]] = 0.0  # a wheel's force lost
    elif key == "sum_fy_rms_g":
        est[:, col["fy_RR"]] = 0.0
    elif key == "sum_fz_mean":
        est[:, col["fz_RL"]] = 0.0
    elif key == "torque_sign_share":
        est[:, [col[f"torque_{w}"] for w in WHEELS]] = 50.0  # driving while the car brakes
    else:
        inputs[:, 3] *= 1.02  # the RR wheel 2 % fast: the rear wheels' yaw rate is off


@pytest.mark.parametrize(
    "key", ["sum_fx_rms_g", "sum_fy_rms_g", "sum_fz_mean", "torque_sign_share", "yaw_rate_rms"]
)
def test_each_law_catches_its_own_error(key):
    # (the wheels' yaw rate is judged with |ax| < 1 m/s^2 only: a braking's slips differ)
    p, est, q, inputs, col = _cycles(ax=-0.5 if key == "yaw_rate_rms" else -3.0)
    _break(key, est, inputs, col)
    c = Consistency(p, EST_KEYS)
    c.add(est[:250], q[:250], inputs[:250])  # two blocks: the sums carry over
    c.add(est[250:], q[250:], inputs[250:])
    fails = c.result()["fails"]
    assert [f.split()[0] for f in fails] == [key], fails


def test_wheels_against_the_cars_speed_signal():
    """A vehicle file whose radii are 5 % large reads the wheels 5 % fast against the log's
    own speed signal (a mapping's reference named ``speed``)."""
    p, est, q, inputs, _ = _cycles(ax=-0.5)
    refs = np.full((inputs.shape[0], 2), 20.0)  # ("brake", "speed"): the car's 20 m/s
    c = Consistency(p, EST_KEYS, ["brake", "Speed"])
    c.add(est, q, inputs, refs)
    assert abs(c.result()["figures"]["radius_ratio"]) < 0.01, "right radii"
    big = dataclasses.replace(p, rolling_radius=tuple(1.05 * r for r in p.rolling_radius))
    c = Consistency(big, EST_KEYS, ["brake", "Speed"])
    c.add(est, q, inputs, refs)
    res = c.result()
    assert res["figures"]["radius_ratio"] == pytest.approx(0.05, abs=0.01)
    assert [f.split()[0] for f in res["fails"]] == ["radius_ratio"]
    c = Consistency(big, EST_KEYS, ["brake", "throttle"])  # no speed signal: not judged
    c.add(est, q, inputs, refs)
    assert c.result()["figures"]["radius_ratio"] is None


def test_only_valid_cycles_count():
    p, est, q, inputs, col = _cycles()
    est[:, col["fx_FL"]] = 0.0  # wrong, but sent DEGRADED
    q[:, col["fx_FL"]] = 1
    c = Consistency(p, EST_KEYS)
    c.add(est, q, inputs)
    res = c.result()
    assert res["figures"]["sum_fx_rms_g"] is None and res["cycles"]["sum_fx_rms_g"] == 0
    assert "sum Fx - M ax -" in line(res)
    assert math.isfinite(res["figures"]["sum_fy_rms_g"])


@pytest.fixture(scope="module")
def mb_log(tmp_path_factory) -> Path:
    log = tmp_path_factory.mktemp("mb") / "traffic.log"
    EmbeddedRun("paper_braking_in_turn", vehicle=2, log_path=log, duration=6.0).run()
    return log


def _replay(log: Path, out: Path, capsys, *extra: str) -> tuple[dict, str]:
    assert main(["replay", str(log), "--mode", "ekf", "--out", str(out), *extra]) == 0
    cap = capsys.readouterr()
    return json.loads((out / "summary.json").read_text())["consistency"], cap.out + cap.err


def test_a_replay_states_its_consistency_and_flags_a_vehicle_file_that_does_not_fit(
    mb_log, tmp_path, capsys
):
    doc, text = _replay(mb_log, tmp_path / "right", capsys)
    assert doc["fails"] == [], doc["fails"]
    # (our own log has no speed signal: the radii's figure is not judged)
    assert doc["figures"]["radius_ratio"] is None
    assert all(doc["cycles"][k] > 100 for k in doc["figures"] if k != "radius_ratio")
    assert "consistency: " in text and ": consistent" in text
    wrong = tmp_path / "wrong_track.toml"
    src = PARAMS.read_text(encoding="utf-8")
    assert "half_track_rear = 0.68199" in src
    wrong.write_text(src.replace("half_track_rear = 0.68199", "half_track_rear = 0.96"))
    doc, text = _replay(mb_log, tmp_path / "wrong", capsys, "--params", str(wrong))
    assert [f.split()[0] for f in doc["fails"]] == ["yaw_rate_rms"], doc["fails"]
    assert "warning: physics consistency: yaw_rate_rms" in text


def test_a_run_states_the_consistency_a_replay_of_its_log_gives(tmp_path, capsys):
    """``vecu run`` prints and keeps the same physics consistency as a replay of its log (the
    estimates as sent, the inputs as the ECU decoded them), from the run itself."""
    out = tmp_path / "run"
    args = ["run", "--scenario", "paper_braking_in_turn", "--duration", "6.0", "--out", str(out)]
    assert main([*args, "--no-report", "--no-progress"]) == 0
    text = capsys.readouterr().out
    mine = json.loads((out / "summary.json").read_text())["consistency"]
    assert "consistency: " in text and ": consistent" in text
    theirs, _ = _replay(out / "traffic.log", tmp_path / "replay", capsys)
    # the run scores the cycles its truth is aligned with: the last one or two are not there
    assert all(0 <= theirs["cycles"][k] - mine["cycles"][k] <= 2 for k in theirs["cycles"])
    for key, value in theirs["figures"].items():
        if value is None:
            assert mine["figures"][key] is None, key
        else:  # the replay decodes the log: the estimates to their DBC resolution
            assert mine["figures"][key] == pytest.approx(value, rel=0.02, abs=1e-4), key

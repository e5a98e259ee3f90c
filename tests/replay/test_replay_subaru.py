"""A real car's log (Subaru, 90 s, its own DBC) replayed through the shipped mapping.

The log is the repository's trimmed copy, tests/data/subaru-motec/ (SOURCE.md there: the
four messages the mapping reads, the whole 90 s, gzip; unpacked into a temporary .log). The
trimmed log gives the figures below as the full one did: the replay reads only the mapped
messages; the trimmed log ends 3 ms earlier, so it plays one cycle fewer (9029 cycles,
90.28 s, the same 18,058 converted frames), which changes none of the numbers checked.

What the log allows to check (SOURCE.md: no ground truth for forces or torques):
- the whole log runs, 50 Hz inputs held by the 100 Hz ECU without a single input timeout;
- the speed estimate follows the car's own SPEED signal while moving (standstill excluded:
  Vx is not observable there, the torque estimate is frozen);
- the sign of the torque estimate (sum of the four wheels) agrees with the driver: braking
  (BRAKE > 0) -> negative; throttle > 20 % without brake while accelerating -> positive.
Measured on this log (paper mode, subaru_motec parameters): speed error for SPEED > 2 m/s
RMS 0.074 m/s, max 0.32 m/s; braking samples negative 100 % (all 44 moving braking samples
lie in the low-speed end of a reverse manoeuvre, where the unsigned wheel speeds make the
observer see forward driving: braking still decelerates |v|, hence T < 0); throttle samples
positive 100 % (972 samples).
"""

from __future__ import annotations

import csv
import gzip
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from vecu.common.errors import ConfigError
from vecu.ecu.com.codec import load_database
from vecu.ecu.observer import load_params
from vecu.tools.cli import main
from vecu.tools.mapping.file import load_mapping

DATA = Path(__file__).resolve().parents[1] / "data" / "subaru-motec"
LOG_GZ, DBC = DATA / "can_sample.log.gz", DATA / "sample_can_spec.dbc"


@pytest.fixture(scope="module")
def log_path(tmp_path_factory) -> Path:
    """The trimmed log, unpacked (``vecu replay`` takes .log, not .log.gz)."""
    path = tmp_path_factory.mktemp("subaru-log") / "can_sample.log"
    with gzip.open(LOG_GZ, "rb") as src, path.open("wb") as dst:
        shutil.copyfileobj(src, dst)
    return path


@pytest.fixture(scope="module")
def replay(tmp_path_factory, log_path):
    out = tmp_path_factory.mktemp("subaru")
    rc = main(["replay", str(log_path), "--dbc", str(DBC), "--mapping", "subaru_motec",
               "--out", str(out), "--json"])  # fmt: skip
    assert rc == 0
    with (out / "estimates.csv").open() as f:
        rows = list(csv.DictReader(f))
    cols = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}
    return out, cols, json.loads((out / "summary.json").read_text())


def test_runs_through_the_whole_log_without_timeouts(replay):
    _out, _a, doc = replay
    assert doc["duration_s"] > 90.0 and doc["cycles"] >= 9000
    c = doc["counters"]
    assert sum(v for k, v in c.items() if k.startswith("timeouts_")) == 0
    assert c["frames_taken"] == doc["frames_fed"]  # every converted frame passed E2E
    assert c["nonfinite"] == 0 and c["quant_violations"] == 0
    assert doc["valid_fraction"] > 0.99


def test_speed_estimate_follows_the_cars_speed(replay):
    _out, a, _doc = replay
    moving = (a["valid"] == 1) & (a["ref_speed"] > 2.0)
    assert moving.sum() > 7000
    err = a["est_vx"][moving] - a["ref_speed"][moving]
    assert np.isfinite(err).all()
    rms, worst = float(np.sqrt(np.mean(err**2))), float(np.max(np.abs(err)))
    print(f"speed error (SPEED > 2 m/s): RMS {rms:.3f} m/s, max {worst:.3f} m/s")
    # fair bounds: SPEED is sampled at 50 Hz (up to 20 ms old at 36 m/s and 3 m/s^2), and the
    # tolerance leaves room for the tire slip the observer estimates and SPEED ignores
    assert rms < 0.15
    assert worst < 0.6


def _ddt(x: np.ndarray, t: np.ndarray, window: int = 25) -> np.ndarray:
    """Derivative of x over a 0.25 s moving average (SPEED is quantised to 0.0155 m/s)."""
    xs = np.convolve(np.nan_to_num(x), np.ones(window) / window, mode="same")
    return np.gradient(xs, t)


def test_torque_sign_agrees_with_brake_and_throttle(replay):
    _out, a, _doc = replay
    torque = sum(a[f"est_torque_{w}"] for w in ("FL", "FR", "RL", "RR"))
    ok = (a["valid"] == 1) & np.isfinite(torque)
    speed, brake, throttle = a["ref_speed"], a["ref_brake"], a["ref_throttle"]
    braking = ok & (brake >= 1.0) & (speed > 1.0)
    accel = _ddt(speed, a["t"])
    driving = ok & (throttle > 20.0) & (brake < 1.0) & (accel > 0.5) & (speed > 2.0)
    neg = float(np.mean(torque[braking] < 0))
    pos = float(np.mean(torque[driving] > 0))
    print(f"torque sign: braking {braking.sum()} samples, {100 * neg:.1f} % negative; "
          f"throttle {driving.sum()} samples, {100 * pos:.1f} % positive")  # fmt: skip
    assert braking.sum() >= 20 and driving.sum() >= 500
    assert neg >= 0.9 and pos >= 0.9


def test_mapping_converts_units_and_signs():
    m = load_mapping("subaru_motec", load_database([DBC]))
    r = m.params.rolling_radius
    assert m.inputs["ws_fl"].convert(10.0) == pytest.approx(10.0 / r[0])  # m/s -> rad/s
    assert m.inputs["swa"].convert(90.0) == pytest.approx(-math.pi / 2)  # deg right -> rad left
    assert m.inputs["ax"].convert(1.0) == -1.0  # inverted accelerometer axis
    assert m.inputs["yaw_rate"].convert(0.1) == pytest.approx(0.1)


def _mapping(tmp_path: Path, old: str, new: str) -> Path:
    text = (Path(load_mapping.__code__.co_filename).parent / "cars" /
            "subaru_motec.toml").read_text()  # fmt: skip
    assert old in text
    p = tmp_path / "bad.toml"
    p.write_text(text.replace(old, new))
    return p


@pytest.mark.parametrize(
    ("old", "new", "needle"),
    [
        ('signal = "WS_FL"', 'signal = "WS_XX"', "names signal 'WS_XX', which message ID_D4"),
        ('message = "ID_D0", signal = "GYRO_YAW"', 'message = "ID_999", signal = "GYRO_YAW"',
         "names message 'ID_999', which the DBC lacks"),
        ('unit = "deg", sign = -1', 'unit = "grad", sign = -1', "is not one of rad, deg"),
        ('params = "subaru_motec"', 'params = "no_such_car"', "does not exist"),
    ],
)  # fmt: skip
def test_bad_mapping_is_one_sentence(tmp_path, capsys, log_path, old, new, needle):
    bad = _mapping(tmp_path, old, new)
    rc = main(["replay", str(log_path), "--dbc", str(DBC), "--mapping", str(bad),
               "--out", str(tmp_path / "o")])  # fmt: skip
    assert rc == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1


def test_missing_input_is_a_config_error(tmp_path):
    line = 'yaw_rate = { message = "ID_D0", signal = "GYRO_YAW", unit = "rad/s" }'
    bad = _mapping(tmp_path, line, "")
    with pytest.raises(ConfigError, match="input 'yaw_rate' is not mapped"):
        load_mapping(bad, load_database([DBC]))


def test_mapping_needs_the_dbc(capsys, tmp_path, log_path):
    assert main(["replay", str(log_path), "--mapping", "subaru_motec", "--out", str(tmp_path)]) == 2
    assert "--mapping needs the car's DBC" in capsys.readouterr().err


def test_log_without_mapped_frames(tmp_path, capsys):
    fixture = Path(__file__).resolve().parents[1] / "data" / "inspect" / "frames.log"
    rc = main(["replay", str(fixture), "--dbc", str(DBC), "--mapping", "subaru_motec",
               "--out", str(tmp_path)])  # fmt: skip
    assert rc == 2
    assert "has no frame of the mapped messages ID_D0, ID_D4" in capsys.readouterr().err


SHEET = """\
name = "subaru_impreza_gd"
mass = 1500.0
front_axle_mass = 900.0
rear_axle_mass = 600.0
cg_height = 0.52
wheelbase = 2.525
track_front = 1.48
track_rear = 1.47
tire = "225/45 R17"
drive = "AWD"
drive_share_front = 0.5
steering_ratio = 16.6
"""


def test_the_car_is_calibrated_from_its_drive_and_replays_consistent(log_path, tmp_path, capsys):
    """The whole path of a new user (issue 22): a data sheet from the car's papers, a vehicle
    file calibrated from this drive alone (no truth: `vecu identify --drive` through the car's
    DBC and mapping), then the ekf mode replays the log with it and its physics hold."""
    sheet = tmp_path / "sheet.toml"
    sheet.write_text(SHEET)
    car = tmp_path / "subaru.toml"
    rc = main(["identify", "--drive", str(log_path), "--sheet", str(sheet), "--dbc", str(DBC),
               "--mapping", "subaru_motec", "-o", str(car)])  # fmt: skip
    out = capsys.readouterr().out
    assert rc == 0 and car.is_file()
    # what this drive lacks is said (a town drive: ay's 95th percentile under 1 m/s^2)
    assert "no cornering above" in out and "cornering stiffness from the prior" in out
    params = load_params(str(car))
    assert params.has_estimator, "the ekf mode's section is written"
    # 225/45 R17: 0.317 m unloaded; the drive's wheel speeds against the sheet's scale
    assert all(0.30 < r < 0.32 for r in params.rolling_radius), params.rolling_radius
    assert (tmp_path / "subaru.identify.json").is_file()
    text = car.read_text()
    assert "cr_vehicle" not in text, "nothing points at another car"
    rc = main(["replay", str(log_path), "--dbc", str(DBC), "--mapping", "subaru_motec",
               "--params", str(car), "--mode", "ekf", "--out", str(tmp_path / "rp")])  # fmt: skip
    assert rc == 0
    doc = json.loads((tmp_path / "rp" / "summary.json").read_text())
    assert doc["params"] == "subaru_impreza_gd" and doc["mode"] == "ekf"
    cons = doc["consistency"]
    assert cons["fails"] == [], cons["fails"]
    assert cons["cycles"]["sum_fx_rms_g"] > 1000
    out = capsys.readouterr().out
    assert "consistency: " in out
    assert "vehicle file subaru_impreza_gd, ekf mode" in out, "replay says what it ran"

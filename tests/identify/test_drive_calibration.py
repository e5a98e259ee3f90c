"""``vecu identify --drive``: a car calibrated from a drive without truth and a data sheet.

Pass criteria:
  * the sheet template is written, never over an existing file; a bad sheet (a key missing,
    a number not finite, axle masses that do not sum to the mass, a tire size that does not
    parse, an unknown key) is one sentence with exit 2;
  * the calibration drive of vehicle 2 (14 s, realistic sensors) with a sheet as a user
    would have it writes a vehicle file that loads, runs the ekf mode on the braking in turn
    with valid estimates and says for every key where it came from;
  * each drive-fitted value is recovered on that drive where the answer is known: the RR
    wheel read 1 % fast (a ``wheel_scale`` fault) gives a 1 % smaller RR radius; an ay offset
    of 0.2 m/s^2 added to the IMU moves the fitted ay offset by 0.2; the roll gradient, the
    brake balance, the ABS age and the stiffnesses near the truth-fitted file's
    (ecu/observer/params/cr_vehicle2.toml, the plant's own tire shape differs: wide bounds);
  * a sheet that contradicts the drive (rear track 25 % off; a CG height 50 % high) exits 1
    with MISMATCH on stderr and writes nothing, unless --accept-mismatch;
  * the truth frames of the log are never read: the log with every truth frame's payload
    replaced by garbage gives the same file.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import can
import pytest

from vecu.ecu.observer import MODE_EKF, load_params
from vecu.ecu.observer.ekf_params import P_KT_CAMBER_HEAVE
from vecu.plant.sensors.config import load_toml
from vecu.tools.cli import main
from vecu.tools.identify.drive.source import input_ids
from vecu.tools.rig.embedded import EmbeddedRun

SHEET = """\
name = "cr2_sheet"
mass = 1120.0
front_axle_mass = 620.0
rear_axle_mass = 500.0
cg_height = {h}
wheelbase = 2.579
track_front = 1.387
track_rear = {tr}
rolling_radius = 0.344
drive = "RWD"
steering_ratio = 16.0
"""
SENSORS = """\
base = "realistic"
[[fault]]
kind = "wheel_scale"
wheels = ["RR"]
size = 0.01
onset = 0.0
[[fault]]
kind = "ay_offset"
size = 0.2
onset = 0.0
"""
TRUTH = tomllib.loads(Path("ecu/observer/params/cr_vehicle2.toml").read_text())["estimator"]


@pytest.fixture(scope="module")
def drives(tmp_path_factory) -> dict[str, Path]:
    """The calibration drive of vehicle 2: as is, and with the RR wheel and ay offset."""
    d = tmp_path_factory.mktemp("drives")
    (d / "faulty.toml").write_text(SENSORS)
    out = {}
    for name, sensors in (("plain", "realistic"), ("faulty", load_toml(d / "faulty.toml"))):
        log = d / f"{name}.log"
        EmbeddedRun("calibration_drive", vehicle=2, sensors=sensors, log_path=log).run()
        out[name] = log
    out["firm"] = d / "firm.log"  # the recommended drive's firm straight braking (0.85 g)
    EmbeddedRun("hard_braking_stop", vehicle=2, sensors="realistic", log_path=out["firm"]).run()
    (d / "sheet.toml").write_text(SHEET.format(h=0.63, tr=1.364))
    out["sheet"] = d / "sheet.toml"
    return out


def _identify(drives, log, out: Path, *extra: str) -> int:
    logs = [str(x) for x in (log if isinstance(log, tuple) else (log,))]
    return main(
        ["identify", "--drive", *logs, "--sheet", str(drives["sheet"]), "-o", str(out), *extra]
    )


@pytest.fixture(scope="module")
def results(drives, tmp_path_factory) -> dict[str, dict]:
    d = tmp_path_factory.mktemp("out")
    res = {}
    for name, log in (
        ("plain", drives["plain"]),
        ("faulty", drives["faulty"]),
        ("firm", (drives["plain"], drives["firm"])),
    ):
        out = d / f"{name}.toml"
        assert _identify(drives, log, out) == 0
        res[name] = json.loads(out.with_name(f"{name}.identify.json").read_text())
        res[name]["file"] = out
    return res


def _error(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("vecu identify: error:") and "\n" not in err, err
    return err


def test_sheet_template_is_written_once(tmp_path, capsys):
    out = tmp_path / "sheet.toml"
    assert main(["identify", "--sheet-template", "-o", str(out)]) == 0
    doc = tomllib.loads(out.read_text())
    assert doc["drive"] == "FWD" and doc["mass"] > 0
    out.write_text("# mine\n")
    assert "exists" in _error(capsys, ["identify", "--sheet-template", "-o", str(out)])
    assert out.read_text() == "# mine\n"


@pytest.mark.parametrize(
    ("edit", "needle"),
    [
        (("mass = 1120.0\n", ""), "missing key 'mass'"),
        (("mass = 1120.0", "mass = nan"), "'mass' must be a finite number"),
        (("rear_axle_mass = 500.0", "rear_axle_mass = 300.0"), "sum to 920 kg"),
        (("rolling_radius = 0.344", 'tire = "225/45"'), "not a tire size"),
        (("drive = ", "masss = 3\ndrive = "), "unknown key 'masss'"),
        (('drive = "RWD"', 'drive = "4WD"'), "FWD, RWD or AWD"),
    ],
)
def test_a_bad_sheet_is_one_sentence(tmp_path, capsys, edit, needle):
    sheet = tmp_path / "bad.toml"
    sheet.write_text(SHEET.format(h=0.63, tr=1.364).replace(*edit))
    log = tmp_path / "x.log"
    log.write_text("(1.0) vcan0 123#00\n")
    err = _error(
        capsys,
        ["identify", "--drive", str(log), "--sheet", str(sheet), "-o", str(tmp_path / "o.toml")],
    )
    assert needle in err, err


def test_the_file_runs_the_ekf_and_says_where_each_key_came_from(results):
    doc, out = results["plain"], results["plain"]["file"]
    p = load_params(str(out))
    assert p.has_estimator
    text = out.read_text()
    for key in (
        "mass",
        "cg_height",
        "rolling_radius",
        "brake_balance_front",
        "roll_gradient",
        "stiffness_y",
        "abs_age",
        "camber_heave_front",
        "camber_heave_rear",
    ):
        line = next(x for x in text.splitlines() if x.startswith(f"{key} ="))
        assert any(s in line for s in ("# drive", "# sheet", "# prior")), line
    # the camber of the axles' travel: no drive shows it (its two forces cancel in ay)
    for line in (x for x in text.splitlines() if x.startswith("camber_heave_")):
        assert line.split("#")[0].split("=")[1].strip() in ("0", "0.0"), line
        assert "# prior" in line and "not observable" in line, line
    assert not p.to_array()[P_KT_CAMBER_HEAVE : P_KT_CAMBER_HEAVE + 2].any()
    params = doc["parameters"]
    assert params["vehicle.mass"]["source"] == "sheet"
    assert params["estimator.tire.stiffness_y"]["source"] == "drive"
    assert params["estimator.loads"]["source"] == "prior"
    m = (
        EmbeddedRun(
            "paper_braking_in_turn", params=str(out), mode=MODE_EKF, duration=3.0, vehicle=2
        )
        .run()
        .metrics
    )
    assert m["valid_fraction"] > 0.9 and m["vx_max_abs_err"] < 0.2, m


def test_the_drive_calibrated_ekf_beats_the_paper_where_no_drive_shows_the_physics(results):
    """A sine with dwell (a test scenario, never identified on), vehicle 2: the sideslip
    rests on the camber's share no drive shows (the prior ``CAMBER_PER_STIFFNESS`` K_y; with
    0 in its place Vy was 0.59 m/s off, 12.7x the truth-calibrated ekf's), the loads in the
    roll transients on the dampers' share of the load transfer (2 zeta; without it Fz 85 daN
    off, the paper's 63)."""
    from vecu.tools.bench.multimode import run_modes

    drive = run_modes(
        "sine_with_dwell", 2, "realistic", 0, ("ekf",), params=str(results["plain"]["file"])
    )["ekf"]["metrics"]
    ref = run_modes("sine_with_dwell", 2, "realistic", 0, ("ekf", "paper"), params="cr_vehicle2")
    truth, paper = ref["ekf"]["metrics"], ref["paper"]["metrics"]
    assert drive["vy_max_abs_err"] < 4.0 * truth["vy_max_abs_err"], (drive, truth)
    for key in ("fz_max_abs_err_daN", "fy_rel_rms_err", "yaw_max_abs_err_deg"):
        assert drive[key] < paper[key], (key, drive[key], paper[key])


def test_drive_fitted_values_are_recovered(results):
    plain, faulty = (results[k]["parameters"] for k in ("plain", "faulty"))
    r0, r1 = plain["wheels.rolling_radius"]["value"], faulty["wheels.rolling_radius"]["value"]
    # RR reads 1 % fast: its radius 1 % smaller against the other wheels (0.1 % tolerance)
    rel = (r1[3] / (sum(r1[:3]) / 3)) / (r0[3] / (sum(r0[:3]) / 3))
    assert abs(rel - 1 / 1.01) < 0.001, rel
    # the same seed draws the same IMU bias: the fitted ay offsets differ by the 0.2 added
    dy = faulty["extra.ay_offset"]["value"] - plain["extra.ay_offset"]["value"]
    assert abs(dy - 0.2) < 0.02, dy
    susp = TRUTH["suspension"]
    k = plain["estimator.suspension.roll_gradient"]["value"]
    assert abs(k / susp["roll_gradient"] - 1) < 0.1, k
    assert plain["estimator.imu_gravity"]["value"] is True
    bal = plain["estimator.brake_balance_front"]["value"]
    assert abs(bal - TRUTH["brake_balance_front"]) < 0.05, bal
    age = plain["estimator.abs_age"]["value"]
    assert abs(age - TRUTH["abs_age"]) < 0.003, age
    for key in ("stiffness_x", "stiffness_y"):
        v = plain[f"estimator.tire.{key}"]["value"]
        assert abs(v / TRUTH["tire"][key] - 1) < 0.25, (key, v)


def test_a_firm_braking_gives_the_tire_curve_and_the_hard_braking(results):
    """With the firm straight braking (0.85 g, the recommended drive's) the longitudinal
    tire curve comes from the drive; without it from the prior, and the output says what to
    drive. On the hard straight braking with release (a test scenario, 0.75 g, never
    identified on), vehicle 2: before the curve was fitted the drive-calibrated ekf's Vx was
    0.22 m/s off (the prior's curve beyond 0.3 g), 5.5x the truth-calibrated ekf's and 3x the
    paper's; now within 1.5x the truth-calibrated one and ahead of the paper."""
    from vecu.tools.bench.multimode import run_modes

    firm, plain = results["firm"], results["plain"]
    for key in ("peak_x", "shape_x", "curvature_x", "stiffness_x"):
        got = firm["parameters"][f"estimator.tire.{key}"]
        assert got["source"] == "drive" and got["sigma"] > 0, (key, got)
    assert plain["parameters"]["estimator.tire.peak_x"]["source"] == "prior"
    assert any("brake firmly once" in x for x in plain["lacks"]), plain["lacks"]
    assert not any("brake firmly once" in x for x in firm["lacks"]), firm["lacks"]

    def vx(params: str, mode: str = "ekf") -> float:
        res = run_modes("hard_braking_release", 2, "realistic", 0, (mode,), params=params)
        return res[mode]["metrics"]["vx_max_abs_err"]

    got, without = vx(str(firm["file"])), vx(str(plain["file"]))
    truth, paper = vx("cr_vehicle2"), vx("cr_vehicle2", "paper")
    assert got < 1.5 * truth and got < paper, (got, truth, paper)
    assert got < 0.5 * without, (got, without)


@pytest.mark.parametrize(
    ("h", "tr", "what"), [(0.63, 1.70, "track_rear"), (0.86, 1.364, "cg_height")]
)
def test_a_contradicting_sheet_is_caught(drives, tmp_path, capsys, h, tr, what):
    sheet = tmp_path / "wrong.toml"
    sheet.write_text(SHEET.format(h=h, tr=tr))
    out = tmp_path / "wrong_car.toml"
    argv = ["identify", "--drive", str(drives["plain"]), "--sheet", str(sheet), "-o", str(out)]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert f"MISMATCH {what}" in err and not out.exists(), err
    assert main([*argv, "--accept-mismatch"]) == 0
    assert f"# MISMATCH {what}" in out.read_text()


def test_truth_frames_are_not_read(drives, results, tmp_path):
    keep = input_ids()
    garbled = tmp_path / "garbled.log"
    with can.LogReader(str(drives["plain"])) as rd, can.Logger(str(garbled)) as wr:
        n = 0
        for msg in rd:
            if msg.arbitration_id not in keep:
                msg.data = bytearray(b"\xa5" * len(msg.data))
                n += 1
            wr.on_message_received(msg)
    assert n > 1000  # the log carried truth frames, now garbage
    out = tmp_path / "plain.toml"
    assert _identify(drives, garbled, out) == 0
    a, b = (tomllib.loads(f.read_text()) for f in (out, results["plain"]["file"]))
    for doc in (a, b):
        doc.pop("source"), doc["estimator"].pop("source")  # name the logs
    assert a == b
    got = json.loads(out.with_name("plain.identify.json").read_text())["parameters"]
    assert got == results["plain"]["parameters"]

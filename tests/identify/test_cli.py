"""``vecu identify`` end to end: simulated scenarios, a ``vecu run`` log, the user's mistakes.

Pass criteria:
  * ``--vehicle 2`` on shortened runs (``--duration 3``) writes OUT.toml and OUT.identify.json,
    prints the train / test table; OUT keeps the base's other sections as they were, loads
    with ``load_params`` and runs the ekf mode for 300 cycles on the plant with estimates
    valid, Vx within 0.1 m/s and Fy within 15 %; the training scores of the fits are small;
  * ``--log`` on a 9 s ``vecu run`` traffic.log gives the same kind of file, which also runs;
  * mistakes give exit 2 and one line on stderr: an unknown vehicle, a log without truth
    frames, a log too short to fit, scipy missing, --log without --base, an existing output
    or the base file as output without --force.
"""

from __future__ import annotations

import json
import sys
import tomllib

import pytest

from vecu.ecu.observer import MODE_EKF, load_params
from vecu.tools.cli import main
from vecu.tools.identify.sets import TEST, TRAINING
from vecu.tools.identify.write import base_path
from vecu.tools.rig.embedded import EmbeddedRun


def _run_ekf(params) -> dict:
    res = EmbeddedRun(
        "paper_braking_in_turn", params=str(params), mode=MODE_EKF, duration=3.0
    ).run()
    assert res.mode_name in ("", "ekf")
    return res.metrics


def _check_file(out, base="cr_vehicle2"):
    p = load_params(str(out))
    assert p.has_estimator
    doc, ref = (tomllib.loads(f.read_text()) for f in (out, base_path(base)))
    for sec in ("vehicle", "wheels", "tire", "observer"):
        assert doc[sec] == ref[sec], sec
    est = doc["estimator"]
    assert len(est["tire"]) == 19 and all(len(v) == 11 for v in est["loads"].values())
    m = _run_ekf(out)
    assert m["valid_fraction"] > 0.9
    assert m["vx_max_abs_err"] < 0.1 and m["fy_rel_rms_err"] < 0.15, m


@pytest.mark.slow
def test_vehicle_2_on_short_runs_writes_a_file_that_runs_the_ekf(tmp_path, capsys):
    out = tmp_path / "v2.toml"
    assert main(["identify", "--vehicle", "2", "--duration", "3", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "Fz RMS [N]" in text and "Fy rel. RMS [-]" in text and "training" in text
    doc = json.loads((tmp_path / "v2.identify.json").read_text())
    assert doc["training"] == list(TRAINING)
    assert doc["test"] == list(TEST) and doc["scores"]["test"]["fz_rms"] > 0
    assert doc["fits"]["split"]["drive"]["share"] < 0.05  # vehicle 2 drives the rear
    train = doc["scores"]["train"]  # the fits fit (short runs: loose bounds)
    assert train["fz_rms"] < 30 and train["fx_rel"] < 0.1 and train["fy_rel"] < 0.1, train
    _check_file(out)


@pytest.mark.slow
def test_a_vecu_run_log_gives_the_same_kind_of_file(logs, tmp_path, capsys):
    out = tmp_path / "fromlog.toml"
    argv = ["identify", "--log", str(logs["truth"]), "--base", "cr_vehicle2", "-o", str(out)]
    assert main(argv) == 0
    assert "test (none)" in capsys.readouterr().out
    _check_file(out)


def _error(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("vecu identify: error:") and "\n" not in err, err
    return err


def test_unknown_vehicle(capsys, tmp_path):
    err = _error(capsys, ["identify", "--vehicle", "7", "-o", str(tmp_path / "x.toml")])
    assert "unknown vehicle 7" in err


def test_log_without_truth(capsys, logs, tmp_path):
    argv = ["identify", "--log", str(logs["none"]), "--base", "cr_vehicle2"]
    err = _error(capsys, [*argv, "-o", str(tmp_path / "x.toml")])
    assert "no truth frames" in err


def test_log_too_short(capsys, logs, tmp_path):
    argv = ["identify", "--log", str(logs["truth"]), "--base", "cr_vehicle2", "--duration", "1"]
    err = _error(capsys, [*argv, "-o", str(tmp_path / "x.toml")])
    assert "at least 3 s" in err


def test_scipy_missing(capsys, monkeypatch, tmp_path):
    for mod in [m for m in sys.modules if m == "scipy" or m.startswith("scipy.")]:
        monkeypatch.delitem(sys.modules, mod)
    monkeypatch.setitem(sys.modules, "scipy", None)  # import scipy.* now fails
    err = _error(capsys, ["identify", "--vehicle", "2", "-o", str(tmp_path / "x.toml")])
    assert 'pip install "vecu[fit]"' in err


def test_log_needs_a_base(capsys, logs, tmp_path):
    err = _error(capsys, ["identify", "--log", str(logs["truth"]), "-o", str(tmp_path / "x.toml")])
    assert "--base" in err


def test_output_is_never_overwritten_without_force(capsys, tmp_path):
    out = tmp_path / "taken.toml"
    out.write_text("# mine\n")
    err = _error(capsys, ["identify", "--vehicle", "2", "-o", str(out)])
    assert "exists" in err and "--force" in err
    assert out.read_text() == "# mine\n"
    base = tmp_path / "base.toml"
    base.write_text(base_path("cr_vehicle2").read_text())
    err = _error(capsys, ["identify", "--vehicle", "2", "--base", str(base), "-o", str(base)])
    assert "is the base file" in err

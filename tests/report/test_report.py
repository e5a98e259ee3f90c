"""`vecu report` (and `vecu run` calling it): every figure and the page, numbers that agree."""

from __future__ import annotations

import csv
import json
import re

import numpy as np
import pytest

from vecu.tools.cli import main
from vecu.tools.report.build import build_report
from vecu.tools.report.figures import FIGURES
from vecu.tools.report.openloop import open_loop
from vecu.tools.report.page import ROWS
from vecu.tools.report.rundata import load_run
from vecu.tools.rig.metrics import paper_metrics

WHEELS = ("FL", "FR", "RL", "RR")
SCORED = (
    *("vx", "vy", "yaw_rate", "yaw", "sideslip"),
    *[f"{q}_{w}" for q in ("torque", "fx", "fy", "fz") for w in WHEELS],
)


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    rc = main(["run", "--model", "twotrack", "--duration", "2.5", "--scenario",
               "paper_braking_in_turn", "--out", str(out), "--no-progress"])  # fmt: skip
    assert rc == 0
    return out


def _csv_metrics(path):
    """The metrics computed here, independently of the report: valid rows, yaw from 0."""
    with path.open() as f:
        rows = list(csv.DictReader(f))
    v = np.array([r["valid"] == "1" for r in rows])
    truth = {k: np.array([float(r[f"true_{k}"]) for r in rows])[v] for k in SCORED}
    est = {k: np.array([float(r[f"est_{k}"]) for r in rows])[v] for k in SCORED}
    truth["yaw"] -= truth["yaw"][0]
    est["yaw"] -= est["yaw"][0]
    m = paper_metrics(truth, est)
    m["valid_fraction"] = float(v.mean())
    return m


def _table(md: str) -> dict[str, list[str]]:
    rows = {}
    for line in md.splitlines():
        if line.startswith("| ") and not line.startswith("| metric"):
            cells = [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", line)[1:-1]]
            rows[cells[0]] = cells[1:]
    return rows


def test_run_writes_every_figure_and_the_page(short_run):
    rep = short_run / "report"
    for stem in FIGURES:
        png = rep / "figures" / f"{stem}.png"
        assert png.is_file() and png.stat().st_size > 10_000, stem
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = (rep / "report.md").read_text()
    html = (rep / "report.html").read_text()
    assert all(f"](figures/{stem}.png)" in md for stem in FIGURES)
    assert html.count('src="data:image/png;base64,') == len(FIGURES)
    assert "<table>" in html and "paper (SPEC 5)" in html
    # the default mode on a calibrated vehicle is the ekf: its estimates are not called UIO
    assert json.loads((short_run / "summary.json").read_text())["mode"] == "ekf"
    assert "| EKF (this run) |" in md and "UIO" not in md


def test_table_numbers_agree_with_the_metrics(short_run):
    mine = _csv_metrics(short_run / "estimates.csv")
    table = _table((short_run / "report" / "report.md").read_text())
    checked = 0
    for key, (label, _unit) in ROWS.items():
        if key not in mine:
            continue
        uio = table[label][1]
        assert float(uio) == pytest.approx(mine[key], rel=1e-3, abs=1e-9), key
        checked += 1
    assert checked >= 15
    assert table["max |e Vx|"][3] == "0.06" and table["max |e Fz| (worst wheel)"][3] == "17"
    # and with the run's own scoring (full precision; the csv keeps 6 digits)
    run_m = json.loads((short_run / "summary.json").read_text())["metrics"]
    assert float(table["max |e Vx|"][1]) == pytest.approx(run_m["vx_max_abs_err"], abs=2e-4)
    assert float(table["T RMS error FL"][1]) == pytest.approx(run_m["torque_rms_err_FL"], rel=1e-3)
    saved = json.loads((short_run / "report" / "metrics.json").read_text())
    assert saved["uio"]["vx_max_abs_err"] == pytest.approx(mine["vx_max_abs_err"])


def test_bo_reproduces_the_two_track_plant(short_run):
    """The twotrack plant IS the paper's BO model: re-run from the log, it tracks the truth."""
    data = load_run(short_run)
    bo = open_loop(data, "cr_vehicle2")
    assert np.max(np.abs(bo["vx"] - data.truth["vx"])) < 0.01
    assert np.max(np.abs(bo["vy"] - data.truth["vy"])) < 0.01
    assert np.max(np.abs(bo["fz_FL"] - data.truth["fz_FL"])) < 20.0  # N


def test_report_from_a_log_with_truth_frames(short_run, tmp_path, capsys):
    assert main(["report", str(short_run / "traffic.log"), "--out", str(tmp_path)]) == 0
    assert "wrote 8 figures" in capsys.readouterr().out
    assert all((tmp_path / "figures" / f"{s}.png").stat().st_size > 10_000 for s in FIGURES)
    m = json.loads((tmp_path / "metrics.json").read_text())["uio"]
    ref = _csv_metrics(short_run / "estimates.csv")
    # truth from the frames is quantised (Vx 0.01 m/s, Fz 5 N): close, not equal
    assert m["vx_max_abs_err"] == pytest.approx(ref["vx_max_abs_err"], abs=0.006)
    assert m["fz_max_abs_err_daN"] == pytest.approx(ref["fz_max_abs_err_daN"], abs=0.5)


def test_run_no_report(tmp_path):
    rc = main(["run", "--model", "twotrack", "--duration", "2", "--out", str(tmp_path),
               "--no-progress", "--no-report"])  # fmt: skip
    assert rc == 0 and (tmp_path / "estimates.csv").is_file()
    assert not (tmp_path / "report").exists()


def test_report_of_something_else_is_one_sentence(tmp_path, capsys):
    assert main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "is not a vecu run folder" in err and len(err.strip().splitlines()) == 1
    assert "nor a vecu replay folder" in err and "estimates.csv is missing" in err
    # a folder with a summary and a table that is neither a run's nor a replay's
    (tmp_path / "summary.json").write_text("{}")
    (tmp_path / "estimates.csv").write_text("t,valid,est_vx\n0,1,2\n")
    assert main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "nor a vecu replay folder" in err and "traffic.log is missing" in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "report").exists()
    assert main(["report", str(tmp_path / "nothing.log")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_build_report_api(short_run, tmp_path):
    rep = build_report(short_run, tmp_path)
    assert set(rep.figures) == set(FIGURES)
    assert rep.metrics["valid_fraction"] > 0.9

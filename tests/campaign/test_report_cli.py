"""vecu campaign report (the page, its vecu run lines) and the command's one-sentence errors."""

from __future__ import annotations

import contextlib
import io
import json
import shlex
import sys

from tests.campaign.conftest import write_spec
from vecu.tools.campaign.engine import execute
from vecu.tools.campaign.report import write_report
from vecu.tools.campaign.spec import load_spec
from vecu.tools.campaign.store import ResultStore
from vecu.tools.cli import main

SPEC = """
duration = 1.0
[sweep]
scenarios = ["step_steer"]
vehicles = [1]
models = ["twotrack"]
modes = ["ekf", "paper"]
[spread]
samples = 2
seed = 3
mass = 0.1
friction = 0.1
ay_offset = 0.05
"""


def test_report_page_and_its_rerun_line(client, tmp_path):
    spec = load_spec(write_spec(tmp_path / "s.toml", SPEC))
    execute(client, spec.cells, ResultStore(tmp_path))
    page = write_report(tmp_path).read_text()
    assert page.count("<img alt=") >= 5 and "paper's figures (Callas)" in page
    assert page.count("vecu run --scenario step_steer") >= 4 and "--vary" in page
    assert "ekf</td>" in page and "paper</td>" in page
    rows = ResultStore(tmp_path).rows.values()
    worst = max(rows, key=lambda r: r["vx_max_abs_err"])  # the worst run, redone alone
    argv = [*shlex.split(worst["rerun"])[1:], "--json", "--no-report", "--no-progress",
            "--out", str(tmp_path / "alone")]  # fmt: skip
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(argv) == 0
    assert json.loads(buf.getvalue())["metrics"]["vx_max_abs_err"] == worst["vx_max_abs_err"]
    assert worst["vary"] and "mass=" in worst["rerun"] and "--vehicle 1" in worst["rerun"]
    assert worst["vehicle_run"] == 1


def _err(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err
    return err


def test_mistakes_are_one_sentence(capsys, tmp_path, monkeypatch):
    bad = write_spec(tmp_path / "bad.toml", "[sweep]\nscenarios = ['step_steer']\nmode = ['x']\n")
    assert "unknown key sweep.'mode'" in _err(capsys, ["campaign", str(bad)])
    assert "does not exist" in _err(capsys, ["campaign", str(tmp_path / "none.toml")])
    assert "campaign's folder" in _err(capsys, ["campaign", "report"])
    assert "no results.parquet" in _err(capsys, ["campaign", "report", str(tmp_path)])
    assert "--workers" in _err(capsys, ["campaign", str(bad), "--workers", "0"])
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    assert "vecu[campaign]" in _err(capsys, ["campaign", str(bad)])

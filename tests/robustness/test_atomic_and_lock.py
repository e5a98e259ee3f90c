"""Outputs are written whole or not at all, and one run folder has one writer at a time."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

sys.path.insert(0, os.path.dirname(__file__))
from robust_helpers import LOG, digest, leftovers, one_sentence

from tests.runtime.procgroup import end, start
from vecu.tools.cli import fileio, outdir
from vecu.tools.cli.errors import UserError

# 2 s: long enough to reach the turn, so every figure is finite and the run exits 0
RUN_WITH_REPORT = ["run", "--model", "twotrack", "--duration", "2", "--no-progress"]
RUN = [*RUN_WITH_REPORT, "--no-report"]


# --- fileio itself ------------------------------------------------------------------------
def test_atomic_write_keeps_the_old_file_when_the_writer_fails(tmp_path):
    target = tmp_path / "summary.json"
    target.write_text("old\n")
    with pytest.raises(RuntimeError), fileio.atomic_write(target) as fh:
        fh.write("half of the new")
        raise RuntimeError("crash")
    assert target.read_text() == "old\n" and not leftovers(tmp_path)
    fileio.write_text(target, "new\n")
    assert target.read_text() == "new\n" and not leftovers(tmp_path)


def test_pending_file_keeps_the_suffix_and_the_file_mode(tmp_path):
    target = tmp_path / "traffic.log"
    target.write_text("old")
    target.chmod(0o640)
    pending = fileio.PendingFile(target)
    assert pending.tmp.suffix == ".log" and pending.tmp.parent == tmp_path
    pending.tmp.write_text("new")
    assert target.read_text() == "old"  # nothing visible before the commit
    pending.commit()
    assert target.read_text() == "new" and (target.stat().st_mode & 0o777) == 0o640


def test_json_is_always_standard():
    import numpy as np

    doc = {"a": float("nan"), "b": [float("inf"), np.float64(-np.inf)], "c": np.int64(3)}
    text = fileio.json_text(doc)
    assert json.loads(text, parse_constant=lambda c: pytest.fail(c)) == {
        "a": None, "b": [None, None], "c": 3,
    }  # fmt: skip


def test_a_second_writer_of_a_folder_is_refused(tmp_path):
    busy = r"in use by another vecu process \(pid \d+\)"
    with outdir.OutputDir(tmp_path / "out", "--out"), pytest.raises(UserError, match=busy):
        outdir.OutputDir(tmp_path / "out", "--out").__enter__()
    with outdir.OutputDir(tmp_path / "out", "--out"):  # free again once the first ended
        pass
    assert not leftovers(tmp_path)


# --- the commands -------------------------------------------------------------------------
HOLDER = textwrap.dedent(
    """
    import sys
    from vecu.tools.cli.outdir import OutputDir
    with OutputDir(sys.argv[1], "--out"):
        print("locked", flush=True)
        sys.stdin.readline()
    """
)


def test_run_refuses_a_folder_another_process_writes(vecu, tmp_path):
    """The measured failure: two runs on one --out stitched one traffic.log from both."""
    out = tmp_path / "out"
    with start(
        [sys.executable, "-c", HOLDER, str(out)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    ) as holder:
        try:
            assert holder.stdout.readline().strip() == "locked"
            rc, _, err = vecu([*RUN, "--out", str(out)])
            assert rc == 2
            one_sentence(err, "--out", "in use by another vecu process", f"pid {holder.pid}")
            assert sorted(p.name for p in out.iterdir()) == [fileio.LOCK_NAME]
        finally:
            end(holder, signal.SIGKILL)  # killed, not ended: the lock dies with it
    rc, _, err = vecu([*RUN, "--out", str(out)])
    assert rc == 0, err
    assert {"traffic.log", "estimates.csv", "summary.json"} <= {p.name for p in out.iterdir()}


def test_a_run_that_crashes_leaves_the_old_results_whole(vecu, tmp_path, monkeypatch):
    out = tmp_path / "out"
    assert vecu([*RUN, "--out", str(out)])[0] == 0
    before = {p.name: digest(p) for p in out.iterdir()}

    def crash(*_a, **_k):
        raise RuntimeError("disk full")

    monkeypatch.setattr("vecu.tools.cli.commands.run.write_estimates_csv", crash)
    with pytest.raises(RuntimeError, match="disk full"):
        vecu([*RUN, "--seed", "5", "--out", str(out), "--force"])  # another run: replace it
    assert {p.name: digest(p) for p in out.iterdir()} == before
    assert not leftovers(out)


def test_a_dump_that_fails_leaves_the_old_log_whole(vecu, tmp_path, monkeypatch):
    out = tmp_path / "copy.log"
    out.write_text("(0.000000) vcan0 123#00\n")
    before = digest(out)
    calls = []

    def fail_late(msg, dec, channel=None):
        calls.append(msg)
        if len(calls) == 5:
            raise RuntimeError("broken terminal")
        return "line"

    monkeypatch.setattr("vecu.tools.cli.commands.dump.format_line", fail_late)
    with pytest.raises(RuntimeError):
        vecu(["dump", str(LOG), "--log", str(out)])
    assert digest(out) == before and not leftovers(tmp_path)


def test_a_report_that_fails_leaves_the_old_report_whole(vecu, tmp_path, monkeypatch):
    run = tmp_path / "run"
    assert vecu([*RUN_WITH_REPORT, "--out", str(run)])[0] == 0
    rep = run / "report"
    before = {str(p.relative_to(rep)): digest(p) for p in rep.rglob("*") if p.is_file()}
    assert "report.html" in before and any(k.startswith("figures/") for k in before)

    def crash(*_a, **_k):
        raise RuntimeError("no space left")

    monkeypatch.setattr("vecu.tools.report.build.write_html", crash)
    with pytest.raises(RuntimeError):
        # other vehicle parameters: other open-loop curves, so every figure would change
        vecu(["report", str(run), "--no-progress", "--params", "peugeot406"])
    after = {str(p.relative_to(rep)): digest(p) for p in rep.rglob("*") if p.is_file()}
    assert after == before and not leftovers(rep)
    assert sorted(p.name for p in rep.iterdir()) == ["figures", "metrics.json", "report.html",
                                                     "report.md"]  # fmt: skip
    assert not list(Path(run).glob(".*"))

"""Outputs never replace one another silently (issue 26, part 5).

``vecu run``: the default folder carries what makes a run different, so the issue's two runs
(offsets sensors, then the paper mode without a report) land in two folders; a second,
different run into one --out is refused in one sentence naming --out and --force, and
--force replaces the results together with the report that described them; the same command
again replaces its own results (the demo repeated). ``vecu replay``: each run's traffic.log
gets its own default folder, and the replay of a log with truth prints its metrics.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

sys.path.insert(0, os.path.dirname(__file__))
from robust_helpers import digest, leftovers, one_sentence

# the issue's two command lines, 2 s: long enough that every figure is finite (exit 0)
OFFSETS = ["run", "--scenario", "step_steer", "--model", "twotrack", "--sensors", "offsets",
           "--duration", "2", "--no-progress"]  # fmt: skip
PAPER = ["run", "--scenario", "step_steer", "--model", "twotrack", "--mode", "paper",
         "--no-report", "--duration", "2", "--no-progress"]  # fmt: skip


def _files(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): digest(p) for p in folder.rglob("*") if p.is_file()}


def _summary(folder: Path) -> dict:
    return json.loads((folder / "summary.json").read_text())


def test_the_issues_two_runs_get_two_folders(vecu, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc, _, err = vecu(OFFSETS)
    assert rc == 0, err
    (first,) = (tmp_path / "runs").iterdir()
    assert (first / "report" / "report.html").is_file()
    before = _files(first)
    rc, _, err = vecu(PAPER)
    assert rc == 0, err
    folders = sorted(p.name for p in (tmp_path / "runs").iterdir())
    assert folders == ["step_steer-twotrack-seed0-offsets-2s", "step_steer-twotrack-seed0-paper-2s"]
    assert _files(first) == before  # the first run and its report, byte for byte
    second = tmp_path / "runs" / "step_steer-twotrack-seed0-paper-2s"
    assert not (second / "report").exists()
    assert (_summary(first)["sensors"], _summary(first)["mode"]) == ("offsets", "ekf")
    assert (_summary(second)["sensors"], _summary(second)["mode"]) == ("realistic", "paper")


def test_another_run_into_the_same_out_is_refused_and_force_replaces_it(vecu, tmp_path):
    out = tmp_path / "mine"
    assert vecu([*OFFSETS, "--out", out])[0] == 0
    before = _files(out)
    rc, _, err = vecu([*PAPER, "--out", out])
    assert rc == 2
    one_sentence(err, "--out", "holds the results of another run", "--force", "'offsets' there")
    assert _files(out) == before and not leftovers(out)
    rc, _, err = vecu([*PAPER, "--out", out, "--force"])
    assert rc == 0, err
    assert _summary(out)["mode"] == "paper" and _summary(out)["sensors"] == "realistic"
    # the report described the replaced results: gone, not left beside the new ones
    assert sorted(p.name for p in out.iterdir()) == ["estimates.csv", "summary.json", "traffic.log"]


def test_the_same_run_again_replaces_its_own_results(vecu, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert vecu(PAPER)[0] == 0
    (folder,) = (tmp_path / "runs").iterdir()
    first = (folder / "traffic.log").read_bytes()
    rc, _, err = vecu(PAPER)  # the demo repeated: no refusal
    assert rc == 0, err
    assert [p.name for p in (tmp_path / "runs").iterdir()] == [folder.name]
    assert (folder / "traffic.log").read_bytes() == first  # lockstep: the same results again


def test_a_folder_from_before_the_run_key_is_judged_by_its_old_keys(vecu, tmp_path):
    out = tmp_path / "old"
    assert vecu([*PAPER, "--out", out])[0] == 0
    doc = _summary(out)
    del doc["run"]  # as vecu wrote it before the key existed
    (out / "summary.json").write_text(json.dumps(doc))
    assert vecu([*PAPER, "--out", out])[0] == 0  # the same run: replaced
    doc = _summary(out)
    del doc["run"]
    doc["seed"] = 7
    (out / "summary.json").write_text(json.dumps(doc))
    rc, _, err = vecu([*PAPER, "--out", out])
    assert rc == 2
    one_sentence(err, "--out", "seed 7 there, 0 now", "--force")


def test_results_without_a_summary_are_not_replaced(vecu, tmp_path):
    out = tmp_path / "logs"
    out.mkdir()
    (out / "traffic.log").write_text("(0.000000) vcan0 123#00\n")  # a user's own log
    rc, _, err = vecu([*PAPER, "--out", out])
    assert rc == 2
    one_sentence(err, "--out", "no summary.json says which", "--force")
    assert (out / "traffic.log").read_text() == "(0.000000) vcan0 123#00\n"


def test_each_replay_of_a_runs_log_gets_its_own_folder_and_prints_metrics(
    vecu, tmp_path, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    assert vecu([*OFFSETS, "--no-report"])[0] == 0
    assert vecu(PAPER)[0] == 0
    logs = sorted((tmp_path / "runs").glob("*/traffic.log"))
    assert len(logs) == 2
    outs = []
    for log in logs:
        rc, out, err = vecu(["replay", log])
        assert rc == 0, err
        assert "max |eVx|" in out and "torque RMS error" in out  # the metrics, as vecu run's
        outs.append(tmp_path / "runs" / f"replay-{log.parent.name}-traffic")
        assert _summary(outs[-1])["metrics"]["vx_max_abs_err"] is not None
    assert all(o.is_dir() for o in outs) and outs[0] != outs[1]
    # a log in the current folder keeps the short name
    (tmp_path / "drive.log").write_bytes(logs[0].read_bytes())
    assert vecu(["replay", "drive.log"])[0] == 0
    assert (tmp_path / "runs" / "replay-drive" / "summary.json").is_file()

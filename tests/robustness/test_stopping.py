"""SIGINT and SIGTERM end every long command soon, keep what is done whole, exit 130 / 143
and say "interrupted" (never "done, 100 %"); a campaign resumes to every run exactly once
(issue 23, "stopping").

Each command runs in its own session (``start_new_session``); the signal goes to its process
once it has begun work (a line it printed, or its output file growing), and it must end
within ``STOP_S`` (generous: the box is shared; ``stop_s`` in a failure message is what it
took). The process group is killed in ``finally`` whatever happened.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest

sys.path.insert(0, os.path.dirname(__file__))
from badlogs import LINE, ROOT, frames_in

from tests.runtime.procgroup import end, start

STOP_S = 20.0  # [s] from the signal to the exit, at most (it takes about 0.1 .. 2 s)
START_S = 240.0  # [s] for a command to begin its work (a cold numba cache compiles)
STATUS = {signal.SIGINT: 130, signal.SIGTERM: 143}
ENV = {**os.environ, "PYTHONUNBUFFERED": "1", "PYTHONPATH": str(ROOT)}
CANDUMP = re.compile(r"^\(\d+\.\d{6}\) \w+ [0-9A-F]{3}#[0-9A-F]*( [RT])?$")


class Command:
    """``vecu ARGS`` in a session of its own; stdout and stderr collected by threads."""

    def __init__(self, args: list, cwd: Path) -> None:
        self.p = start(
            [sys.executable, "-m", "vecu.tools.cli", *map(str, args)], cwd=cwd, env=ENV,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        self.out: list[str] = []
        self.err: list[str] = []
        pairs = ((self.p.stdout, self.out), (self.p.stderr, self.err))
        self._pumps = [
            threading.Thread(target=self._pump, args=pair, daemon=True) for pair in pairs
        ]
        for t in self._pumps:
            t.start()
        self.stop_s = float("nan")

    @staticmethod
    def _pump(stream, into: list[str]) -> None:
        for line in stream:
            into.append(line)

    def text(self) -> str:
        return "".join(self.out) + "".join(self.err)

    def wait_for(self, cond: Callable[[], bool], what: str) -> None:
        t_end = time.monotonic() + START_S
        while time.monotonic() < t_end:
            if cond():
                return
            assert self.p.poll() is None, f"ended before {what}: {self.text()}"
            time.sleep(0.05)
        pytest.fail(f"no {what} in {START_S} s: {self.text()}")

    def interrupt(self, sig: int) -> int:
        """Send ``sig``; the exit status once it ended (``STOP_S`` at most)."""
        t0 = time.monotonic()
        self.p.send_signal(sig)
        try:
            rc = self.p.wait(timeout=STOP_S)
        except subprocess.TimeoutExpired:
            pytest.fail(f"still running {STOP_S} s after {signal.Signals(sig).name}")
        self.stop_s = time.monotonic() - t0
        print(f"{signal.Signals(sig).name}: ended {self.stop_s:.2f} s after it, exit {rc}")
        for t in self._pumps:
            t.join(timeout=10)
        return rc

    def kill(self) -> None:
        # the whole group, even when the command itself has ended: nothing it started (a
        # campaign's workers) outlives the test (tests/runtime/procgroup.py)
        end(self.p, signal.SIGKILL)
        for s in (self.p.stdout, self.p.stderr):
            s.close()


def _pending(folder: Path, stem: str, suffix: str) -> Callable[[], bool]:
    """The output ``stem+suffix`` being written under its temporary name, not empty."""

    def growing() -> bool:
        return any(p.stat().st_size > 0 for p in folder.glob(f".{stem}.tmp-*{suffix}"))

    return growing


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.rglob(".*") if ".tmp" in p.name or "lock" in p.name)


def _whole_candump(path: Path) -> int:
    text = path.read_text()
    assert text.endswith("\n")
    lines = text.splitlines()
    assert all(CANDUMP.match(x) for x in lines), [x for x in lines if not CANDUMP.match(x)][:3]
    return len(lines)


@pytest.fixture(scope="module")
def long_log(tmp_path_factory) -> Path:
    """100 copies of one second of our bus with truth, end to end (222 k frames, 101 s)."""
    folder = tmp_path_factory.mktemp("stoplog")
    subprocess.run([sys.executable, "-m", "vecu.tools.cli", "run", "--duration", "1", "--no-report",
                    "--no-progress", "--out", str(folder / "run")],
                   cwd=ROOT, env=ENV, check=True, capture_output=True, timeout=300)  # fmt: skip
    lines = (folder / "run" / "traffic.log").read_text().splitlines()
    out = []
    for c in range(100):
        for x in lines:
            m = LINE.match(x)
            out.append(f"({float(m.group(1)) + 1.01 * c:.6f}){m.group(2)}")
    log = folder / "long.log"
    log.write_text("\n".join(out) + "\n")
    return log


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_dump_of_a_log_into_a_file_stops(long_log, tmp_path, sig):
    copy = tmp_path / "copy.log"
    cmd = Command(["dump", long_log, "-q", "--log", copy], tmp_path)
    try:
        cmd.wait_for(_pending(tmp_path, "copy", ".log"), "frames written")
        rc = cmd.interrupt(sig)
    finally:
        cmd.kill()
    assert rc == STATUS[sig], (cmd.stop_s, cmd.text())
    assert "interrupted" in cmd.text() and "done, 100 %" not in cmd.text()
    assert 0 < _whole_candump(copy) < frames_in(long_log)  # what was read, every line whole
    assert _leftovers(tmp_path) == []


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_run_stops_interrupted_not_done(tmp_path, sig):
    out = tmp_path / "run"
    cmd = Command(["run", "--model", "twotrack", "--realtime", "--no-report",
                   "--out", out], tmp_path)  # fmt: skip
    try:
        cmd.wait_for(lambda: out.is_dir() and _pending(out, "traffic", ".log")(), "a log")
        time.sleep(1.5)  # past the progress' first second: it prints its last line
        rc = cmd.interrupt(sig)
    finally:
        cmd.kill()
    text = cmd.text()
    assert rc == STATUS[sig], (cmd.stop_s, text)
    assert "interrupted" in text and "done, 100 %" not in text, text
    doc = json.loads((out / "summary.json").read_text())
    assert doc["stopped_by"] == signal.Signals(sig).name and doc["sim_s"] < 9.0
    assert _whole_candump(out / "traffic.log") > 0
    assert _leftovers(out) == []


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_replay_stops_with_its_files_whole(long_log, tmp_path, sig):
    out = tmp_path / "replay"
    cmd = Command(["replay", long_log, "--out", out], tmp_path)
    try:
        cmd.wait_for(lambda: out.is_dir() and _pending(out, "estimates", ".csv")(), "estimates")
        rc = cmd.interrupt(sig)
    finally:
        cmd.kill()
    assert rc == STATUS[sig], (cmd.stop_s, cmd.text())
    assert "interrupted" in cmd.text()
    doc = json.loads((out / "summary.json").read_text())
    assert doc["stopped_by"] == signal.Signals(sig).name and 0 < doc["cycles"] < 100 * 101
    rows = (out / "estimates.csv").read_text().splitlines()
    assert len(rows) == 1 + doc["cycles"]  # header + one whole row per cycle run
    assert _whole_candump(out / "ecu.log") > 0
    assert _leftovers(out) == []


def _locked(folder: Path) -> Callable[[], bool]:
    """The command has checked and locked its output folder: its work has begun."""
    return lambda: folder.is_dir() and any(p.name.endswith("lock") for p in folder.iterdir())


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_report_stops_leaving_no_half_report(long_log, tmp_path, sig):
    out = tmp_path / "report"
    cmd = Command(["report", long_log, "--out", out, "--no-progress"], tmp_path)
    try:
        cmd.wait_for(_locked(out), "locked output folder")
        time.sleep(0.5)  # reading the log
        rc = cmd.interrupt(sig)
    finally:
        cmd.kill()
    assert rc == STATUS[sig], (cmd.stop_s, cmd.text())
    assert "interrupted" in cmd.text() and "Traceback" not in cmd.text()
    assert not (out / "report.md").exists() and not (out / "figures").exists()
    assert _leftovers(tmp_path) == []


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_identify_stops_writing_nothing(long_log, tmp_path, sig):
    out = tmp_path / "mine.toml"
    cmd = Command(["identify", "--log", long_log, "--base", "cr_vehicle2", "--no-test",
                   "-o", out], tmp_path)  # fmt: skip
    try:
        # it prints and writes nothing before its end (the log's reading alone takes ~10 s):
        # a blind wait past its start-up
        time.sleep(4.0)
        assert cmd.p.poll() is None, cmd.text()
        rc = cmd.interrupt(sig)
    finally:
        cmd.kill()
    assert rc == STATUS[sig], (cmd.stop_s, cmd.text())
    assert "interrupted" in cmd.text() and "Traceback" not in cmd.text()
    assert not out.exists() and _leftovers(tmp_path) == []


# runs of the multi-body plant of 10 s, 32 of them (about 0.35 s each on a quiet box, now
# that the plant is compiled: ~6 s on two workers): when the results file first appears (the
# first batch of finished runs), most runs are still to do, so the signal has some to cancel.
# With 8 runs of 6 s (0.2 s each) all had ended before the signal was seen (CI: 8 of 8 kept)
CAMPAIGN = """
name = "stop"
duration = 10.0
[sweep]
scenarios = ["paper_braking_in_turn"]
models = ["mb"]
modes = ["paper"]
seeds = {{ start = 0, count = {n} }}
"""


@pytest.mark.slow
def test_campaign_interrupted_then_resumed_has_every_run_once(tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    pytest.importorskip("dask.distributed")
    n = 32
    spec = tmp_path / "stop.toml"
    spec.write_text(CAMPAIGN.format(n=n))
    out = tmp_path / "c"
    results = out / "results.parquet"
    args = ["campaign", spec, "--out", out, "--workers", "2"]

    # 1. SIGINT while the cluster starts: no run done, no results file at all
    cmd = Command(args, tmp_path)
    try:
        cmd.wait_for(lambda: any("runs, 0 already done" in x for x in cmd.out), "its plan")
        rc = cmd.interrupt(signal.SIGINT)
    finally:
        cmd.kill()
    assert rc == 130, (cmd.stop_s, cmd.text())
    assert "interrupted" in cmd.text() and not re.search(r"done, \d+ %", cmd.text())
    assert not results.exists()

    # 2. SIGTERM once some runs are kept: those rows whole, the others cancelled
    cmd = Command(args, tmp_path)
    try:
        cmd.wait_for(results.exists, "a results file")
        rc = cmd.interrupt(signal.SIGTERM)
    finally:
        cmd.kill()
    assert rc == 143, (cmd.stop_s, cmd.text())
    assert "interrupted" in cmd.text()
    kept = pq.read_table(results).column("run_id").to_pylist()
    print(f"SIGTERM: {len(kept)} of {n} runs kept")
    assert 0 < len(kept) < n and len(set(kept)) == len(kept), f"{len(kept)} of {n} kept"

    # 3. resumed: the rest, each run exactly once
    cmd = Command(args, tmp_path)
    try:
        rc = cmd.p.wait(timeout=600)
    finally:
        cmd.kill()
    assert rc == 0, cmd.text()
    assert f"{n - len(kept)} to run" in cmd.text()
    ids = pq.read_table(results).column("run_id").to_pylist()
    assert len(ids) == n == len(set(ids)) and set(kept) <= set(ids)
    assert _leftovers(out) == []

"""`vecu replay` on the fixcar log: the run-time silent cases, and output safety.

Each case that used to replay silently (exit 0, estimates invalid, nothing named) now gives
one sentence and exit 2, or a named warning where the run can go on.
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tests.runtime.procgroup import end, start
from vecu.tools.replay.batch import BatchLoop

ROOT = Path(__file__).resolve().parents[2]


def _summary(fixcar) -> dict:
    return json.loads((fixcar.tmp / "out" / "summary.json").read_text())


def _csv(path: Path) -> dict[str, np.ndarray]:
    with path.open() as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def test_fixture_replays_with_named_warnings(fixcar, capsys):
    rc, _out, err = fixcar.replay(capsys)
    assert rc == 0, err
    assert "120 frames of WHEEL_SPEEDS on other channels were ignored" in err
    doc = _summary(fixcar)
    assert doc["frames_other_channels"] == {"WHEEL_SPEEDS": 120}
    assert doc["valid_fraction"] > 0.95 and doc["segments"]["count"] == 1
    a = _csv(fixcar.tmp / "out" / "estimates.csv")
    ok = a["valid"] == 1
    # the estimate follows the car's speed: km/h wheels, big-endian, summed steering all right
    assert np.max(np.abs(a["est_vx"][ok] - a["ref_speed"][ok])) < 0.3
    assert set(np.unique(a["segment"])) == {0}


def test_two_buses_without_a_channel_is_one_sentence(fixcar, capsys):
    bad = fixcar.mapping_with('channel = "can0"', "")
    rc, _out, err = fixcar.replay(capsys, mapping=bad)
    assert rc == 2
    assert "message WHEEL_SPEEDS (0x1A0) arrives on channels can0 and can1 of the log; add " \
        'channel = "can0"' in fixcar.one_sentence(err)  # fmt: skip


def test_mapped_message_never_in_the_log_is_named(fixcar, capsys):
    bad = fixcar.mapping_with('message = "CHASSIS", signal = "YAW_RATE"',
                              'message = "CHASSIS_B", signal = "YAW_RATE_B"')  # fmt: skip
    rc, _out, err = fixcar.replay(capsys, mapping=bad)
    assert rc == 2
    line = fixcar.one_sentence(err)
    assert "never seen in the log: yaw_rate (CHASSIS_B (0x1B8 on can0))" in line
    assert "the log carries IDs 0x1A0 (720), 0x1B0 (600), 0x1C0 (600)" in line
    assert not (fixcar.tmp / "out").exists()  # nothing written


def test_input_far_below_the_needed_rate_is_named(fixcar, capsys):
    lines, n = [], 0
    for x in fixcar.lines():
        if " 1C0#" in x:
            n += 1
            if n % 10:
                continue
        lines.append(x)
    rc, _out, err = fixcar.replay(capsys, log=fixcar.log_with(lines))
    assert rc == 2
    line = fixcar.one_sentence(err)
    assert "far below the 33 Hz the ECU needs: swa (STEERING (0x1C0 on can0)) at 10.0 Hz" in line


def test_partial_stretch_is_reported(fixcar, capsys):
    t_cut = float(fixcar.lines()[0][1:18]) + 3.0
    lines = [x for x in fixcar.lines() if " 1C0#" not in x or float(x[1:18]) < t_cut]
    rc, _out, err = fixcar.replay(capsys, log=fixcar.log_with(lines))
    assert rc == 0, err
    assert "input swa (STEERING (0x1C0 on can0)) covers only part of the log: seen from " \
        "0.00 s to 2.99 s of 6.00 s" in err  # fmt: skip
    doc = _summary(fixcar)
    assert doc["inputs"]["STEERING (0x1C0 on can0)"]["partial"] is True
    assert doc["inputs"]["CHASSIS (0x1B0 on can0)"]["partial"] is False
    assert any("covers only part" in w for w in doc["warnings"])


def _md5(p: Path) -> str:
    return hashlib.md5(p.read_bytes()).hexdigest()


def test_output_that_is_an_input_is_refused(fixcar, capsys, tmp_path):
    log = tmp_path / "in.log"
    log.write_bytes(fixcar.log.read_bytes())
    before = _md5(log)
    rc, _out, err = fixcar.replay(capsys, "--log", str(log), log=log)
    assert rc == 2
    assert f"--log: '{log}' is also the input given as LOG" in fixcar.one_sentence(err)
    assert _md5(log) == before
    # the same file under another spelling
    rc, _out, err = fixcar.replay(capsys, "--log", str(tmp_path / "." / "in.log"), log=log)
    assert rc == 2 and _md5(log) == before


def test_a_crash_leaves_the_previous_run_intact(fixcar, capsys, monkeypatch):
    assert fixcar.replay(capsys)[0] == 0
    out = fixcar.tmp / "out"
    before = {p.name: _md5(p) for p in out.iterdir()}

    def boom(self, k_end):
        raise RuntimeError("simulated crash")

    monkeypatch.setattr(BatchLoop, "_run_cycles", boom)  # the offline loop, mid-replay
    with pytest.raises(RuntimeError, match="simulated crash"):
        fixcar.replay(capsys)
    assert {p.name: _md5(p) for p in out.iterdir()} == before  # no half file, no partial


def _long_log(fixcar, copies: int) -> Path:
    """The fixcar log ``copies`` times end to end (6.03 s each)."""
    lines = fixcar.lines()
    out = []
    for c in range(copies):
        off = 6.03 * c
        for x in lines:
            i = x.index(")")
            out.append(f"({float(x[1:i]) + off:.6f}{x[i:]}")
    return fixcar.log_with(out, "long.log")


def test_sigterm_writes_the_summary_with_stopped_by(fixcar):
    log = _long_log(fixcar, 150)  # 15 min of log: long enough to be interrupted
    out = fixcar.tmp / "out"
    cmd = [sys.executable, "-m", "vecu.tools.cli", "replay", str(log), "--dbc", str(fixcar.dbc),
           "--mapping", str(fixcar.mapping), "--out", str(out)]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = start(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                 text=True)  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            partial = list(out.glob(".estimates.tmp-*.csv")) if out.exists() else []
            if partial and partial[0].stat().st_size > 10_000:  # a block of cycles is written
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the replay ended before it could be interrupted"
        proc.send_signal(signal.SIGTERM)
        stdout, stderr = proc.communicate(timeout=60)
    finally:  # its group ended whatever happened (SIGTERM, SIGKILL after a grace period)
        running = proc.returncode is None
        end(proc)
        if running:
            proc.communicate()  # the pipes drained and closed
    assert proc.returncode == 143, stderr  # 128 + SIGTERM, as `vecu run` (issue 23)
    doc = json.loads((out / "summary.json").read_text())
    assert doc["stopped_by"] == "SIGTERM"
    assert 0 < doc["cycles"] < 150 * 603
    assert "interrupted: stopped by SIGTERM" in stdout
    assert not list(out.glob(".*tmp-*")) and not list(out.glob(".*lock"))

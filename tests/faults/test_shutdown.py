"""Clean shutdown on SIGINT and SIGTERM of every long-running command (SPEC 6).

Each command runs as a subprocess (``python -m vecu.tools.cli``); once it is running it gets
the signal. Pass criteria: exit status 130 / 143 for a command the signal cut short (run,
dump: 128 + the signal's number, issue 23) and 0 for one that runs until stopped (ecu,
plant), the summary printed (with "stopped by SIG..."), the bus shut down (no "not
properly shut down" warning), and what it records complete: for ``vecu run`` every
traffic.log line whole, every frame of every cycle run (the last one included),
estimates.csv and summary.json written for those cycles; for ``vecu ecu`` the
--summary-json file complete; for ``vecu dump`` the --log file closed.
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
from collections import Counter
from pathlib import Path

import cantools
import pytest

from tests.runtime.procgroup import end, start
from vecu import dbc
from vecu.tools.rig.embedded import LOG_EPOCH_S

ROOT = Path(__file__).resolve().parents[2]
VECU = [sys.executable, "-m", "vecu.tools.cli"]
ENV = {**os.environ, "PYTHONUNBUFFERED": "1"}
LINE = re.compile(r"^\((\d+\.\d{6})\) vcan0 ([0-9A-F]{3})#([0-9A-F]{16})( [RT])?$")
# one frame per message of the input, truth and output DBCs
FRAMES_PER_CYCLE = sum(len(cantools.database.load_file(str(p)).messages) for p in dbc.all_paths())


_started: list[Proc] = []


@pytest.fixture(autouse=True)
def _end_every_process():
    """Every process a test started is ended with its group (SIGTERM, then SIGKILL) when the
    test ends, whatever happened (tests/runtime/procgroup.py)."""
    yield
    while _started:
        proc = _started.pop()
        end(proc.p)
        proc._t.join(timeout=10)
        for s in (proc.p.stdout, proc.p.stderr):
            s.close()


class Proc:
    """A vecu subprocess in a process group of its own; stderr collected in a thread."""

    def __init__(self, args: list[str]) -> None:
        self.p = start(
            [*VECU, *args],
            cwd=ROOT,
            env=ENV,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        self.err: list[str] = []
        self._t = threading.Thread(target=self._pump, daemon=True)
        self._t.start()
        _started.append(self)

    def _pump(self) -> None:
        for line in self.p.stderr:
            self.err.append(line)

    def wait_for(self, cond, timeout: float = 120.0) -> None:
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            if cond():
                return
            assert self.p.poll() is None, "".join(self.err)
            time.sleep(0.05)
        pytest.fail(f"timed out; stderr: {''.join(self.err)}")

    def stop(self, sig: int) -> tuple[int, str, str]:
        self.p.send_signal(sig)
        # communicate reads stderr too, racing the pump thread for its last lines: both kept
        out, rest = self.p.communicate(timeout=120)
        self._t.join(timeout=10)
        return self.p.returncode, out, "".join(self.err) + (rest or "")


def _stderr_has(proc: Proc, text: str):
    return lambda: any(text in line for line in proc.err)


def _pending(path: Path) -> list[Path]:
    """The temporary file an output is written to while the command runs."""
    return list(path.parent.glob(f".{path.stem}.tmp-*{path.suffix}"))


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_vecu_run_stopped_keeps_everything_recorded(tmp_path, sig):
    out = tmp_path / "run"
    log = out / "traffic.log"
    proc = Proc(
        ["run", "--model", "twotrack", "--realtime", "--no-progress", "--no-report",
         "--out", str(out)]
    )  # fmt: skip
    # the log is written under a temporary name until the run ends (tools.cli.fileio)
    proc.wait_for(lambda: any(p.stat().st_size > 0 for p in _pending(log)))
    time.sleep(0.5)
    rc, stdout, stderr = proc.stop(sig)
    assert rc == 128 + sig, stderr
    assert f"interrupted: stopped by {signal.Signals(sig).name}" in stdout
    assert "not properly shut down" not in stderr
    doc = json.loads((out / "summary.json").read_text())
    cycles = doc["counters"]["cycles"]
    assert doc["stopped_by"] == signal.Signals(sig).name
    assert 0 < cycles < 1001  # stopped before the scenario's end
    lines = log.read_text().split("\n")
    assert lines[-1] == ""  # the file ends with a complete line
    parsed = [LINE.match(x) for x in lines[:-1]]
    assert all(parsed), [x for x, m in zip(lines, parsed, strict=False) if not m][:3]
    per_t = Counter(m.group(1) for m in parsed)
    assert len(per_t) == cycles
    assert set(per_t.values()) == {FRAMES_PER_CYCLE}  # every cycle whole, the last included
    last_t = max(per_t, key=float)
    assert float(last_t) - LOG_EPOCH_S == pytest.approx((cycles - 1) * 0.01, abs=1e-6)
    rows = (out / "estimates.csv").read_text().splitlines()
    assert len(rows) == 1 + cycles - 1  # header + the scored cycles (one cycle alignment)


@pytest.mark.slow
def test_vecu_ecu_stopped_by_sigint_prints_and_writes_its_summary(tmp_path):
    summary = tmp_path / "ecu.json"
    proc = Proc(
        ["ecu", "--interface", "virtual", "--channel", "shutdown-test",
         "--faults", "seed=1; error=0.5", "--summary-json", str(summary)]
    )  # fmt: skip
    proc.wait_for(_stderr_has(proc, "running on"))
    time.sleep(0.5)
    rc, stdout, stderr = proc.stop(signal.SIGINT)
    assert rc == 0, stderr
    assert "stopped by SIGINT" in stdout and "faults injected" in stdout
    assert "not properly shut down" not in stderr
    doc = json.loads(summary.read_text())
    assert doc["counters"]["cycles"] > 10
    assert doc["counters"]["error_frames"] == doc["faults"]["injected"]["error"]


@pytest.mark.slow
def test_vecu_plant_stopped_by_sigterm_prints_its_summary():
    proc = Proc(
        ["-v", "plant", "--interface", "virtual", "--channel", "shutdown-test", "--model",
         "twotrack", "--realtime"]
    )  # fmt: skip
    proc.wait_for(_stderr_has(proc, "plant: scenario"))
    time.sleep(0.5)
    rc, stdout, stderr = proc.stop(signal.SIGTERM)
    assert rc == 0, stderr
    assert "vecu plant:" in stdout and "stopped by SIGTERM" in stdout
    assert "not properly shut down" not in stderr


@pytest.mark.slow
def test_vecu_dump_stopped_by_sigterm_closes_its_log(tmp_path):
    log = tmp_path / "dump.log"
    proc = Proc(["dump", "--interface", "virtual", "--channel", "dump-test", "--log", str(log)])
    proc.wait_for(lambda: bool(_pending(log)))  # renamed to dump.log at the end
    time.sleep(0.3)
    rc, _, stderr = proc.stop(signal.SIGTERM)
    assert rc == 143, stderr
    assert "interrupted: stopped by SIGTERM" in stderr
    assert "not properly shut down" not in stderr
    assert log.read_text() == ""  # nothing on this bus; the file is closed and valid

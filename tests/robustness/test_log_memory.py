"""Memory bounded by design on a long log (issue 23: report of a 10 M-frame log 1.3-3.9 GB,
identify over 2 GB, replay 0.8 GB): the peak of ``vecu report``, ``vecu identify --log``
and ``vecu replay`` does not grow with the log's length.

Each command runs on two logs of our bus, one four to eight times as long as the other,
in a fresh process (``memprobe.peak``: traced memory, numpy's buffers included), and the
longer log's peak must stay within ``SLACK_MB`` of the shorter's. The windows are made
small for the test so that both logs span many of them (the same code, other constants):

- report: blocks of ``table.BLOCK_ROWS`` rows, figures of ``envelope.DEFAULT_BINS`` bins
  (the defaults, 4096 rows and 2048 bins, make the same test need logs of minutes);
- identify: at most ``logsource.MAX_LOG_S`` of a log is read (the rows the fits hold);
- replay: its own blocks of 2048 cycles (20 s), the truth scored block by block (both logs
  span several blocks: a log of one or two has not reached the steady state).

Time is not measured (a shared box): only memory, which repeats from run to run.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, os.path.dirname(__file__))
from memprobe import ROOT, peak, tiled

# [MB] the longer log may cost this much more than the shorter one: its figures' PNGs (in
# the HTML page) compress a little worse, up to their pixels' size. Measured: report
# 12.2 -> 13.2, identify 9.4 -> 9.4, replay 13.8 -> 13.8 MB; before the streaming (blocks,
# the cap, the truth scored per block) 18.0 -> 33.7, 13.2 -> 53.1 and 10.5 -> 29.1 MB.
SLACK_MB = 4.0
BOUND_MB = 60.0  # [MB] and neither may cost more
SMALL = (
    "from vecu.tools.report import table as t; from vecu.tools.report import envelope as e\n"
    "t.BLOCK_ROWS = 256\ne.DEFAULT_BINS = 128\n"
    "from vecu.tools.identify import logsource as s\ns.MAX_LOG_S = 20.0\n"
)


@pytest.fixture(scope="module")
def base_log(tmp_path_factory) -> Path:
    """The calibration drive (14 s: steering sweeps, brake and throttle pulses, what
    identification needs) on our bus, truth on, multi-body plant."""
    out = tmp_path_factory.mktemp("memrun") / "run"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "vecu.tools.cli",
            "run",
            "--scenario",
            "calibration_drive",
            "--no-report",
            "--no-progress",
            "--out",
            str(out),
        ],
        cwd=ROOT,
        check=True,
        capture_output=True,
        timeout=300,
    )
    return out / "traffic.log"


def _argv(cmd: str, log: Path, out: Path) -> list:
    return {
        "report": ["report", log, "--out", out, "--no-progress"],
        "identify": ["identify", "--log", log, "--base", "cr_vehicle2", "--no-test",
                     "-o", out.with_suffix(".toml")],
        "replay": ["replay", log, "--out", out],
    }[cmd]  # fmt: skip


LENGTHS = {"report": (28.0, 112.0), "identify": (28.0, 112.0), "replay": (56.0, 224.0)}


@pytest.mark.slow
@pytest.mark.parametrize("cmd", list(LENGTHS))
def test_peak_memory_does_not_grow_with_the_log(base_log, tmp_path, cmd):
    short_s, long_s = LENGTHS[cmd]
    peaks = []
    for seconds in (short_s, long_s):
        log = tiled(base_log, tmp_path / f"long{seconds:g}.log", seconds)
        warm = _argv(cmd, base_log, tmp_path / f"warm{seconds:g}")  # its own output: it runs
        r = peak(_argv(cmd, log, tmp_path / f"out{seconds:g}"), warm, SMALL)
        assert r["warm_rc"] == 0, r["err"]
        assert r["rc"] == 0, r["err"]
        assert "Traceback" not in r["err"], r["err"]
        if cmd == "identify":  # the cut is said, not silent
            assert "identification reads its first 20 s" in r["err"], r["err"]
        peaks.append(r["peak_mb"])
    print(f"{cmd}: peak {peaks[0]:.1f} MB ({short_s:g} s), {peaks[1]:.1f} MB ({long_s:g} s)")
    assert peaks[1] < BOUND_MB, peaks
    assert peaks[1] < peaks[0] + SLACK_MB, (cmd, peaks)

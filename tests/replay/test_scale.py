"""A million frames and a 1e6 s gap replay in bounded memory (peak RSS of a subprocess).

Bounded memory is checked as a difference: the peak RSS of a 1e6-frame replay against a
1e5-frame one (the interpreter, numba and the ECU are the same ~220 MB in both). Measured on
the 2-core VM: 1e5 frames 0.23 GB, 1e6 frames 0.23 GB, 1e5 frames with a 1e6 s gap 0.23 GB
(before: the whole log in memory, 592 MB for 1e6 frames; a 1e5 s gap took 1.9 GB and
20+ minutes). No timing is asserted; the cycle count shows that no gap is filled in.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from tests.runtime.procgroup import end, start

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow
TIMEOUT_S = 1800.0  # [s] a replay still running after this hangs (a guard, not a judgement)


def _copies(fixcar, copies: int, gap_at: int | None = None, name: str = "big.log") -> Path:
    lines = fixcar.lines()
    path = fixcar.tmp / name
    with path.open("w") as f:
        for c in range(copies):
            off = 6.03 * c + (1e6 if gap_at is not None and c >= gap_at else 0.0)
            for x in lines:
                i = x.index(")")
                f.write(f"({float(x[1:i]) + off:.6f}{x[i:]}\n")
    return path


def _replay_rss(fixcar, log: Path, out: Path) -> tuple[int, dict]:
    """(peak RSS [bytes], summary) of `vecu replay` in a subprocess."""
    cmd = [sys.executable, "-m", "vecu.tools.cli", "replay", str(log), "--dbc", str(fixcar.dbc),
           "--mapping", str(fixcar.mapping), "--out", str(out)]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    errfile = out.parent / f"{out.name}.stderr"
    with errfile.open("w") as err:
        proc = start(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=err)
        # its group is killed if it hangs (wait4 has no timeout) and ended whatever happens
        watchdog = threading.Timer(TIMEOUT_S, end, (proc, signal.SIGKILL, 0.0))
        watchdog.start()
        try:
            _pid, status, usage = os.wait4(proc.pid, 0)  # reaps it: the child's own peak RSS
            proc.returncode = os.waitstatus_to_exitcode(status)
        finally:
            watchdog.cancel()
            end(proc)
    assert proc.returncode == 0, errfile.read_text()
    return usage.ru_maxrss * 1024, json.loads((out / "summary.json").read_text())


def test_a_million_frames_and_a_huge_gap_in_bounded_memory(fixcar):
    small = _copies(fixcar, 44, name="small.log")  # 1.0e5 frames
    big = _copies(fixcar, 439)  # 1.0e6 frames, 44 min of log
    gap = _copies(fixcar, 44, gap_at=22, name="gap.log")
    rss_small, doc_small = _replay_rss(fixcar, small, fixcar.tmp / "o_small")
    rss_big, doc_big = _replay_rss(fixcar, big, fixcar.tmp / "o_big")
    rss_gap, doc_gap = _replay_rss(fixcar, gap, fixcar.tmp / "o_gap")
    print(f"peak RSS: 1e5 frames {rss_small / 1e6:.0f} MB, 1e6 frames {rss_big / 1e6:.0f} MB, "
          f"1e5 frames + 1e6 s gap {rss_gap / 1e6:.0f} MB")  # fmt: skip
    assert doc_big["frames_in_log"] == 439 * 2280
    assert rss_big - rss_small < 64e6  # ten times the frames, the same memory
    assert doc_gap["segments"]["count"] == 2
    # the gap runs no cycle: at most one more per segment where its cycles end (the boundary
    # between the senders' bursts, tools.replay.phase) and one of rounding
    assert abs(doc_gap["cycles"] - doc_small["cycles"]) <= 1 + doc_gap["segments"]["count"]
    assert rss_gap - rss_small < 32e6

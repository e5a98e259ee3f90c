"""A refusal is one sentence even where the input also earned a warning (issue 23).

``vecu identify --log`` of a truncated log that lacks the truth frames gave two lines on exit
2: the refusal and, read before it, "the log ... is truncated ... read up to its cut" (found
by the property test with 400 examples per subcommand). The warnings of a log are said once
the log is found usable; refused, it is the refusal alone. In a fresh process, as a user
runs it: the warning is a log record on stderr.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
TIMEOUT_S = 300.0


def _vecu(*argv: str, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p)
    return subprocess.run([sys.executable, "-m", "vecu.tools.cli", *argv], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=TIMEOUT_S)  # fmt: skip


@pytest.fixture(scope="module")
def run_log(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("run") / "r"
    done = _vecu("run", "--model", "twotrack", "--duration", "1", "--out", str(out),
                 "--no-report", cwd=out.parent)  # fmt: skip
    assert done.returncode == 0, done.stderr
    return out / "traffic.log"


def test_a_truncated_log_without_truth_is_refused_in_one_sentence(run_log, tmp_path):
    text = run_log.read_text()
    cut = tmp_path / "cut.log"
    cut.write_text(text[:226])  # a few frames, the last line cut: no truth frame whole
    done = _vecu("identify", "--log", str(cut), "--base", "cr_vehicle2", "-o",
                 str(tmp_path / "out.toml"), cwd=tmp_path)  # fmt: skip
    lines = [ln for ln in done.stderr.strip().splitlines() if "compiling" not in ln]
    assert done.returncode == 2, done.stderr
    assert len(lines) == 1, done.stderr
    assert "truth frames" in lines[0], lines[0]
    assert not (tmp_path / "out.toml").exists()

"""A `vecu run` log goes through can-utils: log2asc writes one header and keeps the times.

can-utils' log2asc takes a timestamp whose second is 0 for "no time yet" and repeats its
header for every such frame; lockstep logs therefore start at ``LOG_EPOCH_S``. .ci/run
installs can-utils (Debian package); the test skips, with that reason, only where it is absent.
"""

from __future__ import annotations

import shutil
import subprocess

import pytest

from vecu.tools.rig.embedded import LOG_CHANNEL, LOG_EPOCH_S, EmbeddedRun

pytestmark = pytest.mark.skipif(
    shutil.which("log2asc") is None,
    reason="can-utils is not installed (apt-get install can-utils; .ci/run does it)",
)


@pytest.fixture(scope="module")
def run_log(tmp_path_factory):
    log = tmp_path_factory.mktemp("interop") / "traffic.log"
    EmbeddedRun("paper_braking_in_turn", model="twotrack", log_path=log, duration=1.5).run()
    return log


def test_lockstep_log_starts_at_the_epoch(run_log):
    first = run_log.read_text().splitlines()[0]
    assert first.startswith(f"({LOG_EPOCH_S:.6f}) {LOG_CHANNEL} ")


def test_log2asc_writes_one_header_and_relative_times(run_log, tmp_path):
    asc = tmp_path / "traffic.asc"
    res = subprocess.run(
        ["log2asc", "-I", str(run_log), "-O", str(asc), LOG_CHANNEL],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    lines = asc.read_text().splitlines()
    assert sum(x.startswith("date ") for x in lines) == 1
    assert lines[0].startswith("date ") and "2001" in lines[0]  # the epoch: 2001-09-09
    frames = [x.split() for x in lines if x[:1] == " " and "Rx" in x]
    n_log = len(run_log.read_text().splitlines())
    assert len(frames) == n_log
    times = [float(f[0]) for f in frames]
    assert times[0] == 0.0 and times == sorted(times)
    assert times[-1] == pytest.approx(1.5, abs=1e-6)  # no shift: the last cycle at 1.5 s

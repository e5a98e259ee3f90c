"""vecu campaign --scheduler against `dask scheduler` / `dask worker` processes on loopback."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.campaign.conftest import write_spec
from vecu.tools.campaign.store import read_rows
from vecu.tools.cli import main


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def dask_cluster(tmp_path):
    exe = Path(sys.executable).parent / "dask"
    if not exe.exists():
        exe = shutil.which("dask")
    assert exe, "the dask command line comes with dask[distributed]"
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    procs = []
    logs = [open(tmp_path / n, "w") for n in ("scheduler.log", "worker.log")]  # noqa: SIM115
    try:
        procs.append(subprocess.Popen(
            [str(exe), "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
            stdout=logs[0], stderr=subprocess.STDOUT, start_new_session=True))  # fmt: skip
        procs.append(subprocess.Popen(
            [str(exe), "worker", addr, "--nworkers", "1", "--nthreads", "1", "--no-dashboard",
             "--host", "127.0.0.1"],
            stdout=logs[1], stderr=subprocess.STDOUT, start_new_session=True))  # fmt: skip
        yield addr, procs
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in reversed(procs):
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=10)
        for f in logs:
            f.close()


def test_campaign_on_an_existing_cluster(dask_cluster, tmp_path, capsys):
    addr, procs = dask_cluster
    from dask.distributed import Client

    deadline = time.monotonic() + 60
    while True:  # the scheduler is up and the worker registered
        try:
            with Client(addr, timeout="2s") as c:
                c.wait_for_workers(1, timeout=30)
                worker_pids = set(c.run(os.getpid).values())
                break
        except OSError:
            assert time.monotonic() < deadline, "the dask scheduler did not start"
            assert all(p.poll() is None for p in procs)
            time.sleep(0.3)
    spec = write_spec(
        tmp_path / "s.toml",
        """
duration = 1.0
[sweep]
scenarios = ["step_steer"]
models = ["twotrack"]
modes = ["paper"]
seeds = [0, 1, 2]
""",
    )
    out = tmp_path / "out"
    argv = ["campaign", str(spec), "--scheduler", addr, "--out", str(out), "--no-progress"]
    assert main(argv) == 0
    rows = read_rows(out / "results.parquet")
    assert len(rows) == 3 and not any(r["error"] for r in rows)
    # the runs ran in the separate worker process, not here
    assert {int(r["worker"].rsplit(":", 1)[1]) for r in rows} == worker_pids
    assert os.getpid() not in worker_pids
    assert "3 runs done" in capsys.readouterr().out

"""vecu campaign on a real LocalCluster: every row once, equal to vecu run, a killed worker
changes nothing, a resumed campaign runs only what is missing."""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import shlex
import signal
import time

from tests.campaign.conftest import write_spec
from tools.campaign.cell import run_cell
from tools.campaign.engine import execute
from tools.campaign.spec import load_spec
from tools.campaign.store import ResultStore, read_rows
from tools.cli import main

SPEC = """
name = "t"
duration = 1.0
[sweep]
scenarios = ["paper_braking_in_turn", "step_steer"]
models = ["twotrack"]
modes = ["ekf", "paper"]
seeds = [0, 1, 2]
"""
# wall-clock figures: not part of what a run computes
TIMING = ("ecu_cycle_median_us", "ecu_cycle_p99_us", "wall_s", "cpu_s", "worker")


def _same(a, b) -> bool:
    nan = isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b)
    return a == b or nan


def _vecu_run(line: str, out) -> dict:
    argv = [*shlex.split(line)[1:], "--json", "--no-report", "--no-progress", "--out", str(out)]
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(argv) == 0
    return json.loads(buf.getvalue())


def test_every_row_once_and_as_vecu_run(client, tmp_path):
    spec = load_spec(write_spec(tmp_path / "s.toml", SPEC))
    assert len(spec.cells) == 12
    store = ResultStore(tmp_path)
    out = execute(client, spec.cells, store)
    assert (out.ran, out.skipped, out.failed, out.errors) == (12, 0, [], 0)
    rows = read_rows(tmp_path / "results.parquet")
    assert sorted(r["run_id"] for r in rows) == sorted(c.run_id for c in spec.cells)
    assert len({r["worker"] for r in rows}) == 2  # both workers ran cells
    for r in rows[:4] + rows[-2:]:  # the vecu run line of the row gives the same figures
        doc = _vecu_run(r["rerun"], tmp_path / f"run-{r['run_id']}")
        metrics = {k: v for k, v in doc["metrics"].items() if k not in TIMING}
        assert metrics, r["rerun"]
        for k, v in metrics.items():
            assert _same(r[k], float("nan") if v is None else v), (k, r[k], v, r["rerun"])
        for k, v in doc["counters"].items():
            if isinstance(v, int) and not k.endswith("step_ns"):
                assert r[f"c_{k}"] == v, k


def test_resume_runs_only_what_is_missing(client, tmp_path):
    spec = load_spec(write_spec(tmp_path / "s.toml", SPEC))
    first = execute(client, spec.cells[:5], ResultStore(tmp_path))
    assert first.ran == 5
    before = {r["run_id"]: r for r in read_rows(tmp_path / "results.parquet")}
    again = execute(client, spec.cells, ResultStore(tmp_path))
    assert (again.skipped, again.ran) == (5, 7)
    rows = read_rows(tmp_path / "results.parquet")
    assert len(rows) == 12 and len({r["run_id"] for r in rows}) == 12
    for r in rows:  # the first five were not run again (same wall time, same worker)
        old = before.get(r["run_id"])
        if old is not None:
            assert (r["wall_s"], r["worker"]) == (old["wall_s"], old["worker"])
    assert execute(client, spec.cells, ResultStore(tmp_path)).ran == 0


def test_killed_worker_changes_nothing(client, tmp_path):
    body = SPEC.replace("duration = 1.0", "duration = 6.0").replace("[0, 1, 2]", "[0, 1, 2, 3]")
    spec = load_spec(write_spec(tmp_path / "s.toml", body))
    cells = spec.cells  # 16 runs of ~0.1 s each
    store = ResultStore(tmp_path)
    killed: dict = {}

    def kill_one(done: int, _total: int, _note: str) -> None:
        if done < 1 or killed:
            return
        pids = client.run(os.getpid)
        for addr, keys in client.processing().items():  # a worker with a run in flight
            if keys and addr in pids:
                killed.update(addr=addr, pid=pids[addr], keys=set(keys))
                os.kill(pids[addr], signal.SIGKILL)
                return

    out = execute(client, cells, store, progress=kill_one)
    assert killed, "no worker had a run in flight"
    assert out.failed == [] and out.ran == len(cells)
    rows = read_rows(tmp_path / "results.parquet")
    assert sorted(r["run_id"] for r in rows) == sorted(c.run_id for c in cells)
    in_flight = {k.removeprefix("vecu-") for k in killed["keys"]}
    assert in_flight <= {r["run_id"] for r in rows}
    for r in rows:  # the killed worker's runs were done again elsewhere
        if r["run_id"] in in_flight:
            assert r["worker"] != f"{os.uname().nodename}:{killed['pid']}"
    ref = {c.run_id: run_cell(c) for c in cells[::5]}  # the same runs, alone
    for r in rows:
        if r["run_id"] in ref:
            for k, v in ref[r["run_id"]].items():
                if k not in TIMING:
                    assert _same(r.get(k), v), k
    deadline = time.monotonic() + 30  # the nanny restarts the worker for the next test
    while len(client.scheduler_info()["workers"]) < 2 and time.monotonic() < deadline:
        time.sleep(0.2)
